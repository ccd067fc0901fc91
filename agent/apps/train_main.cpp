// navenv-train: the learner process. PPO / Lagrangian PPO on navenv, with the envs in a
// navenv-server (spawned as a child, or attached by name; group double buffering) or in this
// process (sequential baseline). Writes runs/X/{config.json, metrics.csv, checkpoint.json,
// checkpoints/, policy.json}. Under mpirun, each of R ranks drives its own envs and they train
// one policy (agent/include/navenv/agent/collective.hpp); rank 0 writes the run folder.
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "env_stepper.hpp"
#include "navenv/agent/checkpoint.hpp"
#include "navenv/agent/config.hpp"
#include "navenv/agent/learner.hpp"
#include "navenv/agent/metrics.hpp"
#include "navenv/util/affinity.hpp"
#include "navenv/env/config.hpp"
#include "navenv/env/dataset.hpp"
#include "navenv/env/env.hpp"
#include "navenv/util/child_process.hpp"
#include "navenv/util/run_lock.hpp"
#ifdef NAVENV_HAVE_PROTOCOL
#include "navenv/protocol/segment.hpp"
#endif
#include "navenv/util/cli.hpp"
#ifdef NAVENV_HAVE_MPI
#include "mpi_collective.hpp"
#endif

namespace fs = std::filesystem;
using namespace navenv;
using namespace navenv::agent;
using Clock = std::chrono::steady_clock;

// The learner's bound on num_envs is the vector env's (the agent library cannot include it).
static_assert(navenv::agent::kMaxNumEnvs == navenv::kMaxEnvs);

namespace {

std::atomic<bool> g_stop{false};
static_assert(std::atomic<bool>::is_always_lock_free, "set from a signal handler");
extern "C" void on_signal(int) { g_stop.store(true, std::memory_order_relaxed); }

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

std::string hms(double s) {
  const long t = static_cast<long>(s);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  return buf;
}

/// Episodes that ended during one iteration (spec section 7 fields).
struct EpisodeStats {
  long episodes = 0, success = 0, collision = 0, timeout = 0;
  double ret = 0, cost = 0, length = 0, min_clearance = 0;
  void add(const GroupArrays& g) {
    for (int i = 0; i < g.count; ++i) {
      const auto o = static_cast<Outcome>(g.out.outcome[i]);
      if (o == Outcome::none) continue;
      ++episodes;
      success += o == Outcome::success;
      collision += o == Outcome::collision;
      timeout += o == Outcome::timeout;
      ret += g.out.episode_return[i];
      cost += g.out.episode_cost[i];
      length += g.out.episode_length[i];
      min_clearance += g.out.episode_min_clearance[i];
    }
  }
  double mean(double s) const {
    return episodes ? s / static_cast<double>(episodes) : std::nan("");
  }
  double pct(long n) const {
    return episodes ? 100.0 * static_cast<double>(n) / static_cast<double>(episodes) : std::nan("");
  }
  /// The episodes of all ranks; `stop` becomes true on every rank if it was on any.
  void merge(Collective& comm, bool& stop) {
    if (comm.size() == 1) return;
    double v[] = {static_cast<double>(episodes),
                  static_cast<double>(success),
                  static_cast<double>(collision),
                  static_cast<double>(timeout),
                  ret,
                  cost,
                  length,
                  min_clearance,
                  stop ? 1.0 : 0.0};
    comm.sum(v, std::size(v));
    episodes = std::lround(v[0]);
    success = std::lround(v[1]);
    collision = std::lround(v[2]);
    timeout = std::lround(v[3]);
    ret = v[4];
    cost = v[5];
    length = v[6];
    min_clearance = v[7];
    stop = v[8] > 0;
  }
};

/// The ranks' parameters differ (checked at every checkpoint); nothing is saved.
struct RanksDiverged : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Where this process runs, for names that must not collide between ranks or machines.
std::string host_name() {
  char h[256] = {};
  if (::gethostname(h, sizeof h - 1) != 0) return "host";
  std::string s;
  for (char ch : std::string(h)) {  // server names allow letters, digits, '.', '_', '-'
    const bool ok =
        std::isalnum(static_cast<unsigned char>(ch)) || ch == '.' || ch == '_' || ch == '-';
    s += ok ? ch : '_';
  }
  return s.empty() ? "host" : s.substr(0, 64);
}

struct Options {
  std::string config, server, dataset, out, resume, server_bin;
  bool spawn = false, in_process = false, quiet = false, overwrite = false;
  std::optional<std::uint64_t> seed;
  std::optional<std::int64_t> steps;
  int cpu = -1;
  double mpi_timeout = 120;  // seconds one collective may wait for the other ranks
};

// ---- config and run folder ---------------------------------------------------------------

struct Configs {
  AgentConfig agent;
  EnvConfig env;
};

/// The agent's fields of --config (command-line overrides applied) and its optional "env" object.
Configs load_configs(const Options& o) {
  nlohmann::json j = read_json_file(o.config, "agent config");
  if (!j.is_object()) throw std::runtime_error(o.config + ": expected a JSON object");
  nlohmann::json env_j = nlohmann::json::object();
  if (j.contains("env")) {
    env_j = j.at("env");
    j.erase("env");
  }
  Configs c{agent_config_from_json(j, o.config), {}};
  if (o.seed) c.agent.seed = *o.seed;
  if (o.steps) c.agent.total_steps = *o.steps;
  validate(c.agent, "command line");
  c.env = env_config_from_json(env_j, o.config + ": env");
  return c;
}

/// What the ranks of one run must agree on: the agent config (--seed and --steps applied: each
/// rank's own seed is derived from it) and the env config. Not what may differ per rank: the
/// update threads (same bytes with one or two), --server names ({rank}), --cpu, --out and
/// --resume (read by rank 0 only), --dataset's path (it may lie elsewhere on another machine).
nlohmann::json rank_settings(const Configs& c) {
  nlohmann::json j = to_json(c.agent);
  j.erase("update_threads");
  j["env"] = to_json(c.env);
  return j;
}

/// The files of a run in `out` (none when it is new).
std::vector<fs::path> run_files(const fs::path& out) {
  std::vector<fs::path> files;
  for (const char* name : {"config.json", "metrics.csv", "checkpoint.json", "policy.json"})
    if (fs::exists(out / name)) files.push_back(out / name);
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(out / "checkpoints", ec))
    if (e.path().filename().string().rfind("iter_", 0) == 0) files.push_back(e.path());
  return files;
}

