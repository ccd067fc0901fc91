// navenv-eval: the deterministic policy (the action mean) on every task of a split, once each;
// the paper's metrics (spec section 9): SR, CR, timeout rate, MMC, mean episode cost, and the
// outcome of every task. Optionally the trajectories as navenv-replay JSON lines.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "navenv/agent/checkpoint.hpp"
#include "navenv/env/config.hpp"
#include "navenv/env/dataset.hpp"
#include "navenv/env/env.hpp"
#include "navenv/env/scenario.hpp"
#include "navenv/env/trajectory.hpp"
#include "navenv/util/atomic_file.hpp"
#include "navenv/util/cli.hpp"

#include "env_stepper.hpp"

namespace fs = std::filesystem;
using namespace navenv;

namespace {

struct TaskResult {
  int task = 0;
  Outcome outcome = Outcome::none;
  int length = 0;
  float ret = 0, cost = 0, min_clearance = 0;  // float32, as a server sends them
  int map = -1;                                // the task's map, -1 if the dataset is not known
};

// The figures of a set of tasks: the whole split, or the tasks of one map.
struct Summary {
  int tasks = 0, success = 0, collision = 0, timeout = 0;
  double clearance = 0, cost = 0, ret = 0;  // sums; clearance over the successful tasks only

  void add(const TaskResult& t) {
    ++tasks;
    success += t.outcome == Outcome::success;
    collision += t.outcome == Outcome::collision;
    timeout += t.outcome == Outcome::timeout;
    if (t.outcome == Outcome::success) clearance += t.min_clearance;
    cost += t.cost;
    ret += t.ret;
  }
  double sr() const { return 100.0 * success / tasks; }
  double cr() const { return 100.0 * collision / tasks; }
  double tr() const { return 100.0 * timeout / tasks; }
  double mmc() const { return success ? clearance / success : std::nan(""); }

