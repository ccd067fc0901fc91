// navenv-bench: throughput benchmarks. `env`: the vector env stepped in-process on one core
// with random actions; median steps/s over repeats. `shm`: the same vector env served by a
// navenv-server process to a client that does no work, against the same envs stepped in-process
// in the same run on the server's CPU (and, for comparison, on the client's); median steps/s,
// their ratio, and the round trip of one group.
// (The env subcommand is env/apps/bench_main.cpp's, moved here unchanged.)
#include <sched.h>
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <vector>

#include "navenv/env/vector_env.hpp"
#include "navenv/protocol/client.hpp"
#include "navenv/protocol/launch.hpp"
#include "navenv/util/affinity.hpp"
#include "navenv/util/child_process.hpp"
#include "navenv/util/cli.hpp"
#include "navenv/util/load_average.hpp"

namespace {

struct EnvBenchOptions {
  std::string dataset;
  std::string config;
  int num_envs = 1;
  double seconds = 5.0;
  int repeats = 5;
  std::uint64_t seed = 0;
  int cpu = -1;
  std::int64_t steps = 0;  // fixed env steps per repeat instead of a time budget (profiling)
  bool json = false;
};

int run_env_bench(const EnvBenchOptions& o) {
  navenv::pin_this_thread(o.cpu);
  const navenv::EnvConfig cfg =
      o.config.empty() ? navenv::EnvConfig{} : navenv::load_env_config(o.config);
  navenv::Scenario sc(navenv::load_dataset(o.dataset, cfg.vehicle), cfg);
  navenv::VecEnv env(sc, {o.num_envs, navenv::Split::train, navenv::TaskOrder::random, o.seed});
  navenv::StepBuffers buf(o.num_envs, sc.obs_dim());
  const navenv::StepOutputs out = buf.view();

  // Random actions drawn before timing (uniform over the action box), cycled.
  constexpr int kTable = 1024;
  navenv::Rng rng(o.seed, 0xBE7C4);
  std::vector<float> actions(static_cast<std::size_t>(kTable) * o.num_envs * 2);
  for (std::size_t i = 0; i < actions.size(); i += 2) {
    actions[i] = static_cast<float>(rng.uniform(-cfg.vehicle.a_max, cfg.vehicle.a_max));
    actions[i + 1] = static_cast<float>(rng.uniform(-cfg.vehicle.omega_max, cfg.vehicle.omega_max));
  }
  env.reset(0, o.num_envs, out);

  using clock = std::chrono::steady_clock;
  std::vector<double> rates;
  std::int64_t episodes = 0;
  const double per_repeat = o.seconds / o.repeats;
  std::size_t row = 0;
  for (int rep = 0; rep < o.repeats; ++rep) {
    std::int64_t steps = 0;
    const auto t0 = clock::now();
    double elapsed = 0;
    while (o.steps > 0 ? steps < o.steps : elapsed < per_repeat) {
      for (int b = 0; b < 64; ++b) {  // check the clock every 64 vector steps
        env.step(0, o.num_envs, actions.data() + row * o.num_envs * 2, out);
        for (int i = 0; i < o.num_envs; ++i) episodes += buf.outcome[i] != 0;
        row = (row + 1) % kTable;
      }
      steps += 64LL * o.num_envs;
      elapsed = std::chrono::duration<double>(clock::now() - t0).count();
    }
    rates.push_back(static_cast<double>(steps) / elapsed);
    if (!o.json)
      std::fprintf(stderr, "repeat %d/%d: %.0f steps/s\n", rep + 1, o.repeats, rates.back());
  }
  std::vector<double> sorted = rates;
  std::sort(sorted.begin(), sorted.end());
  const double median = sorted.size() % 2
                            ? sorted[sorted.size() / 2]
                            : 0.5 * (sorted[sorted.size() / 2 - 1] + sorted[sorted.size() / 2]);
  nlohmann::json j{{"bench", "env"},
                   {"dataset", sc.dataset().name},
                   {"num_envs", o.num_envs},
                   {"repeats", o.repeats},
                   {"seconds", o.seconds},
                   {"steps_per_second", median},
                   {"us_per_step", 1e6 / median},
                   {"repeat_steps_per_second", rates},
                   {"episodes", episodes}};
  if (o.json)
    std::cout << j.dump() << '\n';
  else
    std::printf("env %s, %d envs: %.0f steps/s (median of %d), %.3f us/step\n",
                sc.dataset().name.c_str(), o.num_envs, median, o.repeats, 1e6 / median);
  return 0;
}

// ---- shm: the same vector env served over shared memory ---------------------------------

namespace proto = navenv::protocol;

struct ShmBenchOptions {
  std::string dataset;
  std::string config;
  int group_size = 32;
  int groups = 1;
  double seconds = 6.0;
  int repeats = 3;
  std::uint64_t seed = 0;
  int server_cpu = 0;
  int client_cpu = 1;
  int spin_us = 100;
  bool json = false;
};

double median_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(std::min<double>(
      static_cast<double>(v.size() - 1), std::floor(p * static_cast<double>(v.size()))));
  return v[i];
}