/// An earlier run in --out is continued (--resume) or replaced (--overwrite), never silently
/// mixed with a new one.
void claim_run_folder(const Options& o) {
  const fs::path out(o.out);
  const std::vector<fs::path> earlier = run_files(out);
  if (earlier.empty() || !o.resume.empty()) return;
  if (!o.overwrite)
    throw std::runtime_error("--out " + o.out + " holds an earlier run (" +
                             earlier.front().filename().string() + "); give --resume " +
                             (out / "checkpoint.json").string() +
                             " to continue it, --overwrite to replace it, or another --out");
  for (const fs::path& f : earlier) fs::remove(f);
}

/// Creates the run folder and writes env_config.json (a spawned server reads it).
void prepare_run_folder(const fs::path& out, const EnvConfig& env_cfg) {
  fs::create_directories(out / "checkpoints");
  write_json_atomic(to_json(env_cfg), (out / "env_config.json").string());
}

// ---- where the envs are stepped ----------------------------------------------------------

/// The envs and what they need. Members go in reverse order: the client detaches, then the
/// server stops, then the scenario goes.
struct EnvSource {
  std::string mode;  // "in-process", "server" or "spawn-server"
  std::unique_ptr<Scenario> scenario;
  ChildProcess server;
  std::string server_name;  // of the spawned server
  std::unique_ptr<apps::EnvStepper> stepper;

  EnvSource() = default;
  EnvSource(EnvSource&&) = default;
  EnvSource& operator=(EnvSource&&) = delete;
  ~EnvSource() {
    try {
      close();
    } catch (...) {  // a destructor cannot report; the server was at least signalled
    }
  }

  void close() {
    stepper.reset();
    if (server.pid() <= 0) return;
    server.signal(SIGCONT);  // a stopped server would not see the SIGTERM of stop()
    const ExitStatus status = server.stop();
#ifdef NAVENV_HAVE_PROTOCOL
    // A server that did not exit cleanly may have left its segment; its name is ours.
    if (!status.exited() || status.exit_status() != 0)
      protocol::Segment::remove_if_server(server_name, static_cast<int>(server.pid()));
#else
    (void)status;
#endif
  }
};

std::string find_server_binary(const std::string& given) {
  if (!given.empty()) {
    if (!fs::exists(given)) throw std::runtime_error("--server-bin " + given + ": no such file");
    return given;
  }
  const fs::path p = fs::path(program_dir()) / "navenv-server";
  if (fs::exists(p)) return fs::canonical(p).string();
  throw std::runtime_error(
      "--spawn-server: navenv-server not found beside navenv-train "
      "(build it, or give --server-bin)");
}

