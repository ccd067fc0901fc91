#pragma once
/// @file shm_bench.hpp
/// The benchmark of the served rings (navenv-shm-bench): the vector env served by a
/// navenv-server child to a client that does no work, against the same envs stepped in this
/// process in the same run. Target navenv::shm_bench (it links all of navenv::env for the
/// in-process baseline, so it stays out of navenv::protocol).
///
/// Each repeat runs these phases in turn, each for seconds / (3 * repeats), or seconds /
/// (4 * repeats) when server_cpu and client_cpu are two CPUs:
///  - in-process: the envs stepped group by group in the calling thread, pinned to the server's
///    CPU (where the served steps run) and, when the client has another CPU, also to the
///    client's (on a VM two vCPUs can run the same code at very different speeds); the two
///    alternate which goes first;
///  - served, pipelined: every group in flight, each resubmitted as soon as it is back;
///  - round trips: one group submitted and collected with nothing else in flight.
/// Both sides step the same uniform random actions, drawn before timing and cycled. Rates are
/// medians over the repeats; the CPU shares (CPU time over wall time) show what each side really
/// got on a shared machine.
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

namespace navenv::protocol {

/// What to run. The defaults are navenv-shm-bench's (its --help says each flag); set the
/// dataset and change what differs:
///
///     navenv::protocol::ShmBenchOptions o;
///     o.dataset = "datasets/safety.json";
///     o.groups = 2;
///     const nlohmann::json j = navenv::protocol::run_shm_bench(o);
struct ShmBenchOptions {
  std::string dataset;     ///< dataset JSON (required)
  std::string config;      ///< env config JSON; empty: the spec's defaults
  int group_size = 32;     ///< envs per group
  int groups = 1;          ///< groups (1: synchronous, 2: double buffering), at most kMaxGroups
  double seconds = 6.0;    ///< total measuring time over all phases and repeats
  int repeats = 3;         ///< repeats (medians are reported)
  std::uint64_t seed = 0;  ///< seed of the tasks and of the actions
  int server_cpu = 0;      ///< the server's and the in-process baseline's CPU (-1: no pinning)
  int client_cpu = 1;      ///< the calling thread's CPU (-1: no pinning)
  int spin_us = 100;       ///< busy-wait of server and client before they sleep [us]
  bool progress = true;    ///< print each repeat's rates on stderr
};

/// Runs the benchmark: starts navenv-server from the running program's directory
/// (server_binary()), connects, runs the phases and stops the server. The calling thread runs
/// the client and the in-process phases: it is pinned to client_cpu (unless -1), and stays so
/// after, and to server_cpu for the phases there.
///
/// Returns navenv-shm-bench --json's object: "bench" ("shm"); the options "group_size",
/// "groups", "repeats", "seconds", "server_cpu", "client_cpu"; "dataset" (its name); "num_envs";
/// "steps_per_second" (served); "inprocess_steps_per_second" (on the server's CPU,
/// "inprocess_cpu"); "inprocess_client_cpu_steps_per_second" (the server CPU's rate when there
/// is no second CPU); "inprocess_steps_per_second_by_cpu"; "client_over_server_cpu_speed";
/// "ratio" (served over in-process); "roundtrip_us_p50", "roundtrip_us_p99",
/// "roundtrip_samples"; "inprocess_group_us_p50" and "latency_ratio" (it over the round trip's
/// p50); "server_cpu_share", "inprocess_cpu_share" and "ratio_per_cpu_second" (the ratio of
/// steps per CPU-second); "load_average"; the per-repeat rates "repeat_steps_per_second",
/// "repeat_inprocess_steps_per_second" and "repeat_inprocess_client_cpu_steps_per_second"
/// (empty without a second CPU). A figure that is not finite (over a CPU share of 0, on a very
/// short phase) is dumped as null.
///
/// Throws std::invalid_argument on options out of range, std::runtime_error if the dataset, the
/// config, the server or the client fails, or if the server does not exit with 0.
nlohmann::json run_shm_bench(const ShmBenchOptions& o);

}  // namespace navenv::protocol
