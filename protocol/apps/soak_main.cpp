// navenv-soak: a long run of navenv-server and one client, to show that nothing leaks or is
// lost. It starts a server child, drives it with uniform random actions for --steps env steps
// (autoresets, a fresh client every --reconnect-every steps), samples both processes' RSS and
// open fds, and accounts for every request (the header's completed counter and the server's own
// per-session counts) and every episode (outcome field, done flags, episode lengths).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "navenv/protocol/layout.hpp"
#include "navenv/protocol/soak.hpp"
#include "navenv/util/cli.hpp"

namespace {

namespace proto = navenv::protocol;
using Options = proto::SoakOptions;

int run(const Options& o) {
  std::vector<std::string> problems;
  const nlohmann::json j = proto::run_soak(o, problems);
  if (o.json) std::cout << j.dump() << '\n';
  std::fprintf(stderr,
               "soak: %lld steps in %lld sessions, %.0f s (%.0f steps/s): %lld requests, %lld "
               "completed; %lld episodes (%lld success, %lld collision, %lld timeout); RSS growth "
               "client %lld kB, server %lld kB; fd growth client %d, server %d: %s\n",
               j.at("steps").get<long long>(), j.at("sessions").get<long long>(),
               j.at("seconds").get<double>(), j.at("steps_per_second").get<double>(),
               j.at("requests_sent").get<long long>(), j.at("requests_completed").get<long long>(),
               j.at("episodes").get<long long>(), j.at("outcomes").at("success").get<long long>(),
               j.at("outcomes").at("collision").get<long long>(),
               j.at("outcomes").at("timeout").get<long long>(),
               j.at("rss_growth_kb").at("client").get<long long>(),
               j.at("rss_growth_kb").at("server").get<long long>(),
               j.at("fd_growth").at("client").get<int>(), j.at("fd_growth").at("server").get<int>(),
               problems.empty() ? "OK" : "FAILED");
  for (const std::string& p : problems) std::fprintf(stderr, "soak: FAILED: %s\n", p.c_str());
  return problems.empty() ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "navenv-soak: runs navenv-server and one client with random actions for many steps, with "
      "autoresets and periodic reconnects; samples both processes' RSS and open fds, accounts "
      "for every completion and episode, and exits 1 if anything grew or was lost"};
  Options o;
  app.add_option("--dataset", o.dataset, "dataset JSON (e.g. datasets/safety.json)")
      ->required()
      ->check(navenv::cli::non_empty_path())
      ->check(CLI::ExistingFile);
  app.add_option("--config", o.config, "env config JSON")
      ->check(navenv::cli::non_empty_path())
      ->check(CLI::ExistingFile);
  app.add_option("--steps", o.steps, "env steps in total")
      ->check(navenv::cli::integer(1LL, 1LL << 50))
      ->capture_default_str();
  app.add_option("--reconnect-every", o.reconnect_every,
                 "env steps per client session (a new client connects after each)")
      ->check(navenv::cli::integer(1LL, 1LL << 50))
      ->capture_default_str();
  app.add_option("--sample-every", o.sample_every, "env steps between RSS/fd samples (0: steps/50)")
      ->check(navenv::cli::integer(0LL, 1LL << 50))
      ->capture_default_str();
  app.add_option("--num-envs", o.num_envs, "envs served")
      ->check(navenv::cli::integer(1, 1 << 16))
      ->capture_default_str();
  app.add_option("--groups", o.groups, "groups in flight")
      ->check(navenv::cli::integer(1, proto::kMaxGroups))
      ->capture_default_str();
  app.add_option("--seed", o.seed, "seed of the envs and the actions")
      ->check(navenv::cli::unsigned_integer())
      ->capture_default_str();
  app.add_option("--server-cpu", o.server_cpu, "pin the server to this CPU (-1: no pinning)")
      ->check(navenv::cli::cpu(true))
      ->capture_default_str();
  app.add_option("--client-cpu", o.client_cpu, "pin the client to this CPU (-1: no pinning)")
      ->check(navenv::cli::cpu(true))
      ->capture_default_str();
  app.add_option("--spin-us", o.spin_us, "busy-wait of server and client before sleeping")
      ->check(navenv::cli::integer(0, 1000000))
      ->capture_default_str();
  app.add_option("--max-rss-growth-mb", o.max_rss_growth_mb,
                 "largest RSS growth of either process that passes [MB]")
      ->check(navenv::cli::range(0.0, 1e6))
      ->capture_default_str();
  app.add_flag("--json", o.json, "print one JSON object (samples and verdict) on stdout");
  if (const auto code = navenv::cli::parse(app, argc, argv)) return *code;
  try {
    if (o.groups > o.num_envs)
      throw std::invalid_argument("--groups " + std::to_string(o.groups) + " exceeds --num-envs " +
                                  std::to_string(o.num_envs));
    return run(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "navenv-soak: %s\n", e.what());
    return 1;
  }
}