/// Connects to the spawned server, retrying while it starts and failing fast if it died.
std::unique_ptr<apps::EnvStepper> connect_child(ChildProcess& child, const std::string& name,
                                                const fs::path& log) {
  const auto t0 = Clock::now();
  while (true) {
    if (const auto status = child.try_wait())
      throw std::runtime_error("navenv-server " + status->text() +
                               " before accepting the learner; see " + log.string());
    try {
      return apps::connect_server(name, 1.0);
    } catch (const std::exception& e) {
      if (seconds_since(t0) > 60.0)
        throw std::runtime_error(
            std::string("navenv-server did not accept the learner within 60 s: ") + e.what());
    }
  }
}

void open_in_process(const Options& o, const Configs& c, const Collective& comm, EnvSource& s) {
  if (o.dataset.empty()) throw std::runtime_error("--dataset is required with --in-process");
  s.scenario = std::make_unique<Scenario>(load_dataset(o.dataset, c.env.vehicle), c.env);
  const AgentConfig& cfg = c.agent;
  s.stepper = std::make_unique<apps::InProcessStepper>(
      *s.scenario,
      VecEnvConfig{cfg.num_envs, Split::train, TaskOrder::random, rank_seed(cfg.seed, comm.rank())},
      cfg.groups);
}

/// --server NAME; with several ranks each needs its own server: "{rank}" in NAME is the rank.
std::string server_name_of(const std::string& given, const Collective& comm) {
  const std::string key = "{rank}";
  const auto at = given.find(key);
  if (at == std::string::npos) {
    if (comm.size() > 1)
      throw std::runtime_error("--server " + given + ": the " + std::to_string(comm.size()) +
                               " ranks need a server each; put {rank} in the name (--server " +
                               given + "-{rank} attaches rank r to " + given + "-r)");
    return given;
  }
  std::string name = given;
  name.replace(at, key.size(), std::to_string(comm.rank()));
  return name;
}

void attach_server(const Options& o, const Collective& comm, EnvSource& s) {
  const std::string name = server_name_of(o.server, comm);
  s.stepper = apps::connect_server(name, 10.0);
  // Training on the held-out split would go unnoticed until the results look too good.
  const std::string split = s.stepper->spec().at("split").get<std::string>();
  if (split != "train")
    throw std::runtime_error("server '" + name + "' serves the " + split +
                             " split; training draws from train (start it with --split train)");
}

/// Rank 0's server files (env_config.json it reads, server.log) are in the run folder; another
/// rank's, possibly on another machine, in a folder of its own under TMPDIR.
fs::path rank_files_dir(const fs::path& out, const Collective& comm) {
  if (comm.rank() == 0) return out;
  const char* tmp = std::getenv("TMPDIR");
  return fs::path(tmp && *tmp ? tmp : "/tmp") /
         ("navenv-train-" + host_name() + "-" + std::to_string(::getpid()) + "-r" +
          std::to_string(comm.rank()));
}

void spawn_server(const Options& o, const Configs& c, const fs::path& files, const Collective& comm,
                  EnvSource& s) {
  if (o.dataset.empty()) throw std::runtime_error("--dataset is required with --spawn-server");
  const AgentConfig& cfg = c.agent;
  const std::string bin = find_server_binary(o.server_bin);
  // Unique across the machines and ranks of a job: host, pid and rank.
  const std::string name = comm.size() == 1
                               ? "train-" + std::to_string(::getpid())
                               : "train-" + host_name() + "-" + std::to_string(::getpid()) + "-r" +
                                     std::to_string(comm.rank());
  if (comm.rank() != 0) {
    fs::create_directories(files);
    write_json_atomic(to_json(c.env), (files / "env_config.json").string());
  }
  std::vector<std::string> args{"--name",     name,
                                "--dataset",  o.dataset,
                                "--split",    "train",
                                "--num-envs", std::to_string(cfg.num_envs),
                                "--groups",   std::to_string(cfg.groups),
                                "--seed",     std::to_string(rank_seed(cfg.seed, comm.rank())),
                                "--config",   (files / "env_config.json").string()};
  if (o.cpu >= 0) {
    const int ncpu = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
    args.insert(args.end(), {"--cpu", std::to_string((o.cpu + 1) % ncpu)});
  }
  SpawnOptions so;
  so.log_file = (files / "server.log").string();
  so.own_process_group = true;  // the terminal's Ctrl-C reaches only us; we stop the server
  s.server = ChildProcess::spawn(bin, args, so);
  s.server_name = name;
  s.stepper = connect_child(s.server, name, files / "server.log");
}

