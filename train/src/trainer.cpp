#include "navenv/train/trainer.hpp"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <thread>
#include <vector>

#include "navenv/agent/checkpoint.hpp"
#include "navenv/agent/learner.hpp"
#include "navenv/agent/metrics.hpp"
#include "navenv/env/dataset.hpp"
#include "navenv/env/env_stepper.hpp"
#include "navenv/env/scenario.hpp"
#include "navenv/train/checkpoints.hpp"
#include "navenv/train/metrics_row.hpp"
#include "navenv/train/ranks.hpp"
#include "navenv/train/rollout.hpp"
#include "navenv/train/run_folder.hpp"
#include "navenv/train/stop.hpp"
#include "navenv/util/affinity.hpp"
#include "navenv/util/json_file.hpp"
#ifdef NAVENV_HAVE_PROTOCOL
#include "navenv/protocol/launch.hpp"
#include "navenv/protocol/served_stepper.hpp"
#endif

namespace navenv::train {

namespace fs = std::filesystem;
using agent::Collective;
using agent::Learner;
using Clock = std::chrono::steady_clock;

// The learner's bound on num_envs is the vector env's (the agent library cannot include it).
static_assert(agent::kMaxNumEnvs == kMaxEnvs);

namespace {

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

std::string hms(double s) {
  const long t = static_cast<long>(s);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  return buf;
}

/// The ranks' parameters differ (checked at every iteration); nothing is saved.
struct RanksDiverged : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// ---- where the envs are stepped ----------------------------------------------------------

/// The envs and what they need. Members go in reverse order: the client detaches, then the
/// server stops, then the scenario goes.
struct Envs {
  Backend backend = Backend::in_process;
  std::unique_ptr<Scenario> scenario;
#ifdef NAVENV_HAVE_PROTOCOL
  protocol::ServerChild server;  // a spawned server
#endif
  std::unique_ptr<EnvStepper> stepper;

  Envs() = default;
  Envs(Envs&&) = default;
  Envs& operator=(Envs&&) = delete;
  ~Envs() {
    try {
      close();
    } catch (...) {  // a destructor cannot report; the server was at least signalled
    }
  }

