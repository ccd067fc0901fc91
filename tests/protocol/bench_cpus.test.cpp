// navenv-shm-bench on two CPUs: the in-process baseline runs on the server's CPU (where the
// served steps run) and is also reported for the client's, both named in the JSON. Only the
// fields are checked, never a rate's size.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <cstdio>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

namespace {

std::string run(const std::string& cmd) {
  std::FILE* p = ::popen(cmd.c_str(), "r");
  REQUIRE(p != nullptr);
  std::string out;
  char buf[4096];
  while (const std::size_t n = std::fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  REQUIRE(::pclose(p) == 0);
  return out;
}

}  // namespace

TEST_CASE("bench shm: the in-process baseline runs on the server's CPU; both CPUs reported",
          "[bench]") {
  if (std::thread::hardware_concurrency() < 2) {
    WARN("fewer than 2 CPUs: skipped");
    return;
  }
  const std::string cmd = std::string(NAVENV_BIN_DIR) + "/navenv-shm-bench --dataset " +
                          NAVENV_SOURCE_DIR +
                          "/datasets/safety.json --group-size 4 --groups 2 --seconds 0.8 "
                          "--repeats 2 --server-cpu 1 --client-cpu 0 --json";
  const std::string out = run(cmd);
  INFO(out);
  const auto j = nlohmann::json::parse(out);
  CHECK(j.at("server_cpu") == 1);
  CHECK(j.at("client_cpu") == 0);
  CHECK(j.at("inprocess_cpu") == 1);
  const auto& by_cpu = j.at("inprocess_steps_per_second_by_cpu");
  REQUIRE(by_cpu.size() == 2);
  CHECK(by_cpu.at("1") == j.at("inprocess_steps_per_second"));
  CHECK(by_cpu.at("0") == j.at("inprocess_client_cpu_steps_per_second"));
  CHECK(by_cpu.at("0").get<double>() > 0);
  CHECK(j.at("repeat_inprocess_steps_per_second").size() == 2);
  CHECK(j.at("repeat_inprocess_client_cpu_steps_per_second").size() == 2);
  CHECK(j.at("ratio").get<double>() == Approx(j.at("steps_per_second").get<double>() /
                                              j.at("inprocess_steps_per_second").get<double>()));
}
