// navenv-random-agent: the smallest learner. Connects to any running navenv-server through the
// client library only (no env code), drives every env with uniform random actions within the
// spec's bounds, double-buffered over the server's groups, and prints each episode's outcome.
// With a server run with --autoreset disabled it resets the ended envs itself (reset_some).
#include <CLI/CLI.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "navenv/protocol/client.hpp"
#include "navenv/util/cli.hpp"

namespace {

namespace proto = navenv::protocol;

struct Options {
  std::string name;
  long long steps = 1000;
  std::uint64_t seed = 0;
  double connect_timeout = 5.0;
  bool quiet = false;
};

int run(const Options& o) {
  proto::ClientOptions co;
  co.connect_timeout = navenv::timeout_from_seconds("--connect-timeout", o.connect_timeout);
  proto::Client client(o.name, co);
  const auto& spec = client.spec();
  const std::vector<double> low = spec.at("action_low").get<std::vector<double>>();
  const std::vector<double> high = spec.at("action_high").get<std::vector<double>>();
  if (static_cast<int>(low.size()) != client.action_dim() ||
      static_cast<int>(high.size()) != client.action_dim())
    throw std::runtime_error("server spec: action_low/action_high do not have action_dim entries");
  const std::vector<std::string> outcomes = spec.value("outcomes", std::vector<std::string>{});
  // same-step and next-step servers reset ended envs themselves; a disabled one waits for us.
  const bool disabled = spec.value("autoreset", std::string("same-step")) == "disabled";
  std::printf(
      "connected to navenv server '%s' (pid %d): %d envs in %d groups, obs_dim %d, dataset %s\n",
      o.name.c_str(), client.server_pid(), client.num_envs(), client.num_groups(), client.obs_dim(),
      spec.contains("dataset") ? spec["dataset"].value("name", "?").c_str() : "?");
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  auto fill = [&](int g) {
    const navenv::GroupArrays& v = client.group(g);
    for (int i = 0; i < v.count; ++i) {
      auto row = v.action_row(i);
      for (int k = 0; k < v.action_dim; ++k)
        row[static_cast<std::size_t>(k)] = static_cast<float>(
            low[static_cast<std::size_t>(k)] +
            (high[static_cast<std::size_t>(k)] - low[static_cast<std::size_t>(k)]) * unit(rng));
    }
  };

  client.reset();
  long long episodes = 0, successes = 0, collisions = 0, timeouts = 0;
  std::vector<long long> done(static_cast<std::size_t>(client.num_groups()), 0);
  std::vector<char> resetting(static_cast<std::size_t>(client.num_groups()), 0);
  for (int g = 0; g < client.num_groups(); ++g) {
    fill(g);
    client.submit_step(g);
  }
  // Every env steps `steps` times; a group is resubmitted as soon as it comes back.
  auto next_progress = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (client.pending() > 0) {
    const int g = client.collect();
    if (g == 0 && std::chrono::steady_clock::now() > next_progress) {
      next_progress += std::chrono::seconds(5);
      std::fprintf(stderr, "progress: %lld of %lld steps per env, %lld episodes\n", done[0],
                   o.steps, episodes);
    }
    const navenv::GroupArrays& v = client.group(g);
    if (resetting[static_cast<std::size_t>(g)]) {  // its ended envs restarted: step on
      resetting[static_cast<std::size_t>(g)] = 0;
      fill(g);
      client.submit_step(g);
      continue;
    }
    bool any_ended = false;
    for (int i = 0; i < v.count; ++i) {
      const auto u = static_cast<std::size_t>(i);
      v.reset_op[u] = v.out.terminated[u] || v.out.truncated[u];
      if (!v.reset_op[u]) continue;
      any_ended = true;
      ++episodes;
      const int oc = v.out.outcome[u];
      successes += oc == 1;
      collisions += oc == 2;
      timeouts += oc == 3;
      if (!o.quiet)
        std::printf(
            "env %d task %d: %s after %d steps, return %.2f, cost %.2f, min clearance %.2f m\n",
            v.out.env_id[u], v.out.task_id[u],
            oc < static_cast<int>(outcomes.size()) ? outcomes[static_cast<std::size_t>(oc)].c_str()
                                                   : "?",
            v.out.episode_length[u], static_cast<double>(v.out.episode_return[u]),
            static_cast<double>(v.out.episode_cost[u]),
            static_cast<double>(v.out.episode_min_clearance[u]));
    }
    if (++done[static_cast<std::size_t>(g)] < o.steps) {
      if (disabled && any_ended) {  // reset_op is 1 exactly where an episode ended
        resetting[static_cast<std::size_t>(g)] = 1;
        client.submit_reset_some(g);
        continue;
      }
      fill(g);
      client.submit_step(g);
    }
  }
  std::printf(
      "%lld steps per env, %d envs: %lld episodes (%lld success, %lld collision, %lld timeout)\n",
      o.steps, client.num_envs(), episodes, successes, collisions, timeouts);
  client.close();
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"navenv-random-agent: drives a running navenv-server with uniform random actions"};
  Options o;
  app.add_option("--name", o.name, "server name (as given to navenv-server --name)")->required();
  app.add_option("--steps", o.steps, "steps per env")
      ->check(navenv::cli::integer(1LL, 1LL << 40))
      ->capture_default_str();
  app.add_option("--seed", o.seed, "seed of the random actions")
      ->check(navenv::cli::unsigned_integer())
      ->capture_default_str();
  app.add_option("--connect-timeout", o.connect_timeout, "seconds to wait for the server")
      ->check(navenv::cli::timeout_seconds("--connect-timeout"))
      ->capture_default_str();
  app.add_flag("--quiet", o.quiet, "print only the summary");
  NAVENV_CLI_PARSE(app, argc, argv);
  try {
    return run(o);
  } catch (const std::exception& e) {
    std::fflush(stdout);
    std::fprintf(stderr, "navenv-random-agent: %s\n", e.what());
    return 1;
  }
}
