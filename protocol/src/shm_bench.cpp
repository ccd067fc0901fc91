#include "navenv/protocol/shm_bench.hpp"

#include <sched.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "navenv/env/config.hpp"
#include "navenv/env/dataset.hpp"
#include "navenv/env/vector_env.hpp"
#include "navenv/protocol/client.hpp"
#include "navenv/protocol/launch.hpp"
#include "navenv/protocol/layout.hpp"
#include "navenv/util/affinity.hpp"
#include "navenv/util/load_average.hpp"
#include "navenv/util/process_stats.hpp"
#include "navenv/util/rng.hpp"
#include "navenv/util/stats.hpp"

namespace navenv::protocol {

namespace {

using clock_type = std::chrono::steady_clock;

clock_type::time_point after(double seconds) {
  return clock_type::now() +
         std::chrono::duration_cast<clock_type::duration>(std::chrono::duration<double>(seconds));
}

double seconds_since(clock_type::time_point t) {
  return std::chrono::duration<double>(clock_type::now() - t).count();
}

/// One run: the server child, its client, the same envs in this process, and the figures of
/// each phase. The phases alternate within every repeat.
class ShmBench {
 public:
  explicit ShmBench(const ShmBenchOptions& o)
      : o_(o),
        cfg_(o.config.empty() ? navenv::EnvConfig{} : navenv::load_env_config(o.config)),
        sc_(navenv::load_dataset(o.dataset, cfg_.vehicle), cfg_),
        n_(o.group_size * o.groups),
        server_(server_binary(), flags(o, n_)),
        client_(server_.name(), client_options(o)),
        env_(sc_, {n_, navenv::Split::train, navenv::TaskOrder::random, o.seed}),
        row_(static_cast<std::size_t>(o.groups), 0) {
    if (sched_getaffinity(0, sizeof start_affinity_, &start_affinity_) != 0)
      throw std::runtime_error(std::string("sched_getaffinity: ") + std::strerror(errno));
    navenv::pin_this_thread(o.client_cpu);
    for (int g = 0; g < o.groups; ++g) local_.emplace_back(client_.group(g).count, sc_.obs_dim());
    // The same random actions for both, drawn before timing and cycled.
    navenv::Rng rng(o.seed, 0xBE7C4);
    actions_.resize(static_cast<std::size_t>(kTable) * n_ * 2);
    for (std::size_t i = 0; i < actions_.size(); i += 2) {
      actions_[i] = static_cast<float>(rng.uniform(-cfg_.vehicle.a_max, cfg_.vehicle.a_max));
      actions_[i + 1] =
          static_cast<float>(rng.uniform(-cfg_.vehicle.omega_max, cfg_.vehicle.omega_max));
    }
    client_.reset();
    for (int g = 0; g < o.groups; ++g)
      env_.reset(client_.group(g).first, client_.group(g).count, local(g));
    // The in-process baseline runs on the server's CPU (the served steps run there), and also on
    // the client's: on a VM two vCPUs can run the same code at very different speeds.
    two_cpus_ = o.server_cpu >= 0 && o.client_cpu >= 0 && o.server_cpu != o.client_cpu;
    phase_ = o.seconds / ((two_cpus_ ? 4.0 : 3.0) * o.repeats);
    roundtrips_.reserve(1 << 20);
    local_group_us_.reserve(1 << 20);
  }

  nlohmann::json run() {
    for (int rep = 0; rep < o_.repeats; ++rep) {
      // In-process on the server's CPU (and the client's), alternating which goes first.
      if (two_cpus_ && rep % 2 == 1) in_process(o_.client_cpu, false);
      in_process(o_.server_cpu, true);
      if (two_cpus_ && rep % 2 == 0) in_process(o_.client_cpu, false);
      served();
      round_trips();
      if (o_.progress) print_repeat(rep);
    }
    client_.close();
    const navenv::ExitStatus st = server_.stop();
    if (st.code() != 0) throw std::runtime_error("navenv-server exited with " + st.text());
    return report();
  }

 private:
  static constexpr int kTable = 256;

  static ServerFlags flags(const ShmBenchOptions& o, int n) {
    ServerFlags f;
    f.name = "bench-" + std::to_string(::getpid());
    f.dataset = o.dataset;
    f.num_envs = n;
    f.groups = o.groups;
    f.seed = o.seed;
    f.cpu = o.server_cpu;
    f.spin_us = o.spin_us;
    if (!o.config.empty()) f.config = o.config;
    return f;
  }
  static ClientOptions client_options(const ShmBenchOptions& o) {
    ClientOptions co;
    co.connect_timeout = std::chrono::milliseconds(30000);
    co.spin = std::chrono::microseconds(o.spin_us);
    return co;
  }

