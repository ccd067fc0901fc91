// navenv-train: the learner process. PPO / Lagrangian PPO on navenv, with the envs in a
// navenv-server (spawned as a child, or attached by name; group double buffering) or in this
// process (sequential baseline). Writes runs/X/{config.json, metrics.csv, checkpoint.json,
// checkpoints/, policy.json}.
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "env_stepper.hpp"
#include "navenv/agent/checkpoint.hpp"
#include "navenv/agent/config.hpp"
#include "navenv/agent/learner.hpp"
#include "navenv/env/affinity.hpp"
#include "navenv/env/config.hpp"
#include "navenv/env/dataset.hpp"
#include "navenv/env/env.hpp"

namespace fs = std::filesystem;
using namespace navenv;
using namespace navenv::agent;
using Clock = std::chrono::steady_clock;

namespace {

std::atomic<bool> g_stop{false};
static_assert(std::atomic<bool>::is_always_lock_free, "set from a signal handler");
extern "C" void on_signal(int) { g_stop.store(true, std::memory_order_relaxed); }

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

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
  double mean(double s) const { return episodes ? s / static_cast<double>(episodes) : std::nan(""); }
  double pct(long n) const { return episodes ? 100.0 * static_cast<double>(n) / static_cast<double>(episodes) : std::nan(""); }
};

// ---- the spawned server ----------------------------------------------------------------

void stop_server(struct Child& c);

/// The spawned navenv-server; stopped when this goes out of scope (errors included).
struct Child {
  pid_t pid = -1;
  std::string name;
  Child() = default;
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  Child(Child&& o) noexcept : pid(o.pid), name(std::move(o.name)) { o.pid = -1; }
  Child& operator=(Child&& o) noexcept {
    std::swap(pid, o.pid);
    std::swap(name, o.name);
    return *this;
  }
  ~Child() { stop_server(*this); }
};

fs::path self_dir() { return fs::read_symlink("/proc/self/exe").parent_path(); }

std::string find_server_binary(const std::string& given) {
  if (!given.empty()) {
    if (!fs::exists(given)) throw std::runtime_error("--server-bin " + given + ": no such file");
    return given;
  }
  for (const fs::path& p : {self_dir() / "navenv-server", self_dir() / ".." / "protocol" / "navenv-server"})
    if (fs::exists(p)) return fs::canonical(p).string();
  throw std::runtime_error("--spawn-server: navenv-server not found beside navenv-train or in ../protocol/ "
                           "(build it, or give --server-bin)");
}

Child spawn_server(const std::string& bin, const std::vector<std::string>& args, const fs::path& log) {
  Child c;
  c.name = args.at(1);
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(bin.c_str()));
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  if (fd < 0) throw std::runtime_error(log.string() + ": cannot open the server log");
  c.pid = ::fork();
  if (c.pid < 0) throw std::runtime_error("fork failed");
  if (c.pid == 0) {
    ::setpgid(0, 0);  // own process group: the terminal's Ctrl-C reaches only the learner, which stops us
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    ::execv(bin.c_str(), argv.data());
    std::fprintf(stderr, "navenv-train: cannot exec %s\n", bin.c_str());
    ::_exit(127);
  }
  ::close(fd);
  return c;
}

std::string exit_text(int status) {
  if (WIFEXITED(status)) return "exited with status " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return std::string("was killed by signal ") + strsignal(WTERMSIG(status));
  return "ended";
}