/// The envs by mode: --in-process, --server NAME, or a spawned server (the default when built
/// with the protocol); they must match the config's num_envs and groups.
EnvSource open_envs(const Options& o, const Configs& c, const fs::path& files,
                    const Collective& comm) {
  EnvSource s;
  s.mode = o.in_process ? "in-process" : !o.server.empty() ? "server" : "spawn-server";
  if (s.mode == "spawn-server" && !apps::have_protocol() && !o.spawn) s.mode = "in-process";
  if (s.mode == "in-process")
    open_in_process(o, c, comm, s);
  else if (s.mode == "server")
    attach_server(o, comm, s);
  else
    spawn_server(o, c, files, comm, s);
  const apps::EnvStepper& b = *s.stepper;
  if (b.num_envs() != c.agent.num_envs || b.num_groups() != c.agent.groups)
    throw std::runtime_error(b.describe() + ": serves " + std::to_string(b.num_envs()) +
                             " envs in " + std::to_string(b.num_groups()) + " groups but " +
                             o.config + " asks for num_envs " + std::to_string(c.agent.num_envs) +
                             ", groups " + std::to_string(c.agent.groups));
  return s;
}

// ---- the run's files ---------------------------------------------------------------------

/// config.json: the resolved configs, the stepper and the command line.
void write_resolved_config(const fs::path& out, const Configs& c, const Options& o,
                           const EnvSource& envs, int world_size, int argc, char** argv) {
  nlohmann::json resolved = {
      {"agent", to_json(c.agent)}, {"world_size", world_size},
      {"env", to_json(c.env)},     {"dataset", o.dataset},
      {"backend", envs.mode},      {"backend_detail", envs.stepper->describe()},
      {"resume", o.resume},        {"cpu", o.cpu}};
  std::string cmd;
  for (int i = 0; i < argc; ++i) cmd += std::string(i ? " " : "") + argv[i];
  resolved["command"] = cmd;
  write_json_atomic(resolved, (out / "config.json").string());
}

/// checkpoint.json (what --resume reads) and policy.json after every iteration,
/// checkpoints/iter_N.json every checkpoint_every iterations.
struct Checkpoints {
  fs::path out;
  nlohmann::json meta;
  int every = 1;

  void save_checkpoint(const Learner& learner) const {
    write_json_atomic(checkpoint_to_json(learner, meta), (out / "checkpoint.json").string());
  }
  void save_copies(const Learner& learner, bool final_save) const {
    write_json_atomic(policy_to_json(learner, meta), (out / "policy.json").string());
    if (!final_save && learner.iteration() % every == 0) {
      char name[64];
      std::snprintf(name, sizeof name, "iter_%06lld.json",
                    static_cast<long long>(learner.iteration()));
      write_json_atomic(checkpoint_to_json(learner, meta), (out / "checkpoints" / name).string());
    }
  }
  void save(const Learner& learner, bool final_save) const {
    save_checkpoint(learner);
    save_copies(learner, final_save);
  }
};

/// An iteration's files could not be written; checkpoint.json and metrics.csv keep the last
/// iteration they both hold.
struct SaveFailed : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// The iteration's metrics row and checkpoint: the row stays only if checkpoint.json holds its
/// iteration, so that a resumed run neither repeats nor skips one (MetricsFile).
void commit(const Learner& learner, const MetricsRow& row, const Checkpoints& checkpoints,
            MetricsFile& csv, std::int64_t& committed) {
  const std::string keeps = " (" + (checkpoints.out / "checkpoint.json").string() + " and " +
                            csv.path() + " keep iteration ";
  try {
    csv.append(metrics_csv_row(row));
    try {
      checkpoints.save_checkpoint(learner);
    } catch (...) {
      csv.retract();
      throw;
    }
  } catch (const std::exception& e) {
    throw SaveFailed("iteration " + std::to_string(learner.iteration()) +
                     " not saved: " + e.what() + keeps + std::to_string(committed) + ")");
  }
  committed = learner.iteration();
  try {
    checkpoints.save_copies(learner, false);
  } catch (const std::exception& e) {
    throw SaveFailed(e.what() + keeps + std::to_string(committed) + ")");
  }
}

// ---- the iterations ----------------------------------------------------------------------

/// SIGINT and SIGTERM stop training after the group steps in flight; so does SIGUSR1, which
/// mpirun forwards to every rank (its own Ctrl-C ends the job instead).
void install_stop_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGUSR1, &sa, nullptr);
}