// CPU seconds a process has used (all threads): /proc/<pid>/stat utime + stime.
double process_cpu_seconds(int pid) {
  std::FILE* f = std::fopen(("/proc/" + std::to_string(pid) + "/stat").c_str(), "re");
  if (!f) return 0;
  char buf[1024];
  const std::size_t n = std::fread(buf, 1, sizeof buf - 1, f);
  std::fclose(f);
  buf[n] = '\0';
  const char* p = std::strrchr(buf, ')');
  unsigned long long utime = 0, stime = 0;
  if (!p || std::sscanf(p + 2, "%*c %*d %*d %*d %*d %*d %*u %*u %*u %*u %*u %llu %llu", &utime,
                        &stime) != 2)
    return 0;
  return static_cast<double>(utime + stime) / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

double thread_cpu_seconds() {
  timespec ts{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// This thread's affinity at start, restored after a phase pinned elsewhere when the client is
// not pinned itself.
cpu_set_t g_start_affinity;

void restore_affinity(int client_cpu) {
  if (client_cpu >= 0) {
    navenv::pin_this_thread(client_cpu);
  } else if (sched_setaffinity(0, sizeof g_start_affinity, &g_start_affinity) != 0) {
    throw std::runtime_error(std::string("cannot restore the CPU affinity: ") +
                             std::strerror(errno));
  }
}

/// The server child: SIGTERM on scope exit (SIGKILL if it does not go), segment removed.
class ServerProcess {
 public:
  explicit ServerProcess(const proto::ServerFlags& flags)
      : name_(flags.name), child_(proto::launch_server(proto::server_binary(), flags)) {}
  ~ServerProcess() {
    try {
      stop();  // also after it died: its segment may be left
    } catch (...) {
    }
  }
  int pid() const { return static_cast<int>(child_.pid()); }
  int stop() {
    const navenv::ExitStatus s = child_.stop(std::chrono::seconds(5));
    // A server that did not exit cleanly could not remove its segment.
    if (!s.exited() || s.exit_status() != 0) proto::Segment::remove_if_server(name_, pid());
    return s.code();
  }

 private:
  std::string name_;
  navenv::ChildProcess child_;
};

int run_shm_bench(const ShmBenchOptions& o) {
  const navenv::EnvConfig cfg =
      o.config.empty() ? navenv::EnvConfig{} : navenv::load_env_config(o.config);
  navenv::Scenario sc(navenv::load_dataset(o.dataset, cfg.vehicle), cfg);
  const int n = o.group_size * o.groups;
  const std::string name = "bench-" + std::to_string(::getpid());
  proto::ServerFlags flags;
  flags.name = name;
  flags.dataset = o.dataset;
  flags.num_envs = n;
  flags.groups = o.groups;
  flags.seed = o.seed;
  flags.cpu = o.server_cpu;
  flags.spin_us = o.spin_us;
  if (!o.config.empty()) flags.config = o.config;
  ServerProcess server(flags);
  if (sched_getaffinity(0, sizeof g_start_affinity, &g_start_affinity) != 0)
    throw std::runtime_error(std::string("sched_getaffinity: ") + std::strerror(errno));
  navenv::pin_this_thread(o.client_cpu);

  proto::ClientOptions co;
  co.connect_timeout = std::chrono::milliseconds(30000);
  co.spin = std::chrono::microseconds(o.spin_us);
  proto::Client client(name, co);
  navenv::VecEnv env(sc, {n, navenv::Split::train, navenv::TaskOrder::random, o.seed});
  std::vector<navenv::StepBuffers> local;
  for (int g = 0; g < o.groups; ++g) local.emplace_back(client.group(g).count, sc.obs_dim());

  // The same random actions for both, drawn before timing and cycled.
  constexpr int kTable = 256;
  navenv::Rng rng(o.seed, 0xBE7C4);
  std::vector<float> actions(static_cast<std::size_t>(kTable) * n * 2);
  for (std::size_t i = 0; i < actions.size(); i += 2) {
    actions[i] = static_cast<float>(rng.uniform(-cfg.vehicle.a_max, cfg.vehicle.a_max));
    actions[i + 1] = static_cast<float>(rng.uniform(-cfg.vehicle.omega_max, cfg.vehicle.omega_max));
  }
  auto action_row = [&](std::size_t row, const navenv::GroupArrays& v) {
    return actions.data() +
           (row * static_cast<std::size_t>(n) + static_cast<std::size_t>(v.first)) * 2;
  };
  client.reset();
  for (int g = 0; g < o.groups; ++g)
    env.reset(client.group(g).first, client.group(g).count,
              local[static_cast<std::size_t>(g)].view());

  using clock = std::chrono::steady_clock;
  // The in-process baseline runs on the server's CPU (the served steps run there), and also on
  // the client's: on a VM two vCPUs can run the same code at very different speeds.
  const bool two_cpus = o.server_cpu >= 0 && o.client_cpu >= 0 && o.server_cpu != o.client_cpu;
  const double phase = o.seconds / ((two_cpus ? 4.0 : 3.0) * o.repeats);
  // Share of a core each side really got (the machine may be shared): CPU time / wall time.
  std::vector<double> served_rates, local_rates, client_cpu_rates, roundtrips, server_share,
      local_share;
  std::vector<double> local_group_us;  // one in-process group step on the server's CPU, timed alone
  roundtrips.reserve(1 << 20);
  local_group_us.reserve(1 << 20);
  std::vector<std::size_t> row(static_cast<std::size_t>(o.groups), 0);
  // The same envs stepped group by group in this thread, pinned to `cpu` for the phase.
  auto inprocess = [&](int cpu, bool on_server_cpu) {
    if (cpu >= 0) navenv::pin_this_thread(cpu);
    std::int64_t steps = 0;
    const double cpu0 = thread_cpu_seconds();
    const auto t0 = clock::now();
    double elapsed = 0;
    std::size_t r = 0;
    while (elapsed < phase) {
      for (int b = 0; b < 16; ++b) {
        for (int g = 0; g < o.groups; ++g) {
          const navenv::GroupArrays& v = client.group(g);
          const auto s0 = clock::now();
          env.step(v.first, v.count, action_row(r, v), local[static_cast<std::size_t>(g)].view());
          if (on_server_cpu)
            local_group_us.push_back(
                std::chrono::duration<double, std::micro>(clock::now() - s0).count());
        }
        r = (r + 1) % kTable;
        steps += n;
      }
      elapsed = std::chrono::duration<double>(clock::now() - t0).count();
    }
    if (on_server_cpu) {
      local_rates.push_back(static_cast<double>(steps) / elapsed);
      local_share.push_back((thread_cpu_seconds() - cpu0) / elapsed);
    } else {
      client_cpu_rates.push_back(static_cast<double>(steps) / elapsed);
    }
    restore_affinity(o.client_cpu);
  };
  for (int rep = 0; rep < o.repeats; ++rep) {
    // In-process on the server's CPU (and the client's), alternating which goes first.
    if (two_cpus && rep % 2 == 1) inprocess(o.client_cpu, false);
    inprocess(o.server_cpu, true);
    if (two_cpus && rep % 2 == 0) inprocess(o.client_cpu, false);
    // Served, pipelined: every group in flight; a group is resubmitted as soon as it is back.
    {
      std::int64_t steps = 0;
      const double cpu0 = process_cpu_seconds(server.pid());
      const auto t0 = clock::now();
      const auto end =
          t0 + std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(phase));
      for (int g = 0; g < o.groups; ++g) {
        const navenv::GroupArrays& v = client.group(g);
        std::memcpy(v.actions, action_row(row[static_cast<std::size_t>(g)], v),
                    sizeof(float) * static_cast<std::size_t>(v.count * v.action_dim));
        client.submit_step(g);
      }
      bool more = true;
      while (client.pending() > 0) {
        const int g = client.collect();
        const navenv::GroupArrays& v = client.group(g);
        steps += v.count;
        auto& rr = row[static_cast<std::size_t>(g)];
        rr = (rr + 1) % kTable;
        if (more && (steps & 15) == 0) more = clock::now() < end;
        if (more) {
          std::memcpy(v.actions, action_row(rr, v),
                      sizeof(float) * static_cast<std::size_t>(v.count * v.action_dim));
          client.submit_step(g);
        }
      }
      const double elapsed = std::chrono::duration<double>(clock::now() - t0).count();
      served_rates.push_back(static_cast<double>(steps) / elapsed);
      server_share.push_back((process_cpu_seconds(server.pid()) - cpu0) / elapsed);
    }
    // Round trip of one group: submit, wait, nothing else in flight.
    {
      const auto end = clock::now() + std::chrono::duration_cast<clock::duration>(
                                          std::chrono::duration<double>(phase));
      int g = 0;
      while (clock::now() < end) {
        const navenv::GroupArrays& v = client.group(g);
        auto& rr = row[static_cast<std::size_t>(g)];
        std::memcpy(v.actions, action_row(rr, v),
                    sizeof(float) * static_cast<std::size_t>(v.count * v.action_dim));
        rr = (rr + 1) % kTable;
        const auto t0 = clock::now();
        client.submit_step(g);
        client.collect();
        roundtrips.push_back(std::chrono::duration<double, std::micro>(clock::now() - t0).count());
        g = (g + 1) % o.groups;
      }
    }
    if (!o.json)
      std::fprintf(stderr,
                   "repeat %d/%d: served %.0f steps/s, in-process %.0f steps/s on the server's CPU "
                   "%d%s\n",
                   rep + 1, o.repeats, served_rates.back(), local_rates.back(), o.server_cpu,
                   two_cpus
                       ? (", " + std::to_string(static_cast<long long>(client_cpu_rates.back())) +
                          " on the client's CPU " + std::to_string(o.client_cpu))
                             .c_str()
                       : "");
  }
  client.close();
  const int code = server.stop();
  if (code != 0) throw std::runtime_error("navenv-server exited with " + std::to_string(code));

  const double served = median_of(served_rates), inproc = median_of(local_rates);
  const double inproc_client = two_cpus ? median_of(client_cpu_rates) : inproc;
  nlohmann::json by_cpu = nlohmann::json::object();
  by_cpu[std::to_string(o.server_cpu)] = inproc;
  by_cpu[std::to_string(o.client_cpu)] = inproc_client;
  nlohmann::json j{{"bench", "shm"},
                   {"dataset", sc.dataset().name},
                   {"group_size", o.group_size},
                   {"groups", o.groups},
                   {"num_envs", n},
                   {"repeats", o.repeats},
                   {"seconds", o.seconds},
                   {"server_cpu", o.server_cpu},
                   {"client_cpu", o.client_cpu},
                   {"steps_per_second", served},
                   // The in-process baseline ran on the server's CPU; the ratio compares
                   // like with like. The client's CPU rate shows how unequal the two are.
                   {"inprocess_cpu", o.server_cpu},
                   {"inprocess_steps_per_second", inproc},
                   {"inprocess_client_cpu_steps_per_second", inproc_client},
                   {"inprocess_steps_per_second_by_cpu", by_cpu},
                   {"client_over_server_cpu_speed", inproc_client / inproc},
                   {"ratio", served / inproc},
                   {"roundtrip_us_p50", percentile(roundtrips, 0.5)},
                   {"roundtrip_us_p99", percentile(roundtrips, 0.99)},
                   {"roundtrip_samples", roundtrips.size()},
                   // Medians of single calls shrug off preemption by other load: the in-process
                   // step of one group against its served round trip (the G = 1 ratio on an idle
                   // machine).
                   {"inprocess_group_us_p50", percentile(local_group_us, 0.5)},
                   {"latency_ratio", percentile(local_group_us, 0.5) / percentile(roundtrips, 0.5)},
                   {"server_cpu_share", median_of(server_share)},
                   {"inprocess_cpu_share", median_of(local_share)},
                   // Steps per CPU-second of the server over those of the in-process run: the
                   // ratio with the machine's other load divided out (server spin time counts).
                   {"ratio_per_cpu_second",
                    (served / median_of(server_share)) / (inproc / median_of(local_share))},
                   {"load_average", navenv::load_average()},
                   {"repeat_steps_per_second", served_rates},
                   {"repeat_inprocess_steps_per_second", local_rates},
                   {"repeat_inprocess_client_cpu_steps_per_second", client_cpu_rates}};
  if (o.json)
    std::cout << j.dump() << '\n';
  else
    std::printf(
        "shm %s, %d groups of %d envs: served %.0f steps/s (server CPU %d), in-process %.0f "
        "steps/s on the server's CPU %d and %.0f on the client's CPU %d, ratio %.3f; round trip "
        "of one group p50 %.1f us, p99 %.1f us; CPU share server %.2f, in-process %.2f (load "
        "average %.2f)\n",
        sc.dataset().name.c_str(), o.groups, o.group_size, served, o.server_cpu, inproc,
        o.server_cpu, inproc_client, o.client_cpu, served / inproc,
        j["roundtrip_us_p50"].get<double>(), j["roundtrip_us_p99"].get<double>(),
        j["server_cpu_share"].get<double>(), j["inprocess_cpu_share"].get<double>(),
        j["load_average"].get<double>());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"navenv throughput benchmarks"};
  app.require_subcommand(1);
  EnvBenchOptions eo;
  CLI::App* env =
      app.add_subcommand("env", "vector env stepped in-process, random actions, one core");
  env->add_option("--dataset", eo.dataset, "dataset JSON")
      ->required()
      ->check(navenv::cli::non_empty_path());
  env->add_option("--config", eo.config, "env config JSON")->check(navenv::cli::non_empty_path());
  env->add_option("--num-envs", eo.num_envs, "envs in the vector")
      ->check(navenv::cli::integer(1, 1 << 20));
  env->add_option("--seconds", eo.seconds, "total measuring time")->check(navenv::cli::positive());
  env->add_option("--repeats", eo.repeats, "repeats (the median is reported)")
      ->check(navenv::cli::integer(1, 1000));
  env->add_option("--seed", eo.seed, "seed of tasks and actions")
      ->check(navenv::cli::unsigned_integer());
  env->add_option("--cpu", eo.cpu, "pin to this CPU")->check(navenv::cli::cpu(false));
  env->add_option("--steps", eo.steps,
                  "fixed env steps per repeat instead of --seconds (for instruction counts under "
                  "callgrind)")
      ->check(navenv::cli::integer<std::int64_t>(0, std::int64_t{1} << 50));
  env->add_flag("--json", eo.json, "print one JSON object");
  ShmBenchOptions so;
  CLI::App* shm =
      app.add_subcommand("shm", "the vector env served over shared memory vs in-process, same run");
  shm->add_option("--dataset", so.dataset, "dataset JSON")
      ->required()
      ->check(navenv::cli::non_empty_path());
  shm->add_option("--config", so.config, "env config JSON")->check(navenv::cli::non_empty_path());
  shm->add_option("--group-size", so.group_size, "envs per group")
      ->check(navenv::cli::integer(1, 1 << 16))
      ->capture_default_str();
  shm->add_option("--groups", so.groups, "groups (1: synchronous, 2: double buffering)")
      ->check(navenv::cli::integer(1, navenv::protocol::kMaxGroups))
      ->capture_default_str();
  shm->add_option("--seconds", so.seconds, "total measuring time (in-process, served, round trip)")
      ->check(navenv::cli::positive())
      ->capture_default_str();
  shm->add_option("--repeats", so.repeats, "repeats (medians are reported)")
      ->check(navenv::cli::integer(1, 1000))
      ->capture_default_str();
  shm->add_option("--seed", so.seed, "seed of tasks and actions")
      ->check(navenv::cli::unsigned_integer());
  shm->add_option("--server-cpu", so.server_cpu,
                  "pin the server (and the in-process baseline) to this CPU (-1: no pinning)")
      ->check(navenv::cli::cpu(true))
      ->capture_default_str();
  shm->add_option("--client-cpu", so.client_cpu,
                  "pin the client to this CPU (-1: no pinning); the in-process baseline runs on "
                  "the server's CPU and, for comparison, on this one")
      ->check(navenv::cli::cpu(true))
      ->capture_default_str();
  shm->add_option("--spin-us", so.spin_us, "busy-wait of server and client before sleeping")
      ->check(navenv::cli::integer(0, 1000000))
      ->capture_default_str();
  shm->add_flag("--json", so.json, "print one JSON object");
  NAVENV_CLI_PARSE(app, argc, argv);
  try {
    if (*env) return run_env_bench(eo);
    if (*shm) return run_shm_bench(so);
  } catch (const std::exception& e) {
    std::cerr << "navenv-bench: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