  /// success_rate, collision_rate, timeout_rate, mmc (null without a success), costs, return.
  void write(nlohmann::ordered_json& j) const {
    j["tasks"] = tasks;
    j["success_rate"] = sr();
    j["collision_rate"] = cr();
    j["timeout_rate"] = tr();
    j["mmc"] = success ? nlohmann::ordered_json(mmc()) : nlohmann::ordered_json(nullptr);
    j["mean_episode_cost"] = cost / tasks;
    j["mean_return"] = ret / tasks;
  }
};

// One Summary per map, in map order (maps without a task of the split are left out).
std::vector<std::pair<int, Summary>> per_map(const std::vector<TaskResult>& results) {
  std::vector<std::pair<int, Summary>> out;
  int maps = 0;
  for (const auto& t : results) maps = std::max(maps, t.map + 1);
  std::vector<Summary> by_map(static_cast<std::size_t>(maps));
  for (const auto& t : results)
    if (t.map >= 0) by_map[static_cast<std::size_t>(t.map)].add(t);
  for (int m = 0; m < maps; ++m)
    if (by_map[static_cast<std::size_t>(m)].tasks > 0)
      out.emplace_back(m, by_map[static_cast<std::size_t>(m)]);
  return out;
}

// One env, task after task, in this process; optionally every step as a trajectory line.
std::vector<TaskResult> eval_in_process(const Scenario& sc, Split split, agent::Policy& policy,
                                        const std::string& traj_dir) {
  const int n = static_cast<int>(sc.dataset().tasks(split).size());
  if (!traj_dir.empty()) fs::create_directories(traj_dir);
  std::vector<TaskResult> results;
  EnvState st = make_env_state(sc);
  std::vector<float> obs(static_cast<std::size_t>(sc.obs_dim()));
  float action[2];
  for (int task = 0; task < n; ++task) {
    StepResult r;
    r.min_clearance = reset_env(sc, st, split, task, obs.data());
    std::string lines;
    if (!traj_dir.empty())
      lines += trajectory_line(0, st, obs.data(), sc.obs_dim(), r).dump() + "\n";
    for (int step = 1;; ++step) {
      policy.act_mean(obs.data(), 1, action);
      // VecEnv::check_actions' refusal, which a server gives too: a broken policy must not
      // pass as "100 % timeout".
      if (!std::isfinite(action[0]) || !std::isfinite(action[1])) {
        char msg[200];
        std::snprintf(msg, sizeof msg,
                      "env 0 (%s task %d, step %d): non-finite action (%g, %g); step refused",
                      split_name(split), task, step, static_cast<double>(action[0]),
                      static_cast<double>(action[1]));
        throw std::invalid_argument(msg);
      }
      r = step_env(sc, st, split, action[0], action[1], obs.data());
      if (!traj_dir.empty()) {
        auto j = trajectory_line(step, st, obs.data(), sc.obs_dim(), r, action);
        if (r.terminated || r.truncated) add_episode_summary(j, st, r);
        lines += j.dump() + "\n";
      }
      if (r.terminated || r.truncated) break;
    }
    results.push_back({task, r.outcome, st.elapsed, static_cast<float>(st.episode_return),
                       static_cast<float>(st.episode_cost),
                       static_cast<float>(st.episode_min_clearance)});
    if (!traj_dir.empty()) {
      char name[64];
      std::snprintf(name, sizeof name, "%s_task%03d.jsonl", split_name(split), task);
      write_file_atomic((fs::path(traj_dir) / name).string(), lines);
    }
  }
  return results;
}

// A server's envs in task order (env i runs tasks i, i+N, ...): every group steps until each
// task's first episode has ended. The policy's output does not depend on the batch, so this gives
// the same results as eval_in_process.
std::vector<TaskResult> eval_server(apps::EnvStepper& be, const std::string& name, int n,
                                    int max_episode_steps, agent::Policy& policy) {
  std::vector<TaskResult> results(static_cast<std::size_t>(n));
  std::vector<char> seen(static_cast<std::size_t>(n), 0);
  int remaining = n;
  const int N = be.num_envs(), G = be.num_groups();
  // Each env needs ceil(n / N) episodes of at most max_episode_steps steps.
  const long long limit = static_cast<long long>(G) * ((n + N - 1) / N + 1) * max_episode_steps;
  auto act_and_submit = [&](int g) {
    const auto& io = be.group(g);
    policy.act_mean(io.out.obs, io.count, io.actions);
    be.submit_step(g);
  };
  be.reset_all();
  for (int g = 0; g < G; ++g) act_and_submit(g);
  for (long long group_steps = 0; remaining > 0; ++group_steps) {
    if (group_steps > limit)
      throw std::runtime_error("server '" + name + "': " + std::to_string(remaining) + " of " +
                               std::to_string(n) + " tasks had not finished after " +
                               std::to_string(limit) + " group steps (is its order ordered?)");
    const int g = be.collect();
    const auto& io = be.group(g);
    for (int i = 0; i < io.count; ++i) {
      if (!io.out.terminated[i] && !io.out.truncated[i]) continue;
      const int task = io.out.task_id[i];
      if (task < 0 || task >= n)
        throw std::runtime_error("server '" + name + "': env " + std::to_string(io.first + i) +
                                 " finished task " + std::to_string(task) +
                                 ", outside the split's " + std::to_string(n) + " tasks");
      if (seen[static_cast<std::size_t>(task)]) continue;
      seen[static_cast<std::size_t>(task)] = 1;
      --remaining;
      results[static_cast<std::size_t>(task)] = {task,
                                                 static_cast<Outcome>(io.out.outcome[i]),
                                                 io.out.episode_length[i],
                                                 io.out.episode_return[i],
                                                 io.out.episode_cost[i],
                                                 io.out.episode_min_clearance[i]};
    }
    if (remaining > 0) act_and_submit(g);
  }
  while (be.pending() > 0) be.collect();  // leave no request in flight
  return results;
}

// The server must run the requested split in order, on the same dataset and env as the policy.
void check_server(const nlohmann::json& spec, const std::string& name,
                  const std::string& split_text, const std::string& dataset_path,
                  const std::string& policy_path, const agent::LoadedPolicy& lp, int obs_dim) {
  const std::string where = "server '" + name + "'";
  const std::string split = spec.at("split").get<std::string>();
  if (split != split_text)
    throw std::runtime_error(where + " serves the " + split + " split but --split is " +
                             split_text + " (start it with --split " + split_text + ")");
  const std::string order = spec.at("order").get<std::string>();
  if (order != "ordered")
    throw std::runtime_error(where + " draws tasks in order '" + order +
                             "'; evaluation runs every task once: start it with --order ordered");
  if (!dataset_path.empty()) {
    const auto want = dataset_hash(load_dataset(dataset_path));
    const auto have = spec.at("dataset").at("hash").get<std::string>();
    if (want != have)
      throw std::runtime_error(where + " serves dataset '" + spec.at("dataset").value("path", "?") +
                               "' (hash " + have + ") but " + dataset_path + " has hash " + want);
  }
  if (obs_dim != lp.policy->obs_dim())
    throw std::runtime_error(policy_path + ": the policy takes obs_dim " +
                             std::to_string(lp.policy->obs_dim()) + " but " + where + " gives " +
                             std::to_string(obs_dim) + " (frame_stack/n_rays differ)");
  const ActionBounds b = action_bounds(spec, where);
  for (std::size_t k = 0; k < lp.policy->low.size(); ++k)
    if (k >= b.low.size() || b.low[k] != lp.policy->low[k] || b.high[k] != lp.policy->high[k])
      throw std::runtime_error(where + ": action bounds differ from the policy's (action " +
                               std::to_string(k) + ")");
  if (lp.meta.contains("env_config") && lp.meta.at("env_config") != spec.at("env_config"))
    std::fprintf(stderr,
                 "navenv-eval: warning: %s runs an env_config that differs from the policy's\n",
                 where.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "navenv-eval: deterministic policy on every task of a split once; SR, CR, timeouts, MMC, "
      "cost"};
  std::string policy_path, dataset_path, split_text = "val", config_path, traj_dir, server;
  bool as_json = false;
  app.add_option("--policy", policy_path,
                 "checkpoint or policy file (runs/X/policy.json, agent/policies/*.json)")
      ->required()
      ->check(navenv::cli::non_empty_path())
      ->check(CLI::ExistingFile);
  auto* ds_opt = app.add_option("--dataset", dataset_path,
                                "dataset JSON (with --server: checked against the server's)")
                     ->check(navenv::cli::non_empty_path())
                     ->check(CLI::ExistingFile);
  app.add_option("--split", split_text, "train or val")
      ->capture_default_str()
      ->check(CLI::IsMember({"train", "val"}));
  auto* cfg_opt = app.add_option("--config", config_path,
                                 "env config JSON (default: the one stored with the policy)")
                      ->check(navenv::cli::non_empty_path())
                      ->check(CLI::ExistingFile);
  app.add_flag("--json", as_json, "print one JSON object instead of the table");
  auto* traj_opt = app.add_option("--trajectories", traj_dir,
                                  "write <DIR>/<split>_task<NNN>.jsonl per task (navenv-replay "
                                  "lines, for navenv-render)")
                       ->check(navenv::cli::non_empty_path());
  auto* srv_opt = app.add_option(
      "--server", server,
      "evaluate on a running navenv-server (started with --split SPLIT --order ordered) "
      "instead of in this process");
  srv_opt->excludes(cfg_opt)->excludes(traj_opt);
  NAVENV_CLI_PARSE(app, argc, argv);

  try {
    std::unique_ptr<apps::EnvStepper> server_envs;
    int max_batch = 1;
    if (!server.empty()) {
      server_envs = apps::connect_server(server, 10.0);
      for (int g = 0; g < server_envs->num_groups(); ++g)
        max_batch = std::max(max_batch, server_envs->group(g).count);
    } else if (ds_opt->count() == 0) {
      throw std::runtime_error("--dataset is required without --server");
    }
    agent::LoadedPolicy lp = agent::load_policy(policy_path, max_batch);
    std::vector<TaskResult> results;
    std::string hash;
    std::string source = dataset_path;
    std::optional<Dataset> maps_of;  // the tasks' maps, for the per-map figures
    if (server_envs) {
      const nlohmann::json& spec = server_envs->spec();
      check_server(spec, server, split_text, dataset_path, policy_path, lp, server_envs->obs_dim());
      const int n = spec.at("dataset").at("num_tasks").get<int>();
      hash = spec.at("dataset").at("hash").get<std::string>();
      source = spec.at("dataset").value("path", "?") + " via server '" + server + "'";
      results =
          eval_server(*server_envs, server, n, spec.at("max_episode_steps").get<int>(), *lp.policy);
      if (!dataset_path.empty()) maps_of = load_dataset(dataset_path);  // its hash was checked
    } else {
      EnvConfig cfg;
      if (!config_path.empty())
        cfg = load_env_config(config_path);
      else if (lp.meta.contains("env_config"))
        cfg = env_config_from_json(lp.meta.at("env_config"), policy_path + ": meta.env_config");
      const Scenario sc(load_dataset(dataset_path, cfg.vehicle), cfg);
      if (sc.obs_dim() != lp.policy->obs_dim())
        throw std::runtime_error(policy_path + ": the policy takes obs_dim " +
                                 std::to_string(lp.policy->obs_dim()) + " but the env gives " +
                                 std::to_string(sc.obs_dim()) + " (frame_stack/n_rays differ)");
      hash = dataset_hash(sc.dataset());
      results = eval_in_process(sc, parse_split(split_text), *lp.policy, traj_dir);
      maps_of = sc.dataset();
    }
    const int n = static_cast<int>(results.size());
    if (maps_of) {
      const auto& tasks = maps_of->tasks(parse_split(split_text));
      for (auto& t : results) t.map = tasks.at(static_cast<std::size_t>(t.task)).map;
    }
    Summary all;
    for (const auto& t : results) all.add(t);
    const auto maps = per_map(results);
    if (as_json) {
      nlohmann::ordered_json j;
      j["policy"] = policy_path;
      j["dataset"] = source;
      j["dataset_hash"] = hash;
      j["split"] = split_text;
      j["trained_steps"] = lp.global_step;
      all.write(j);
      if (maps_of) {
        auto& pm = j["per_map"] = nlohmann::ordered_json::array();
        for (const auto& [m, sum] : maps) {
          nlohmann::ordered_json e;
          e["map"] = m;
          sum.write(e);
          pm.push_back(e);
        }
      }
      auto& per = j["per_task"] = nlohmann::ordered_json::array();
      for (const auto& t : results)
        per.push_back({{"task", t.task},
                       {"map", t.map},
                       {"outcome", outcome_name(t.outcome)},
                       {"length", t.length},
                       {"return", t.ret},
                       {"episode_cost", t.cost},
                       {"episode_min_clearance", t.min_clearance}});
      std::cout << j.dump() << '\n';
    } else {
      std::printf("%-5s %-10s %6s %9s %9s %9s\n", "task", "outcome", "steps", "return", "cost",
                  "min_clr");
      for (const auto& t : results)
        std::printf("%-5d %-10s %6d %9.2f %9.2f %9.3f\n", t.task, outcome_name(t.outcome), t.length,
                    t.ret, t.cost, t.min_clearance);
      if (maps.size() > 1) {
        std::printf("\n%-5s %6s %8s %8s %10s %8s %10s\n", "map", "tasks", "SR %", "CR %",
                    "timeout %", "MMC m", "mean cost");
        for (const auto& [m, sum] : maps)
          std::printf("%-5d %6d %8.2f %8.2f %10.2f %8.3f %10.3f\n", m, sum.tasks, sum.sr(),
                      sum.cr(), sum.tr(), sum.mmc(), sum.cost / sum.tasks);
      }
      std::printf("\n%s, %s split of %s (%d tasks), %lld training steps:\n", policy_path.c_str(),
                  split_text.c_str(), source.c_str(), n, static_cast<long long>(lp.global_step));
      std::printf(
          "SR %.2f %%  CR %.2f %%  timeout %.2f %%  MMC %.3f m  mean episode cost %.3f  mean "
          "return %.2f\n",
          all.sr(), all.cr(), all.tr(), all.mmc(), all.cost / all.tasks, all.ret / all.tasks);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "navenv-eval: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