/// Iterations until total_steps, which counts the steps of all ranks.
std::int64_t total_iterations(const AgentConfig& cfg, int world_size) {
  const std::int64_t batch = cfg.batch_size() * world_size;
  return (cfg.total_steps + batch - 1) / batch;
}

/// The ranks must hold the same learned state; names those that differ from rank 0.
void check_ranks_agree(const Learner& learner) {
  Collective& comm = learner.collective();
  const std::vector<std::uint64_t> sums = comm.allgather(learner.state_checksum());
  std::string differ;
  for (std::size_t r = 1; r < sums.size(); ++r)
    if (sums[r] != sums[0]) differ += (differ.empty() ? "" : ", ") + std::to_string(r);
  if (differ.empty()) return;
  throw RanksDiverged("iteration " + std::to_string(learner.iteration()) +
                      ": the learned state of rank(s) " + differ +
                      " differs from rank 0's (state checksums); the ranks no longer train one "
                      "policy, nothing saved");
}

/// One rollout through the group pipeline and the bootstrap values; false if a signal stopped
/// it. Every group gets its first actions and is submitted; then whenever a group comes back,
/// it is recorded and sent off again, so the server steps one group while we compute the next
/// actions of another.
bool rollout(Learner& learner, apps::EnvStepper& stepper, int steps, EpisodeStats& ep,
             std::vector<int>& steps_done) {
  // Ranks finish their rollouts together; a signal stops them after the next update instead.
  const bool interruptible = learner.collective().size() == 1;
  const int G = stepper.num_groups();
  std::fill(steps_done.begin(), steps_done.end(), 0);
  for (int g = 0; g < G; ++g) {
    const auto& io = stepper.group(g);
    learner.act(io.first, io.count, io.out.obs, io.actions);
    stepper.submit_step(g);
  }
  while (stepper.pending() > 0) {
    const int g = stepper.collect();
    const auto& io = stepper.group(g);
    learner.record(io.first, io.count, io.out.reward, io.out.cost, io.out.terminated,
                   io.out.truncated, io.out.final_obs);
    ep.add(io);
    if (++steps_done[static_cast<std::size_t>(g)] < steps &&
        !(interruptible && g_stop.load(std::memory_order_relaxed))) {
      learner.act(io.first, io.count, io.out.obs, io.actions);
      stepper.submit_step(g);
    }
  }
  if (interruptible && g_stop.load()) return false;
  for (int g = 0; g < G; ++g) {
    const auto& io = stepper.group(g);
    learner.bootstrap(io.first, io.count, io.out.obs);
  }
  return true;
}

MetricsRow metrics_row(const Learner& learner, std::int64_t batch, const EpisodeStats& ep,
                       const UpdateStats& us, double rollout_s, double iter_s, double wall) {
  MetricsRow r;
  // Every rank's steps/s this iteration (its own batch over its own iteration time).
  const double mine = static_cast<double>(batch) / iter_s;
  const std::vector<double> ranks = learner.collective().allgather(&mine, 1);
  r.world_size = learner.collective().size();
  r.rank_steps_per_s_min = *std::min_element(ranks.begin(), ranks.end());
  r.rank_steps_per_s_max = *std::max_element(ranks.begin(), ranks.end());
  batch *= r.world_size;  // the global batch
  r.iteration = learner.iteration();
  r.env_steps = learner.global_step();
  r.wall_time_s = wall;
  r.steps_per_s = static_cast<double>(batch) / iter_s;
  r.rollout_steps_per_s = static_cast<double>(batch) / rollout_s;
  r.rollout_s = rollout_s;
  r.update_s = us.seconds;
  r.episodes = ep.episodes;
  r.mean_return = ep.mean(ep.ret);
  r.mean_episode_cost = ep.mean(ep.cost);
  r.mean_episode_length = ep.mean(ep.length);
  r.success_rate = ep.pct(ep.success);
  r.collision_rate = ep.pct(ep.collision);
  r.timeout_rate = ep.pct(ep.timeout);
  r.mean_min_clearance = ep.mean(ep.min_clearance);
  r.lambda = us.lambda;
  r.learning_rate = us.learning_rate;
  r.pg_loss = us.pg_loss;
  r.v_loss = us.v_loss;
  r.c_loss = us.c_loss;
  r.entropy = us.entropy;
  r.approx_kl = us.approx_kl;
  r.clipfrac = us.clipfrac;
  r.explained_variance = us.explained_variance;
  r.epochs = us.epochs;
  r.update_samples_per_s = us.samples_per_second;
  return r;
}

