// navenv-shm-bench: the vector env served by a navenv-server process to a client that does no
// work, against the same envs stepped in-process in the same run on the server's CPU (and, for
// comparison, on the client's); median steps/s, their ratio, and the round trip of one group.
// The benchmark is navenv::protocol::run_shm_bench (shm_bench.hpp); this parses the flags and
// prints its result.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <iostream>
#include <string>

#include "navenv/protocol/layout.hpp"
#include "navenv/protocol/shm_bench.hpp"
#include "navenv/util/cli.hpp"

namespace {

namespace proto = navenv::protocol;
using Options = proto::ShmBenchOptions;

void print_summary(const nlohmann::json& j, const Options& o) {
  std::printf(
      "shm %s, %d groups of %d envs: served %.0f steps/s (server CPU %d), in-process %.0f "
      "steps/s on the server's CPU %d and %.0f on the client's CPU %d, ratio %.3f; round trip "
      "of one group p50 %.1f us, p99 %.1f us; CPU share server %.2f, in-process %.2f (load "
      "average %.2f)\n",
      j.at("dataset").get<std::string>().c_str(), o.groups, o.group_size,
      j.at("steps_per_second").get<double>(), o.server_cpu,
      j.at("inprocess_steps_per_second").get<double>(), o.server_cpu,
      j.at("inprocess_client_cpu_steps_per_second").get<double>(), o.client_cpu,
      j.at("ratio").get<double>(), j.at("roundtrip_us_p50").get<double>(),
      j.at("roundtrip_us_p99").get<double>(), j.at("server_cpu_share").get<double>(),
      j.at("inprocess_cpu_share").get<double>(), j.at("load_average").get<double>());
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "navenv-shm-bench: the vector env served over shared memory against the same envs "
      "in-process, in the same run"};
  Options o;
  bool json = false;
  app.add_option("--dataset", o.dataset, "dataset JSON")
      ->required()
      ->check(navenv::cli::non_empty_path());
  app.add_option("--config", o.config, "env config JSON")->check(navenv::cli::non_empty_path());
  app.add_option("--group-size", o.group_size, "envs per group")
      ->check(navenv::cli::integer(1, 1 << 16))
      ->capture_default_str();
  app.add_option("--groups", o.groups, "groups (1: synchronous, 2: double buffering)")
      ->check(navenv::cli::integer(1, proto::kMaxGroups))
      ->capture_default_str();
  app.add_option("--seconds", o.seconds, "total measuring time (in-process, served, round trip)")
      ->check(navenv::cli::positive())
      ->capture_default_str();
  app.add_option("--repeats", o.repeats, "repeats (medians are reported)")
      ->check(navenv::cli::integer(1, 1000))
      ->capture_default_str();
  app.add_option("--seed", o.seed, "seed of tasks and actions")
      ->check(navenv::cli::unsigned_integer());
  app.add_option("--server-cpu", o.server_cpu,
                 "pin the server (and the in-process baseline) to this CPU (-1: no pinning)")
      ->check(navenv::cli::cpu(true))
      ->capture_default_str();
  app.add_option("--client-cpu", o.client_cpu,
                 "pin the client to this CPU (-1: no pinning); the in-process baseline runs on "
                 "the server's CPU and, for comparison, on this one")
      ->check(navenv::cli::cpu(true))
      ->capture_default_str();
  app.add_option("--spin-us", o.spin_us, "busy-wait of server and client before sleeping")
      ->check(navenv::cli::integer(0, 1000000))
      ->capture_default_str();
  app.add_flag("--json", json, "print one JSON object");
  NAVENV_CLI_PARSE(app, argc, argv);
  try {
    o.progress = !json;
    const nlohmann::json j = proto::run_shm_bench(o);
    if (json)
      std::cout << j.dump() << '\n';
    else
      print_summary(j, o);
  } catch (const std::exception& e) {
    std::cerr << "navenv-shm-bench: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