/// Stops the child: SIGTERM, wait up to 5 s, then SIGKILL.
void stop_server(Child& c) {
  if (c.pid <= 0) return;
  int status = 0;
  if (::waitpid(c.pid, &status, WNOHANG) == 0) {
    ::kill(c.pid, SIGTERM);
    const auto t0 = Clock::now();
    while (::waitpid(c.pid, &status, WNOHANG) == 0) {
      if (seconds_since(t0) > 5.0) {
        ::kill(c.pid, SIGKILL);
        ::waitpid(c.pid, &status, 0);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  c.pid = -1;
}

/// Connects to the spawned server, retrying while it starts and failing fast if it died.
std::unique_ptr<apps::EnvStepper> connect_child(Child& c, const fs::path& log) {
  const auto t0 = Clock::now();
  while (true) {
    int status = 0;
    if (::waitpid(c.pid, &status, WNOHANG) == c.pid) {
      c.pid = -1;
      throw std::runtime_error("navenv-server " + exit_text(status) + " before accepting the learner; see " +
                               log.string());
    }
    try {
      return apps::connect_server(c.name, 1.0);
    } catch (const std::exception& e) {
      if (seconds_since(t0) > 60.0)
        throw std::runtime_error(std::string("navenv-server did not accept the learner within 60 s: ") + e.what());
    }
  }
}

// ---- metrics ---------------------------------------------------------------------------

const char* kCsvHeader =
    "iteration,env_steps,wall_time_s,steps_per_s,rollout_steps_per_s,rollout_s,update_s,episodes,mean_return,"
    "mean_episode_cost,mean_episode_length,success_rate,collision_rate,timeout_rate,mean_min_clearance,lambda,"
    "learning_rate,pg_loss,v_loss,c_loss,entropy,approx_kl,clipfrac,explained_variance,epochs,"
    "update_samples_per_s";

struct Options {
  std::string config, server, dataset, out, resume, server_bin;
  bool spawn = false, in_process = false, quiet = false;
  std::optional<std::uint64_t> seed;
  std::optional<std::int64_t> steps;
  int cpu = -1;
};

int run(const Options& o, int argc, char** argv) {
  // Config: the agent's fields plus an optional "env" object for the env config.
  nlohmann::json j = read_json_file(o.config);
  if (!j.is_object()) throw std::runtime_error(o.config + ": expected a JSON object");
  nlohmann::json env_j = nlohmann::json::object();
  if (j.contains("env")) {
    env_j = j.at("env");
    j.erase("env");
  }
  AgentConfig cfg = agent_config_from_json(j, o.config);
  if (o.seed) cfg.seed = *o.seed;
  if (o.steps) cfg.total_steps = *o.steps;
  validate(cfg, "command line");
  const EnvConfig env_cfg = env_config_from_json(env_j, o.config + ": env");

  const fs::path out(o.out);
  fs::create_directories(out / "checkpoints");
  write_json_atomic(to_json(env_cfg), (out / "env_config.json").string());

  // Which envs.
  std::string mode = o.in_process ? "in-process" : !o.server.empty() ? "server" : "spawn-server";
  if (mode == "spawn-server" && !apps::have_protocol() && !o.spawn) mode = "in-process";
  std::unique_ptr<Scenario> scenario;
  Child child;  // declared before the backend: the client detaches first, then the server stops
  std::unique_ptr<apps::EnvStepper> backend;
  if (mode == "in-process") {
    if (o.dataset.empty()) throw std::runtime_error("--dataset is required with --in-process");
    scenario = std::make_unique<Scenario>(load_dataset(o.dataset, env_cfg.vehicle), env_cfg);
    backend = std::make_unique<apps::InProcessStepper>(
        *scenario, VecEnvConfig{cfg.num_envs, Split::train, TaskOrder::random, cfg.seed}, cfg.groups);
  } else if (mode == "server") {
    backend = apps::connect_server(o.server, 10.0);
    // Training on the held-out split would go unnoticed until the results look too good.
    const std::string split = backend->spec().at("split").get<std::string>();
    if (split != "train")
      throw std::runtime_error("server '" + o.server + "' serves the " + split +
                               " split; training draws from train (start it with --split train)");
  } else {
    if (o.dataset.empty()) throw std::runtime_error("--dataset is required with --spawn-server");
    const std::string bin = find_server_binary(o.server_bin);
    std::vector<std::string> args{"--name", "train-" + std::to_string(::getpid()), "--dataset", o.dataset,
                                  "--split", "train", "--num-envs", std::to_string(cfg.num_envs),
                                  "--groups", std::to_string(cfg.groups), "--seed", std::to_string(cfg.seed),
                                  "--config", (out / "env_config.json").string()};
    if (o.cpu >= 0) {
      const int ncpu = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
      args.insert(args.end(), {"--cpu", std::to_string((o.cpu + 1) % ncpu)});
    }
    child = spawn_server(bin, args, out / "server.log");
    backend = connect_child(child, out / "server.log");
  }
  if (backend->num_envs() != cfg.num_envs || backend->num_groups() != cfg.groups)
    throw std::runtime_error(backend->describe() + ": serves " + std::to_string(backend->num_envs()) + " envs in " +
                             std::to_string(backend->num_groups()) + " groups but " + o.config + " asks for num_envs " +
                             std::to_string(cfg.num_envs) + ", groups " + std::to_string(cfg.groups));

  Learner learner(cfg, backend->obs_dim(), backend->action_bounds().low, backend->action_bounds().high);
  navenv::pin_this_thread(o.cpu);  // after the learner started its update helper, which stays free to run on any CPU
  if (!o.resume.empty()) load_checkpoint(learner, read_json_file(o.resume), o.resume);

  nlohmann::json resolved = {{"agent", to_json(cfg)},
                             {"env", to_json(env_cfg)},
                             {"dataset", o.dataset},
                             {"backend", mode},
                             {"backend_detail", backend->describe()},
                             {"resume", o.resume},
                             {"cpu", o.cpu}};
  std::string cmd;
  for (int i = 0; i < argc; ++i) cmd += std::string(i ? " " : "") + argv[i];
  resolved["command"] = cmd;
  write_json_atomic(resolved, (out / "config.json").string());

  const fs::path csv_path = out / "metrics.csv";
  const bool fresh_csv = o.resume.empty() || !fs::exists(csv_path);
  std::ofstream csv(csv_path, fresh_csv ? std::ios::trunc : std::ios::app);
  if (!csv) throw std::runtime_error(csv_path.string() + ": cannot write");
  if (fresh_csv) csv << kCsvHeader << '\n';

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  const nlohmann::json meta = {{"env_config", to_json(env_cfg)}, {"dataset", o.dataset}, {"backend", mode}};
  auto save = [&](bool final_save) {
    write_json_atomic(checkpoint_to_json(learner, meta), (out / "checkpoint.json").string());
    if (!final_save && learner.iteration() % cfg.checkpoint_every == 0) {
      char name[64];
      std::snprintf(name, sizeof name, "iter_%06lld.json", static_cast<long long>(learner.iteration()));
      write_json_atomic(checkpoint_to_json(learner, meta), (out / "checkpoints" / name).string());
    }
    write_json_atomic(policy_to_json(learner, meta), (out / "policy.json").string());
  };

  const int G = backend->num_groups(), T = cfg.rollout_steps;
  const std::int64_t batch = static_cast<std::int64_t>(cfg.batch_size());
  const std::int64_t iters_total = (cfg.total_steps + batch - 1) / batch;
  std::printf("navenv-train: %s, %s, %s on %s; %lld iterations of %lld steps (seed %llu) -> %s\n",
              cfg.uses_cost() ? "LPPO" : "PPO", cfg.lagrangian.c_str(), backend->describe().c_str(),
              o.dataset.empty() ? "(server's dataset)" : o.dataset.c_str(), static_cast<long long>(iters_total),
              static_cast<long long>(batch), static_cast<unsigned long long>(cfg.seed), o.out.c_str());
  std::fflush(stdout);

  const auto t_start = Clock::now();
  backend->reset_all();
  std::vector<int> steps_done(static_cast<std::size_t>(G), 0);
  bool interrupted = false;
  try {
  while (learner.global_step() < cfg.total_steps) {
    const auto t_iter = Clock::now();
    EpisodeStats ep;
    std::fill(steps_done.begin(), steps_done.end(), 0);
    // Fill the pipeline: every group gets its first actions and is submitted; then whenever a
    // group comes back, record it and send it off again, so the server steps one group while
    // we compute the next actions of another.
    for (int g = 0; g < G; ++g) {
      const auto& io = backend->group(g);
      learner.act(io.first, io.count, io.out.obs, io.actions);
      backend->submit_step(g);
    }
    while (backend->pending() > 0) {
      const int g = backend->collect();
      const auto& io = backend->group(g);
      learner.record(io.first, io.count, io.out.reward, io.out.cost, io.out.terminated, io.out.truncated, io.out.final_obs);
      ep.add(io);
      if (++steps_done[static_cast<std::size_t>(g)] < T && !g_stop.load(std::memory_order_relaxed)) {
        learner.act(io.first, io.count, io.out.obs, io.actions);
        backend->submit_step(g);
      }
    }
    if (g_stop.load()) {
      interrupted = true;
      break;
    }
    for (int g = 0; g < G; ++g) {
      const auto& io = backend->group(g);
      learner.bootstrap(io.first, io.count, io.out.obs);
    }
    const double rollout_s = seconds_since(t_iter);
    std::optional<double> jc;
    if (ep.episodes > 0) jc = ep.mean(ep.cost);
    const UpdateStats us = learner.update(jc);
    const double iter_s = seconds_since(t_iter);
    const double wall = seconds_since(t_start);

    char line[1024];
    std::snprintf(line, sizeof line,
                  "%lld,%lld,%.3f,%.1f,%.1f,%.4f,%.4f,%ld,%.4f,%.4f,%.2f,%.2f,%.2f,%.2f,%.4f,%.6f,%.3e,%.6f,%.6f,%.6f,%.5f,"
                  "%.6f,%.5f,%.4f,%d,%.1f",
                  static_cast<long long>(learner.iteration()), static_cast<long long>(learner.global_step()), wall,
                  static_cast<double>(batch) / iter_s, static_cast<double>(batch) / rollout_s, rollout_s, us.seconds,
                  ep.episodes, ep.mean(ep.ret), ep.mean(ep.cost), ep.mean(ep.length), ep.pct(ep.success),
                  ep.pct(ep.collision), ep.pct(ep.timeout), ep.mean(ep.min_clearance), us.lambda, us.learning_rate,
                  us.pg_loss, us.v_loss, us.c_loss, us.entropy, us.approx_kl, us.clipfrac, us.explained_variance,
                  us.epochs, us.samples_per_second);
    csv << line << '\n';
    csv.flush();
    if (!o.quiet) {
      std::printf("iter %4lld/%lld  steps %9lld  %6.0f steps/s  ret %7.1f  cost %6.2f  SR %5.1f%%  CR %5.1f%%  "
                  "lambda %.3f  kl %.4f  ent %.2f  roll %.1fs upd %.1fs  %s\n",
                  static_cast<long long>(learner.iteration()), static_cast<long long>(iters_total),
                  static_cast<long long>(learner.global_step()), static_cast<double>(batch) / iter_s,
                  ep.mean(ep.ret), ep.mean(ep.cost), ep.pct(ep.success), ep.pct(ep.collision), us.lambda,
                  us.approx_kl, us.entropy, rollout_s, us.seconds, hms(wall).c_str());
      std::fflush(stdout);
    }
    save(false);
    if (g_stop.load()) {
      interrupted = true;
      break;
    }
  }
  } catch (const std::exception& e) {
    // A dead server or a refused step: keep what was learned up to the last update.
    learner.restart_rollout();
    save(true);
    throw std::runtime_error(std::string(e.what()) + " (checkpoint of iteration " +
                             std::to_string(learner.iteration()) + " saved to " + (out / "checkpoint.json").string() + ")");
  }
  learner.restart_rollout();  // an interrupted rollout is not trained on
  save(true);
  backend.reset();  // detach before stopping the child
  stop_server(child);
  std::printf("navenv-train: %s after %lld steps (%s); checkpoint %s, policy %s\n",
              interrupted ? "interrupted, stopped cleanly" : "done", static_cast<long long>(learner.global_step()),
              hms(seconds_since(t_start)).c_str(), (out / "checkpoint.json").c_str(), (out / "policy.json").c_str());
  return interrupted ? 130 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"navenv-train: PPO / Lagrangian PPO on navenv (the learner process)"};
  Options o;
  app.add_option("--config", o.config, "agent config JSON (agent/configs/ppo.json or lppo.json)")
      ->required()
      ->check(CLI::ExistingFile);
  auto* server = app.add_option("--server", o.server, "attach to a running navenv-server by name");
  auto* spawn = app.add_flag("--spawn-server", o.spawn,
                             "start navenv-server as a child process with the config's num_envs/groups/seed "
                             "(the default when built with the protocol)");
  auto* inproc = app.add_flag("--in-process", o.in_process, "step the envs in this process (sequential baseline)");
  server->excludes(spawn)->excludes(inproc);
  spawn->excludes(inproc);
  app.add_option("--dataset", o.dataset, "dataset JSON (datasets/safety.json); required unless --server")
      ->check(CLI::ExistingFile);
  app.add_option("--out", o.out, "run directory (runs/X)")->required();
  app.add_option("--seed", o.seed, "override the config's seed");
  app.add_option("--steps", o.steps, "override the config's total_steps")->check(CLI::PositiveNumber);
  app.add_option("--resume", o.resume, "full checkpoint to continue from (runs/X/checkpoint.json)")
      ->check(CLI::ExistingFile);
  app.add_option("--cpu", o.cpu, "pin the learner's main thread to this CPU (a spawned server gets the next one; the second update thread is not pinned)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--server-bin", o.server_bin, "navenv-server binary for --spawn-server");
  app.add_flag("--quiet", o.quiet, "no progress lines");
  CLI11_PARSE(app, argc, argv);
  try {
    return run(o, argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "navenv-train: error: %s\n", e.what());
    return 1;
  }
}