/// One iteration: rollout, update and its metrics; none if a signal stopped the rollout.
std::optional<MetricsRow> iterate(Learner& learner, apps::EnvStepper& stepper,
                                  const AgentConfig& cfg, Clock::time_point t_start,
                                  std::vector<int>& steps_done, bool& stop) {
  const auto t_iter = Clock::now();
  EpisodeStats ep;
  if (!rollout(learner, stepper, cfg.rollout_steps, ep, steps_done)) return std::nullopt;
  const double rollout_s = seconds_since(t_iter);
  // The multiplier and the metrics see the episodes of all ranks.
  stop = g_stop.load();
  ep.merge(learner.collective(), stop);
  std::optional<double> jc;
  if (ep.episodes > 0) jc = ep.mean(ep.cost);
  const UpdateStats us = learner.update(jc);
  const double iter_s = seconds_since(t_iter);
  return metrics_row(learner, cfg.batch_size(), ep, us, rollout_s, iter_s, seconds_since(t_start));
}

void print_start(const AgentConfig& cfg, const apps::EnvStepper& stepper, const Options& o,
                 int world_size) {
  std::printf(
      "navenv-train: %s, %s, %s on %s; %lld iterations of %lld steps (seed %llu, %d update "
      "thread%s, kernel %s) -> %s\n",
      cfg.uses_cost() ? "LPPO" : "PPO", cfg.lagrangian.c_str(), stepper.describe().c_str(),
      o.dataset.empty() ? "(server's dataset)" : o.dataset.c_str(),
      static_cast<long long>(total_iterations(cfg, world_size)),
      static_cast<long long>(cfg.batch_size() * world_size),
      static_cast<unsigned long long>(cfg.seed), cfg.update_threads,
      cfg.update_threads == 1 ? "" : "s", agent::mlp_kernel(), o.out.c_str());
  std::fflush(stdout);
}

void print_progress(const MetricsRow& r, std::int64_t iters_total) {
  std::printf(
      "iter %4lld/%lld  steps %9lld  %6.0f steps/s  ret %7.1f  cost %6.2f  "
      "SR %5.1f%%  CR %5.1f%%  lambda %.3f  kl %.4f  ent %.2f  roll %.1fs upd %.1fs  %s\n",
      static_cast<long long>(r.iteration), static_cast<long long>(iters_total),
      static_cast<long long>(r.env_steps), r.steps_per_s, r.mean_return, r.mean_episode_cost,
      r.success_rate, r.collision_rate, r.lambda, r.approx_kl, r.entropy, r.rollout_s, r.update_s,
      hms(r.wall_time_s).c_str());
  std::fflush(stdout);
}

/// Iterates until total_steps, writing a metrics row and the checkpoints after each update;
/// true if a signal stopped it. `committed` is the last iteration both hold.
/// Only rank 0 writes (csv is not open on the others).
bool train(Learner& learner, apps::EnvStepper& stepper, const AgentConfig& cfg,
           const Checkpoints& checkpoints, std::optional<MetricsFile>& csv, bool quiet,
           Clock::time_point t_start, std::int64_t& committed) {
  std::vector<int> steps_done(static_cast<std::size_t>(stepper.num_groups()), 0);
  const Collective& comm = learner.collective();
  while (learner.global_step() < cfg.total_steps) {
    bool stop = false;
    const std::optional<MetricsRow> row = iterate(learner, stepper, cfg, t_start, steps_done, stop);
    if (!row) return true;
    if (comm.size() > 1) check_ranks_agree(learner);
    if (comm.rank() == 0) {
      commit(learner, *row, checkpoints, *csv, committed);
      if (!quiet) print_progress(*row, total_iterations(cfg, comm.size()));
    }
    if (stop || (comm.size() == 1 && g_stop.load())) return true;
  }
  return false;
}

#ifdef NAVENV_HAVE_MPI
/// Rank 0's allreduce times, one line per network size (docs/scaling.md reads them).
void print_allreduce_timings(const Collective& comm) {
  const auto* mpi = dynamic_cast<const MpiCollective*>(&comm);
  if (!mpi || comm.rank() != 0) return;
  for (const auto& [n, t] : mpi->average_timings())
    std::printf("navenv-train: allreduce of %zu floats: %lld calls, mean %.1f us\n", n, t.calls,
                t.calls ? 1e6 * t.seconds / static_cast<double>(t.calls) : 0.0);
}
#else
void print_allreduce_timings(const Collective&) {}
#endif

/// Removes a rank's own server folder (not rank 0's: that is the run folder) when it exits.
struct RankFiles {
  fs::path dir;
  bool own = false;
  ~RankFiles() {
    std::error_code ec;
    if (own) fs::remove_all(dir, ec);
  }
};