  navenv::StepOutputs local(int g) { return local_[static_cast<std::size_t>(g)].view(); }
  const float* action_row(std::size_t row, const navenv::GroupArrays& v) const {
    return actions_.data() +
           (row * static_cast<std::size_t>(n_) + static_cast<std::size_t>(v.first)) * 2;
  }
  void copy_actions(int g) {
    const navenv::GroupArrays& v = client_.group(g);
    auto& r = row_[static_cast<std::size_t>(g)];
    std::memcpy(v.actions, action_row(r, v),
                sizeof(float) * static_cast<std::size_t>(v.count * v.action_dim));
  }

  // This thread's affinity at start, restored after a phase pinned elsewhere when the client
  // is not pinned itself.
  void restore_affinity() {
    if (o_.client_cpu >= 0)
      navenv::pin_this_thread(o_.client_cpu);
    else if (sched_setaffinity(0, sizeof start_affinity_, &start_affinity_) != 0)
      throw std::runtime_error(std::string("cannot restore the CPU affinity: ") +
                               std::strerror(errno));
  }

  /// The same envs stepped group by group in this thread, pinned to `cpu` for the phase.
  void in_process(int cpu, bool on_server_cpu) {
    if (cpu >= 0) navenv::pin_this_thread(cpu);
    std::int64_t steps = 0;
    const double cpu0 = navenv::thread_cpu_seconds();
    const auto t0 = clock_type::now();
    double elapsed = 0;
    std::size_t r = 0;
    while (elapsed < phase_) {
      for (int b = 0; b < 16; ++b) {
        for (int g = 0; g < o_.groups; ++g) {
          const navenv::GroupArrays& v = client_.group(g);
          const auto s0 = clock_type::now();
          env_.step(v.first, v.count, action_row(r, v), local(g));
          if (on_server_cpu)
            local_group_us_.push_back(
                std::chrono::duration<double, std::micro>(clock_type::now() - s0).count());
        }
        r = (r + 1) % kTable;
        steps += n_;
      }
      elapsed = seconds_since(t0);
    }
    if (on_server_cpu) {
      local_rates_.push_back(static_cast<double>(steps) / elapsed);
      local_share_.push_back((navenv::thread_cpu_seconds() - cpu0) / elapsed);
    } else {
      client_cpu_rates_.push_back(static_cast<double>(steps) / elapsed);
    }
    restore_affinity();
  }

  /// Served, pipelined: every group in flight; a group is resubmitted as soon as it is back.
  void served() {
    std::int64_t steps = 0;
    const double cpu0 = navenv::process_cpu_seconds(server_.pid());
    const auto t0 = clock_type::now();
    const auto end = after(phase_);
    for (int g = 0; g < o_.groups; ++g) {
      copy_actions(g);
      client_.submit_step(g);
    }
    bool more = true;
    while (client_.pending() > 0) {
      const int g = client_.collect();
      steps += client_.group(g).count;
      auto& r = row_[static_cast<std::size_t>(g)];
      r = (r + 1) % kTable;
      if (more && (steps & 15) == 0) more = clock_type::now() < end;
      if (more) {
        copy_actions(g);
        client_.submit_step(g);
      }
    }
    const double elapsed = seconds_since(t0);
    served_rates_.push_back(static_cast<double>(steps) / elapsed);
    server_share_.push_back((navenv::process_cpu_seconds(server_.pid()) - cpu0) / elapsed);
  }

  /// Round trip of one group: submit, wait, nothing else in flight.
  void round_trips() {
    const auto end = after(phase_);
    int g = 0;
    while (clock_type::now() < end) {
      copy_actions(g);
      auto& r = row_[static_cast<std::size_t>(g)];
      r = (r + 1) % kTable;
      const auto t0 = clock_type::now();
      client_.submit_step(g);
      client_.collect();
      roundtrips_.push_back(
          std::chrono::duration<double, std::micro>(clock_type::now() - t0).count());
      g = (g + 1) % o_.groups;
    }
  }

  void print_repeat(int rep) const {
    std::fprintf(stderr,
                 "repeat %d/%d: served %.0f steps/s, in-process %.0f steps/s on the server's CPU "
                 "%d%s\n",
                 rep + 1, o_.repeats, served_rates_.back(), local_rates_.back(), o_.server_cpu,
                 two_cpus_
                     ? (", " + std::to_string(static_cast<long long>(client_cpu_rates_.back())) +
                        " on the client's CPU " + std::to_string(o_.client_cpu))
                           .c_str()
                     : "");
  }

