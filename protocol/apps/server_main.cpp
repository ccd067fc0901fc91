// navenv-server: the env process. Serves a navenv::VecEnv over the shared-memory protocol to
// one learner at a time, through navenv::protocol::VecEnvBackend.
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>

#include <atomic>
#include <cstdio>
#include <string>

#include "navenv/env/config.hpp"
#include "navenv/env/dataset.hpp"
#include "navenv/env/env_spec.hpp"
#include "navenv/env/scenario.hpp"
#include "navenv/env/vector_env.hpp"
#include "navenv/protocol/server.hpp"
#include "navenv/protocol/vec_env_backend.hpp"
#include "navenv/util/affinity.hpp"
#include "navenv/util/cli.hpp"

namespace {

namespace proto = navenv::protocol;

std::atomic<bool> g_stop{false};
static_assert(std::atomic<bool>::is_always_lock_free, "set from a signal handler");

extern "C" void on_signal(int) { g_stop.store(true, std::memory_order_relaxed); }

struct Options {
  std::string name, dataset, config, split = "train", order, autoreset = "same-step";
  int num_envs = 16, groups = 1, threads = 1, cpu = -1, spin_us = 100;
  std::uint64_t seed = 0;
};

int run(const Options& o) {
  navenv::pin_this_thread(o.cpu);
  const navenv::EnvConfig cfg =
      o.config.empty() ? navenv::EnvConfig{} : navenv::load_env_config(o.config);
  const navenv::Split split = navenv::parse_split(o.split);
  const std::string order =
      o.order.empty() ? (split == navenv::Split::train ? "random" : "ordered") : o.order;
  navenv::Scenario sc(navenv::load_dataset(o.dataset, cfg.vehicle), cfg);
  navenv::VecEnv env(
      sc, {o.num_envs, split,
           order == "random" ? navenv::TaskOrder::random : navenv::TaskOrder::ordered, o.seed,
           navenv::parse_autoreset(o.autoreset)});

  proto::ServerOptions so;
  so.name = o.name;
  so.num_envs = o.num_envs;
  so.num_groups = o.groups;
  so.obs_dim = sc.obs_dim();
  so.action_dim = navenv::VecEnv::action_dim;
  so.spin = std::chrono::microseconds(o.spin_us);
  so.log = [](const std::string& s) { std::fprintf(stderr, "%s\n", s.c_str()); };
  const navenv::Dataset& ds = sc.dataset();
  // The env describes itself; the server adds what it serves of it.
  so.env_spec = navenv::vec_env_spec_json(env, o.dataset, o.threads);

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  proto::VecEnvBackend backend(env, o.threads, o.cpu);
  // The server's destructor logs whether it removed the segment.
  proto::Server server(std::move(so));
  std::fprintf(
      stderr,
      "navenv server '%s' (pid %d): serving %d envs in %d groups of dataset '%s' (%s, %zu tasks, "
      "order %s, seed %llu, autoreset %s), obs_dim %d; segment %s\n",
      o.name.c_str(), static_cast<int>(::getpid()), o.num_envs, o.groups, ds.name.c_str(),
      navenv::split_name(split), ds.tasks(split).size(), order.c_str(),
      static_cast<unsigned long long>(o.seed), navenv::autoreset_name(env.config().autoreset),
      sc.obs_dim(), proto::shm_path(o.name).c_str());
  server.serve(backend, g_stop);
  std::fprintf(stderr, "navenv server '%s' (pid %d): stopped after %llu sessions\n", o.name.c_str(),
               static_cast<int>(::getpid()), static_cast<unsigned long long>(server.sessions()));
  if (env.nonfinite_count() > 0)
    std::fprintf(stderr, "navenv server '%s': %lld steps truncated on a non-finite state\n",
                 o.name.c_str(), static_cast<long long>(env.nonfinite_count()));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "navenv-server: serves a vector of navigation envs over shared memory to one learner at a "
      "time"};
  Options o;
  app.add_option("--name", o.name, "server name; the segment is /dev/shm/navenv-NAME")->required();
  app.add_option("--dataset", o.dataset, "dataset JSON (e.g. datasets/safety.json)")
      ->required()
      ->check(navenv::cli::non_empty_path())
      ->check(CLI::ExistingFile);
  app.add_option("--split", o.split, "task split")
      ->check(CLI::IsMember({"train", "val"}))
      ->capture_default_str();
  app.add_option("--num-envs", o.num_envs, "envs in the vector")
      ->check(navenv::cli::integer<int>(1, navenv::kMaxEnvs))
      ->capture_default_str();
  app.add_option("--groups", o.groups,
                 "contiguous groups the client submits separately (>= 2: double buffering)")
      ->check(navenv::cli::integer(1, proto::kMaxGroups))
      ->capture_default_str();
  app.add_option("--seed", o.seed, "seed of the envs' task draws")
      ->check(navenv::cli::unsigned_integer())
      ->capture_default_str();
  app.add_option("--config", o.config, "env config JSON (defaults of the spec otherwise)")
      ->check(navenv::cli::non_empty_path())
      ->check(CLI::ExistingFile);
  app.add_option("--order", o.order,
                 "task order: random (default for train) or ordered (default for val)")
      ->check(CLI::IsMember({"random", "ordered"}));
  app.add_option("--autoreset", o.autoreset,
                 "what follows an episode's end: same-step (the ending step starts the next "
                 "episode; navenv-train's), next-step (the env's next step does; Gymnasium's "
                 "default) or disabled (the client resets it)")
      ->check(CLI::IsMember({"same-step", "next-step", "disabled"}))
      ->capture_default_str();
  app.add_option("--threads", o.threads, "threads that split a group's step (disjoint env ranges)")
      ->check(navenv::cli::integer(1, 256))
      ->capture_default_str();
  app.add_option("--cpu", o.cpu,
                 "pin the serving thread to this CPU (worker i to CPU + i; -1: no pinning)")
      ->check(navenv::cli::cpu(true));
  app.add_option("--spin-us", o.spin_us, "busy-wait this long for a request before sleeping")
      ->check(navenv::cli::integer(0, 1000000))
      ->capture_default_str();
  NAVENV_CLI_PARSE(app, argc, argv);
  try {
    if (o.groups > o.num_envs)
      throw std::invalid_argument("--groups " + std::to_string(o.groups) + " exceeds --num-envs " +
                                  std::to_string(o.num_envs));
    return run(o);
  } catch (const proto::SegmentLost& e) {
    std::fprintf(stderr, "navenv-server: %s; exiting with status %d\n", e.what(),
                 proto::kExitSegmentLost);
    return proto::kExitSegmentLost;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "navenv-server: %s\n", e.what());
    return 1;
  }
}