/// Under mpirun a checkpoint's meta names the ranks that wrote it (absent: one).
int checkpoint_world_size(const nlohmann::json& j) {
  if (!j.contains("meta") || !j.at("meta").contains("world_size")) return 1;
  return j.at("meta").at("world_size").get<int>();
}

int run(const Options& o, Collective& comm, int argc, char** argv) {
  const Configs c = load_configs(o);
  check_same_settings(comm, rank_settings(c));  // before any rank touches a file
  const AgentConfig& cfg = c.agent;
  const fs::path out(o.out);
  const bool lead = comm.rank() == 0;  // writes the run folder
  RunLock lock;  // one trainer per run folder, whatever --resume or --overwrite say
  if (lead) {
    lock = RunLock(o.out, "--out");
    claim_run_folder(o);
    prepare_run_folder(out, c.env);
  }
  RankFiles rank_files{rank_files_dir(out, comm), !lead};
  EnvSource envs = open_envs(o, c, rank_files.dir, comm);
  apps::EnvStepper& stepper = *envs.stepper;
  if (comm.size() > 1) {
    std::printf("navenv-train: %s of %d, pid %d: %s\n", comm.where().c_str(), comm.size(),
                static_cast<int>(::getpid()), stepper.describe().c_str());
    std::fflush(stdout);
  }

  Learner learner(cfg, stepper.obs_dim(), stepper.action_bounds().low,
                  stepper.action_bounds().high);
  learner.set_collective(comm);
  // After the learner started its update helper, which stays free to run on any CPU.
  navenv::pin_this_thread(o.cpu);
  if (!o.resume.empty() && lead) {
    const nlohmann::json j = read_json_file(o.resume, "checkpoint");
    load_checkpoint(learner, j, o.resume);
    if (checkpoint_world_size(j) != comm.size())
      std::printf(
          "navenv-train: %s was written by %d rank(s), resuming with %d (the learned "
          "state is global; each rank keeps num_envs, so the batch changes)\n",
          o.resume.c_str(), checkpoint_world_size(j), comm.size());
  }
  broadcast_state(learner);  // rank 0's parameters (fresh or resumed) on every rank
  std::optional<MetricsFile> csv;
  nlohmann::json meta = {
      {"env_config", to_json(c.env)}, {"dataset", o.dataset}, {"backend", envs.mode}};
  if (comm.size() > 1) meta["world_size"] = comm.size();
  if (lead) {
    write_resolved_config(out, c, o, envs, comm.size(), argc, argv);
    // Resumed: the rows after the checkpoint's iteration had no checkpoint; they go.
    csv.emplace((out / "metrics.csv").string(),
                o.resume.empty() ? std::nullopt : std::optional<std::int64_t>(learner.iteration()));
  }
  install_stop_handlers();
  const Checkpoints checkpoints{out, meta, cfg.checkpoint_every};
  if (lead) print_start(cfg, stepper, o, comm.size());

  const auto t_start = Clock::now();
  stepper.reset_all();
  bool interrupted = false;
  std::int64_t committed = learner.iteration();
  try {
    interrupted = train(learner, stepper, cfg, checkpoints, csv, o.quiet, t_start, committed);
  } catch (const RanksDiverged&) {
    throw;
  } catch (const SaveFailed&) {
    throw;  // saving again would write an iteration metrics.csv does not hold
  } catch (const NonFiniteError& e) {
    // The diverged weights are not saved: the files keep the last finite iteration.
    throw std::runtime_error(std::string(e.what()) + "; not saved, " +
                             (fs::exists(out / "checkpoint.json")
                                  ? (out / "checkpoint.json").string() + " keeps iteration " +
                                        std::to_string(learner.iteration())
                                  : std::string("no finite iteration to keep")) +
                             " (lower learning_rate or init_log_std)");
  } catch (const std::exception& e) {
    // A dead server or a refused step: keep what was learned up to the last update.
    learner.restart_rollout();
    if (!lead) throw;
    if (learner.iteration() != committed)  // updated, but its row and checkpoint not written
      throw std::runtime_error(std::string(e.what()) + " (" + (out / "checkpoint.json").string() +
                               " keeps iteration " + std::to_string(committed) + ")");
    checkpoints.save(learner, true);
    throw std::runtime_error(std::string(e.what()) + " (checkpoint of iteration " +
                             std::to_string(learner.iteration()) + " saved to " +
                             (out / "checkpoint.json").string() + ")");
  }
  learner.restart_rollout();  // an interrupted rollout is not trained on
  if (lead) checkpoints.save(learner, true);
  envs.close();
  print_allreduce_timings(comm);
  if (lead)
    std::printf("navenv-train: %s after %lld steps (%s); checkpoint %s, policy %s\n",
                interrupted ? "interrupted, stopped cleanly" : "done",
                static_cast<long long>(learner.global_step()), hms(seconds_since(t_start)).c_str(),
                (out / "checkpoint.json").c_str(), (out / "policy.json").c_str());
  return interrupted ? 130 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"navenv-train: PPO / Lagrangian PPO on navenv (the learner process)"};
  Options o;
  app.add_option("--config", o.config, "agent config JSON (agent/configs/ppo.json or lppo.json)")
      ->required()
      ->check(navenv::cli::non_empty_path())
      ->check(CLI::ExistingFile);
  auto* server = app.add_option("--server", o.server, "attach to a running navenv-server by name");
  auto* spawn =
      app.add_flag("--spawn-server", o.spawn,
                   "start navenv-server as a child process with the config's num_envs/groups/seed "
                   "(the default when built with the protocol)");
  auto* inproc = app.add_flag("--in-process", o.in_process,
                              "step the envs in this process (sequential baseline)");
  server->excludes(spawn)->excludes(inproc);
  spawn->excludes(inproc);
  app.add_option("--dataset", o.dataset,
                 "dataset JSON (datasets/safety.json); required unless --server")
      ->check(navenv::cli::non_empty_path())
      ->check(CLI::ExistingFile);
  app.add_option("--out", o.out, "run directory (runs/X)")
      ->required()
      ->check(navenv::cli::non_empty_path());
  app.add_option("--seed", o.seed, "override the config's seed")
      ->check(navenv::cli::unsigned_integer());
  app.add_option("--steps", o.steps, "override the config's total_steps")
      ->check(navenv::cli::integer<std::int64_t>(1, std::numeric_limits<std::int64_t>::max()));
  app.add_option("--resume", o.resume, "full checkpoint to continue from (runs/X/checkpoint.json)")
      ->check(navenv::cli::non_empty_path())
      ->check(CLI::ExistingFile);
  app.add_option("--cpu", o.cpu,
                 "pin the learner's main thread to this CPU (a spawned server gets the next one; "
                 "the second update thread is not pinned)")
      ->check(navenv::cli::cpu(false));
  app.add_option("--server-bin", o.server_bin, "navenv-server binary for --spawn-server")
      ->check(navenv::cli::non_empty_path());
  app.add_flag("--quiet", o.quiet, "no progress lines");
  app.add_flag("--overwrite", o.overwrite,
               "replace an earlier run in --out (without it, or --resume, such an --out is "
               "refused)");
  app.add_option("--mpi-timeout", o.mpi_timeout,
                 "under mpirun: seconds one collective call may wait for the other ranks before "
                 "this rank ends the job, naming itself (a stopped or stuck rank); 0: no limit")
      ->capture_default_str()
      ->check(navenv::cli::range(0.0, 1e6));
  NAVENV_CLI_PARSE(app, argc, argv);
