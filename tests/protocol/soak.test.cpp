// The short soak: navenv-soak (server child, one client reconnecting every 200 k steps) for 2 M
// env steps must lose no completion, count every episode the same three ways, and keep both
// processes' fds flat and their RSS within a generous bound. No timing is asserted.
#include <catch2/catch.hpp>

#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

namespace {

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
// The sanitizers' allocators keep freed memory (ASan's quarantine, TSan's shadow) on purpose.
constexpr const char* kRssBoundMb = "400";
#else
constexpr const char* kRssBoundMb = "20";
#endif

// Runs a shell command; its stdout, and its exit status.
std::pair<std::string, int> run(const std::string& cmd) {
  std::FILE* p = ::popen(cmd.c_str(), "r");
  REQUIRE(p != nullptr);
  std::string out;
  char buf[4096];
  while (const std::size_t n = std::fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  const int status = ::pclose(p);
  return {out, WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status)};
}

const std::string kSoak = std::string(NAVENV_BIN_DIR) + "/navenv-soak";
const std::string kDataset = std::string(NAVENV_SOURCE_DIR) + "/datasets/safety.json";

}  // namespace

TEST_CASE("soak: 2 M steps with reconnects lose nothing and leak nothing", "[soak]") {
  const auto [out, code] =
      run(kSoak + " --dataset " + kDataset +
          " --steps 2000000 --reconnect-every 200000 --sample-every 100000 --num-envs 64 "
          "--groups 2 --seed 3 --json --max-rss-growth-mb " +
          kRssBoundMb);
  INFO(out);
  const auto j = nlohmann::json::parse(out.substr(out.find('{')));
  CHECK(j.at("problems").empty());
  CHECK(code == 0);
  CHECK(j.at("steps") == 2000000);
  CHECK(j.at("sessions") == 10);
  // Every request (10 sessions x (2 resets + 2 M / (10 x 32) steps)) was completed and logged.
  CHECK(j.at("requests_sent") == 10 * 2 + 2000000 / 32);
  CHECK(j.at("requests_completed") == j.at("requests_sent"));
  CHECK(j.at("requests_logged_by_server") == j.at("requests_sent"));
  CHECK(j.at("lost_completions") == 0);
  // Episodes: done flags, outcome field and the steps the client counted all agree.
  CHECK(j.at("episodes").get<long long>() > 1000);
  CHECK(j.at("episodes_by_outcome") == j.at("episodes"));
  CHECK(j.at("episode_length_mismatches") == 0);
  CHECK(j.at("steps_in_ended_episodes").get<long long>() +
            j.at("steps_abandoned_at_reconnect").get<long long>() ==
        2000000);
  CHECK(j.at("fd_growth").at("client") == 0);
  CHECK(j.at("fd_growth").at("server") == 0);
  CHECK(j.at("samples").size() >= 20);
  CHECK(j.at("server_exit") == "exited with status 0");
}

TEST_CASE("soak: bad options are usage errors (exit 2) naming the option", "[soak]") {
  const auto [out, code] = run(kSoak + " --dataset " + kDataset + " --steps 0 2>&1");
  CHECK(code == 2);
  CHECK(out.find("--steps") != std::string::npos);
}
