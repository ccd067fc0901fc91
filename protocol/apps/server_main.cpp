// navenv-server: the env process. Serves a navenv::VecEnv over the shared-memory protocol to
// one learner at a time; the adapter below points the VecEnv's output arrays straight at the
// group's slots in the segment, so every result is written once, where the learner reads it.
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "navenv/env/config.hpp"
#include "navenv/env/dataset.hpp"
#include "navenv/env/env_spec.hpp"
#include "navenv/env/scenario.hpp"
#include "navenv/env/vector_env.hpp"
#include "navenv/protocol/server.hpp"
#include "navenv/util/affinity.hpp"
#include "navenv/util/cli.hpp"

namespace {

namespace proto = navenv::protocol;

std::atomic<bool> g_stop{false};
static_assert(std::atomic<bool>::is_always_lock_free, "set from a signal handler");

extern "C" void on_signal(int) { g_stop.store(true, std::memory_order_relaxed); }

/// Runs part(0..n-1) on n threads (the caller is thread 0) and waits for all. Workers spin
/// briefly, then sleep on an atomic (futex); a group's step is split in disjoint env ranges.
class WorkerPool {
 public:
  WorkerPool(int n, int first_cpu) : errors_(static_cast<std::size_t>(n)) {
    const int ncpu = static_cast<int>(std::thread::hardware_concurrency());
    for (int i = 1; i < n; ++i)
      threads_.emplace_back([this, i, first_cpu, ncpu] {
        if (first_cpu >= 0) navenv::pin_this_thread((first_cpu + i) % std::max(1, ncpu));
        work(i);
      });
  }
  ~WorkerPool() {
    quit_.store(true, std::memory_order_relaxed);
    epoch_.fetch_add(1, std::memory_order_release);
    epoch_.notify_all();
    for (auto& t : threads_) t.join();
  }
  int size() const { return static_cast<int>(threads_.size()) + 1; }

  template <class F>
  void run(F&& part) {
    if (threads_.empty()) return part(0);  // one thread: a plain call, exceptions pass through
    job_ = [&part](int i) { part(i); };
    remaining_.store(size() - 1, std::memory_order_relaxed);
    epoch_.fetch_add(1, std::memory_order_release);
    epoch_.notify_all();
    call(0);
    for (int spins = 0;; ++spins) {
      const int left = remaining_.load(std::memory_order_acquire);
      if (left == 0) break;
      if (spins > 4000) remaining_.wait(left, std::memory_order_acquire);
    }
    for (auto& e : errors_)
      if (!e.empty()) {
        const std::string msg = e;
        for (auto& x : errors_) x.clear();
        throw std::invalid_argument(msg);
      }
  }

 private:
  void call(int i) {
    try {
      job_(i);
    } catch (const std::exception& ex) {
      errors_[static_cast<std::size_t>(i)] = ex.what();
    }
  }
  void work(int i) {
    std::uint32_t seen = 0;
    while (true) {
      for (int spins = 0;; ++spins) {
        const std::uint32_t e = epoch_.load(std::memory_order_acquire);
        if (e != seen) {
          seen = e;
          break;
        }
        if (spins > 4000) epoch_.wait(e, std::memory_order_acquire);
      }
      if (quit_.load(std::memory_order_relaxed)) return;
      call(i);
      if (remaining_.fetch_sub(1, std::memory_order_acq_rel) == 1) remaining_.notify_one();
    }
  }

  std::function<void(int)> job_;
  std::vector<std::string> errors_;
  std::vector<std::thread> threads_;
  std::atomic<std::uint32_t> epoch_{0};
  std::atomic<int> remaining_{0};
  std::atomic<bool> quit_{false};
};

/// The thin adapter: a group's arrays in the segment -> VecEnv calls on its env range.
class VecEnvBackend : public proto::Backend {
 public:
  VecEnvBackend(navenv::VecEnv& env, int threads, int cpu) : env_(env), pool_(threads, cpu) {}

  void reset(const navenv::GroupArrays& g) override {
    pool_.run([&](int part) {
      const auto [off, n] = slice(g.count, part);
      if (n > 0) env_.reset(g.first + off, n, outputs(g, off));
    });
  }

  void reseed(const navenv::GroupArrays& g, std::uint64_t seed) override {
    env_.reseed(g.first, g.count, seed);
  }

  void reset_some(const navenv::GroupArrays& g, const std::uint8_t* ops,
                  const std::uint64_t* seeds) override {
    // The server checked every op, so no slice can refuse after another has reset.
    pool_.run([&](int part) {
      const auto [off, n] = slice(g.count, part);
      if (n > 0) env_.reset_some(g.first + off, n, ops + off, seeds + off, outputs(g, off));
    });
  }

  void step(const navenv::GroupArrays& g) override {
    // Refuse the whole group before any slice moves.
    if (pool_.size() > 1) env_.check_actions(g.first, g.count, g.actions);
    pool_.run([&](int part) {
      const auto [off, n] = slice(g.count, part);
      if (n > 0)
        env_.step(g.first + off, n, g.actions + static_cast<std::ptrdiff_t>(off) * g.action_dim,
                  outputs(g, off));
    });
  }

 private:
  std::pair<int, int> slice(int count, int part) const {
    const int n = pool_.size(), base = count / n, extra = count % n;
    const int off = part * base + std::min(part, extra);
    return {off, base + (part < extra ? 1 : 0)};
  }

  static navenv::StepOutputs outputs(const navenv::GroupArrays& g, int off) {
    return g.out.rows_from(off, g.obs_dim);
  }

  navenv::VecEnv& env_;
  WorkerPool pool_;
};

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
  so.env_spec = navenv::vec_env_spec_json(env, o.dataset);
  so.env_spec["threads"] = o.threads;

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  VecEnvBackend backend(env, o.threads, o.cpu);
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