#ifdef NAVENV_HAVE_MPI
  // Only under mpirun: a plain run never initialises MPI.
  std::unique_ptr<MpiSession> mpi;
  std::unique_ptr<MpiCollective> world;
  if (launched_by_mpi()) {
    try {
      mpi = std::make_unique<MpiSession>(argc, argv);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "navenv-train: error: %s\n", e.what());
      return 1;
    }
    world = std::make_unique<MpiCollective>(o.mpi_timeout);
  }
  Collective& comm = world ? static_cast<Collective&>(*world) : single_process();
#else
  if (std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMIX_RANK")) {
    std::fprintf(stderr,
                 "navenv-train: error: started by mpirun, but this build has no MPI (install "
                 "libopenmpi-dev and reconfigure)\n");
    return 1;
  }
  Collective& comm = single_process();
#endif
  try {
    return run(o, comm, argc, argv);
  } catch (const std::exception& e) {
    if (comm.size() == 1) {
      std::fprintf(stderr, "navenv-train: error: %s\n", e.what());
      return 1;
    }
    // The other ranks wait in a collective for this one: end them all (MPI_Abort). The envs,
    // the server child and this rank's files were released on the way out of run().
    std::fprintf(stderr, "navenv-train: error on %s of %d: %s\n", comm.where().c_str(), comm.size(),
                 e.what());
#ifdef NAVENV_HAVE_MPI
    MpiSession::abort(1);
#endif
    return 1;
  }
}