  nlohmann::json report() const {
    using navenv::median_of;
    using navenv::percentile;
    const double served = median_of(served_rates_), inproc = median_of(local_rates_);
    const double inproc_client = two_cpus_ ? median_of(client_cpu_rates_) : inproc;
    nlohmann::json by_cpu = nlohmann::json::object();
    by_cpu[std::to_string(o_.server_cpu)] = inproc;
    by_cpu[std::to_string(o_.client_cpu)] = inproc_client;
    return {{"bench", "shm"},
            {"dataset", sc_.dataset().name},
            {"group_size", o_.group_size},
            {"groups", o_.groups},
            {"num_envs", n_},
            {"repeats", o_.repeats},
            {"seconds", o_.seconds},
            {"server_cpu", o_.server_cpu},
            {"client_cpu", o_.client_cpu},
            {"steps_per_second", served},
            // The in-process baseline ran on the server's CPU; the ratio compares like with
            // like. The client's CPU rate shows how unequal the two are.
            {"inprocess_cpu", o_.server_cpu},
            {"inprocess_steps_per_second", inproc},
            {"inprocess_client_cpu_steps_per_second", inproc_client},
            {"inprocess_steps_per_second_by_cpu", by_cpu},
            {"client_over_server_cpu_speed", inproc_client / inproc},
            {"ratio", served / inproc},
            {"roundtrip_us_p50", percentile(roundtrips_, 0.5)},
            {"roundtrip_us_p99", percentile(roundtrips_, 0.99)},
            {"roundtrip_samples", roundtrips_.size()},
            // Medians of single calls shrug off preemption by other load: the in-process step
            // of one group against its served round trip (the G = 1 ratio on an idle machine).
            {"inprocess_group_us_p50", percentile(local_group_us_, 0.5)},
            {"latency_ratio", percentile(local_group_us_, 0.5) / percentile(roundtrips_, 0.5)},
            {"server_cpu_share", median_of(server_share_)},
            {"inprocess_cpu_share", median_of(local_share_)},
            // Steps per CPU-second of the server over those of the in-process run: the ratio
            // with the machine's other load divided out (server spin time counts).
            {"ratio_per_cpu_second",
             (served / median_of(server_share_)) / (inproc / median_of(local_share_))},
            {"load_average", navenv::load_average()},
            {"repeat_steps_per_second", served_rates_},
            {"repeat_inprocess_steps_per_second", local_rates_},
            {"repeat_inprocess_client_cpu_steps_per_second", client_cpu_rates_}};
  }

  const ShmBenchOptions o_;  // a copy: the phases read it to the end
  navenv::EnvConfig cfg_;
  navenv::Scenario sc_;
  int n_;
  ServerChild server_;
  Client client_;
  navenv::VecEnv env_;
  std::vector<navenv::StepBuffers> local_;
  std::vector<float> actions_;
  std::vector<std::size_t> row_;
  cpu_set_t start_affinity_{};
  bool two_cpus_ = false;
  double phase_ = 0;
  // Share of a core each side really got (the machine may be shared): CPU time / wall time.
  std::vector<double> served_rates_, local_rates_, client_cpu_rates_, roundtrips_, server_share_,
      local_share_;
  std::vector<double> local_group_us_;  // one in-process group step on the server's CPU
};

// The program's flags check the same ranges; a library caller gets them here (repeats < 1 would
// report medians of nothing, groups > kMaxGroups a refused server).
void check(const ShmBenchOptions& o) {
  const auto bad = [](const std::string& what) {
    throw std::invalid_argument("shm bench: " + what);
  };
  if (o.group_size < 1) bad("group_size " + std::to_string(o.group_size) + " < 1");
  if (o.groups < 1 || o.groups > kMaxGroups)
    bad("groups " + std::to_string(o.groups) + " outside [1, " + std::to_string(kMaxGroups) + "]");
  if (!(o.seconds > 0) || !std::isfinite(o.seconds))
    bad("seconds " + std::to_string(o.seconds) + " is not a positive number");
  if (o.repeats < 1) bad("repeats " + std::to_string(o.repeats) + " < 1");
}

}  // namespace

nlohmann::json run_shm_bench(const ShmBenchOptions& o) {
  check(o);
  ShmBench bench(o);
  return bench.run();
}

}  // namespace navenv::protocol