  void close() {
    stepper.reset();
#ifdef NAVENV_HAVE_PROTOCOL
    if (server.started()) server.stop();
#endif
  }
};

std::unique_ptr<EnvStepper> connect_server(const std::string& name, double timeout_s) {
#ifdef NAVENV_HAVE_PROTOCOL
  return std::make_unique<protocol::ServedStepper>(name, timeout_s);
#else
  (void)timeout_s;
  throw std::runtime_error("--server " + name +
                           ": this build has no protocol library (navenv::protocol)");
#endif
}

void open_in_process(const TrainOptions& o, const Configs& c, const Collective& comm, Envs& s) {
  if (o.dataset.empty()) throw std::runtime_error("--dataset is required with --in-process");
  s.scenario = std::make_unique<Scenario>(load_dataset(o.dataset, c.env.vehicle), c.env);
  const agent::AgentConfig& cfg = c.agent;
  s.stepper =
      std::make_unique<InProcessStepper>(*s.scenario,
                                         VecEnvConfig{cfg.num_envs, Split::train, TaskOrder::random,
                                                      agent::rank_seed(cfg.seed, comm.rank())},
                                         cfg.groups);
}

void attach_server(const TrainOptions& o, const Collective& comm, Envs& s) {
  const std::string name = server_name_for_rank(o.server, comm);
  s.stepper = connect_server(name, 10.0);
  // Training on the held-out split would go unnoticed until the results look too good.
  const std::string split = s.stepper->spec().at("split").get<std::string>();
  if (split != "train")
    throw std::runtime_error("server '" + name + "' serves the " + split +
                             " split; training draws from train (start it with --split train)");
}

#ifdef NAVENV_HAVE_PROTOCOL
void spawn_server(const TrainOptions& o, const Configs& c, const fs::path& files,
                  const Collective& comm, Envs& s) {
  if (o.dataset.empty()) throw std::runtime_error("--dataset is required with --spawn-server");
  const agent::AgentConfig& cfg = c.agent;
  const std::string bin = protocol::server_binary(o.server_bin, "--server-bin");
  if (comm.rank() != 0) {  // rank 0's is the run folder's
    fs::create_directories(files);
    write_json_atomic(to_json(c.env), (files / "env_config.json").string());
  }
  protocol::ServerFlags flags;
  flags.name = spawned_server_name(comm);
  flags.dataset = o.dataset;
  flags.split = "train";
  flags.num_envs = cfg.num_envs;
  flags.groups = cfg.groups;
  flags.seed = agent::rank_seed(cfg.seed, comm.rank());
  flags.config = (files / "env_config.json").string();
  if (o.cpu >= 0) {
    const int ncpu = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
    flags.cpu = (o.cpu + 1) % ncpu;
  }
  SpawnOptions so;
  so.log_file = (files / "server.log").string();
  so.own_process_group = true;  // the terminal's Ctrl-C reaches only us; we stop the server
  s.server = protocol::ServerChild(bin, flags, so);
  s.stepper = protocol::connect_when_ready(s.server.process(), *so.log_file, 60.0, [&] {
    return std::unique_ptr<EnvStepper>(std::make_unique<protocol::ServedStepper>(flags.name, 1.0));
  });
}
#endif

/// The envs of o's backend; they must match the config's num_envs and groups.
Envs open_envs(const TrainOptions& o, const Configs& c, const fs::path& files,
               const Collective& comm) {
  Envs s;
  s.backend = o.in_process        ? Backend::in_process
              : !o.server.empty() ? Backend::server
                                  : Backend::spawn_server;
#ifdef NAVENV_HAVE_PROTOCOL
  (void)files;
  switch (s.backend) {
    case Backend::in_process: open_in_process(o, c, comm, s); break;
    case Backend::server: attach_server(o, comm, s); break;
    case Backend::spawn_server: spawn_server(o, c, files, comm, s); break;
  }
#else
  (void)files;
  if (s.backend == Backend::spawn_server && o.spawn)
    throw std::runtime_error("--spawn-server: this build has no protocol library");
  if (s.backend == Backend::server)
    attach_server(o, comm, s);
  else
    s.backend = Backend::in_process, open_in_process(o, c, comm, s);
#endif
  const EnvStepper& b = *s.stepper;
  if (b.num_envs() != c.agent.num_envs || b.num_groups() != c.agent.groups)
    throw std::runtime_error(b.describe() + ": serves " + std::to_string(b.num_envs()) +
                             " envs in " + std::to_string(b.num_groups()) + " groups but " +
                             o.config + " asks for num_envs " + std::to_string(c.agent.num_envs) +
                             ", groups " + std::to_string(c.agent.groups));
  return s;
}

// ---- the run's files ---------------------------------------------------------------------

/// config.json: the resolved configs, the stepper and the command line.
void write_resolved_config(const RunFolder& folder, const Configs& c, const TrainOptions& o,
                           const Envs& envs, int world_size) {
  nlohmann::json resolved = {{"agent", to_json(c.agent)},
                             {"world_size", world_size},
                             {"env", to_json(c.env)},
                             {"dataset", o.dataset},
                             {"backend", backend_name(envs.backend)},
                             {"backend_detail", envs.stepper->describe()},
                             {"resume", o.resume},
                             {"cpu", o.cpu},
                             {"command", o.command_line}};
  write_json_atomic(resolved, folder.config_path().string());
}

/// Under mpirun a checkpoint's meta names the ranks that wrote it (absent: one).
int checkpoint_world_size(const nlohmann::json& j) {
  if (!j.contains("meta") || !j.at("meta").contains("world_size")) return 1;
  return j.at("meta").at("world_size").get<int>();
}

/// Removes a rank's own server folder (not rank 0's: that is the run folder) when it exits.
struct RankFiles {
  fs::path dir;
  bool own = false;
  ~RankFiles() {
    std::error_code ec;
    if (own) fs::remove_all(dir, ec);
  }
};

// ---- the iterations ----------------------------------------------------------------------

/// Iterations until total_steps, which counts the steps of all ranks.
std::int64_t total_iterations(const agent::AgentConfig& cfg, int world_size) {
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

/// One iteration: rollout, update and its metrics; none if a signal stopped the rollout.
std::optional<agent::MetricsRow> iterate(Learner& learner, EnvStepper& stepper, Rollout& rollout,
                                         Clock::time_point t_start, bool& stop) {
  const agent::AgentConfig& cfg = learner.config();
  const auto t_iter = Clock::now();
  EpisodeStats ep;
  if (!rollout.run(learner, stepper, cfg.rollout_steps, ep)) return std::nullopt;
  IterationTimes times;
  times.rollout = seconds_since(t_iter);
  // The multiplier and the metrics see the episodes of all ranks.
  stop = stop_requested();
  merge_over_ranks(ep, learner.collective(), stop);
  std::optional<double> mean_episode_cost;
  if (ep.episodes > 0) mean_episode_cost = ep.mean_cost();
  const agent::UpdateStats us = learner.update(mean_episode_cost);
  times.iteration = seconds_since(t_iter);
  times.wall = seconds_since(t_start);
  return metrics_row(learner, cfg.batch_size(), ep, us, times);
}

void print_start(const agent::AgentConfig& cfg, const EnvStepper& stepper, const TrainOptions& o,
                 int world_size) {
  std::printf(
      "navenv-train: %s, %s, %s on %s; %lld iterations of %lld steps (seed %llu, %d update "
      "thread%s, kernel %s) -> %s\n",
      cfg.uses_cost() ? "LPPO" : "PPO", agent::to_string(cfg.lagrangian),
      stepper.describe().c_str(), o.dataset.empty() ? "(server's dataset)" : o.dataset.c_str(),
      static_cast<long long>(total_iterations(cfg, world_size)),
      static_cast<long long>(cfg.batch_size() * world_size),
      static_cast<unsigned long long>(cfg.seed), cfg.update_threads,
      cfg.update_threads == 1 ? "" : "s", agent::mlp_kernel(), o.out.c_str());
  std::fflush(stdout);
}

void print_progress(const agent::MetricsRow& r, std::int64_t iters_total) {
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
bool iterate_until_done(Learner& learner, EnvStepper& stepper, const Checkpoints& checkpoints,
                        std::optional<agent::MetricsFile>& csv, bool quiet,
                        Clock::time_point t_start, std::int64_t& committed) {
  const agent::AgentConfig& cfg = learner.config();
  Rollout rollout(stepper.num_groups());
  const Collective& comm = learner.collective();
  while (learner.global_step() < cfg.total_steps) {
    bool stop = false;
    const std::optional<agent::MetricsRow> row = iterate(learner, stepper, rollout, t_start, stop);
    if (!row) return true;
    if (comm.size() > 1) check_ranks_agree(learner);
    if (comm.rank() == 0) {
      commit(learner, *row, checkpoints, *csv, committed);
      if (!quiet) print_progress(*row, total_iterations(cfg, comm.size()));
    }
    if (stop || (comm.size() == 1 && stop_requested())) return true;
  }
  return false;
}

/// What a failure during the iterations leaves: the error, with the iteration the run folder
/// keeps (saving the learner where that is still consistent).
[[noreturn]] void fail(const std::exception& e, Learner& learner, const Checkpoints& checkpoints,
                       bool lead, std::int64_t committed) {
  const std::string ckpt = checkpoints.checkpoint_path().string();
  if (const auto* nf = dynamic_cast<const agent::NonFiniteError*>(&e))
    // The diverged weights are not saved: the files keep the last finite iteration.
    throw std::runtime_error(std::string(nf->what()) + "; not saved, " +
                             (fs::exists(ckpt)
                                  ? ckpt + " keeps iteration " + std::to_string(learner.iteration())
                                  : std::string("no finite iteration to keep")) +
                             " (lower learning_rate or init_log_std)");
  // A dead server or a refused step: keep what was learned up to the last update.
  learner.restart_rollout();
  if (!lead) throw;
  if (learner.iteration() != committed)  // updated, but its row and checkpoint not written
    throw std::runtime_error(std::string(e.what()) + " (" + ckpt + " keeps iteration " +
                             std::to_string(committed) + ")");
  checkpoints.save(learner, true);
  throw std::runtime_error(std::string(e.what()) + " (checkpoint of iteration " +
                           std::to_string(learner.iteration()) + " saved to " + ckpt + ")");
}

}  // namespace

const char* backend_name(Backend b) {
  switch (b) {
    case Backend::in_process: return "in-process";
    case Backend::server: return "server";
    case Backend::spawn_server: return "spawn-server";
  }
  return "?";
}

Configs load_configs(const TrainOptions& o) {
  nlohmann::json j = read_json_file(o.config, "agent config");
  if (!j.is_object()) throw std::runtime_error(o.config + ": expected a JSON object");
  const EnvConfig env = env_config_of_agent_file(j, o.config);
  j.erase("env");
  Configs c{agent::agent_config_from_json(j, o.config), env};
  if (o.seed) c.agent.seed = *o.seed;
  if (o.steps) c.agent.total_steps = *o.steps;
  agent::validate(c.agent, "command line");
  return c;
}

nlohmann::json rank_settings(const Configs& c) {
  nlohmann::json j = to_json(c.agent);
  j.erase("update_threads");
  j["env"] = to_json(c.env);
  return j;
}

int run_training(const TrainOptions& o, Collective& comm) {
  const Configs c = load_configs(o);
  agent::check_same_settings(comm, rank_settings(c));  // before any rank touches a file
  const agent::AgentConfig& cfg = c.agent;
  const fs::path out(o.out);
  const bool lead = comm.rank() == 0;  // writes the run folder
  RunFolder folder;  // one trainer per run folder, whatever --resume or --overwrite say
  if (lead)
    folder = RunFolder(out,
                       !o.resume.empty() ? EarlierRun::resume
                       : o.overwrite     ? EarlierRun::overwrite
                                         : EarlierRun::refuse,
                       to_json(c.env));
  RankFiles rank_files{rank_files_dir(out, comm), !lead};
  Envs envs = open_envs(o, c, rank_files.dir, comm);
  EnvStepper& stepper = *envs.stepper;
  if (comm.size() > 1) {
    std::printf("navenv-train: %s of %d, pid %d: %s\n", comm.where().c_str(), comm.size(),
                static_cast<int>(::getpid()), stepper.describe().c_str());
    std::fflush(stdout);
  }

  Learner learner(cfg, stepper.obs_dim(), stepper.action_bounds().low,
                  stepper.action_bounds().high);
  learner.set_collective(comm);
  // After the learner started its update helper, which stays free to run on any CPU.
  pin_this_thread(o.cpu);
  if (!o.resume.empty() && lead) {
    const nlohmann::json j = read_json_file(o.resume, "checkpoint");
    agent::load_checkpoint(learner, j, o.resume);
    if (checkpoint_world_size(j) != comm.size())
      std::printf(
          "navenv-train: %s was written by %d rank(s), resuming with %d (the learned "
          "state is global; each rank keeps num_envs, so the batch changes)\n",
          o.resume.c_str(), checkpoint_world_size(j), comm.size());
  }
  agent::broadcast_state(learner);  // rank 0's parameters (fresh or resumed) on every rank
  std::optional<agent::MetricsFile> csv;
  nlohmann::json meta = {{"env_config", to_json(c.env)},
                         {"dataset", o.dataset},
                         {"backend", backend_name(envs.backend)}};
  if (comm.size() > 1) meta["world_size"] = comm.size();
  if (lead) {
    write_resolved_config(folder, c, o, envs, comm.size());
    // Resumed: the rows after the checkpoint's iteration had no checkpoint; they go.
    csv.emplace(folder.metrics_path().string(),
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
    interrupted =
        iterate_until_done(learner, stepper, checkpoints, csv, o.quiet, t_start, committed);
  } catch (const RanksDiverged&) {
    throw;
  } catch (const SaveFailed&) {
    throw;  // saving again would write an iteration metrics.csv does not hold
  } catch (const std::exception& e) {
    fail(e, learner, checkpoints, lead, committed);
  }
  learner.restart_rollout();  // an interrupted rollout is not trained on
  if (lead) checkpoints.save(learner, true);
  envs.close();
  if (lead)
    std::printf("navenv-train: %s after %lld steps (%s); checkpoint %s, policy %s\n",
                interrupted ? "interrupted, stopped cleanly" : "done",
                static_cast<long long>(learner.global_step()), hms(seconds_since(t_start)).c_str(),
                checkpoints.checkpoint_path().c_str(), checkpoints.policy_path().c_str());
  return interrupted ? 130 : 0;
}

}  // namespace navenv::train
