#include "navenv/train/evaluate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>

#include "navenv/agent/checkpoint.hpp"
#include "navenv/env/action_check.hpp"
#include "navenv/env/config.hpp"
#include "navenv/env/dataset.hpp"
#include "navenv/env/env.hpp"
#include "navenv/env/env_stepper.hpp"
#include "navenv/env/scenario.hpp"
#include "navenv/env/trajectory.hpp"
#include "navenv/util/atomic_file.hpp"
#ifdef NAVENV_HAVE_PROTOCOL
#include "navenv/protocol/served_stepper.hpp"
#endif

namespace navenv::train {

namespace fs = std::filesystem;

namespace {

/// One env, task after task, in this process; optionally every step as a trajectory line.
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
      if (!finite_action(action, 2)) {
        char who[96];
        std::snprintf(who, sizeof who, "env 0 (%s task %d, step %d)", split_name(split), task,
                      step);
        refuse_nonfinite_action(who, action);
      }
      r = step_env(sc, st, split, action[0], action[1], obs.data());
      if (!traj_dir.empty()) {
        auto j = trajectory_line(step, st, obs.data(), sc.obs_dim(), r, action);
        if (r.terminated || r.truncated) add_episode_summary(j, st, r);
        lines += j.dump() + "\n";
      }
      if (r.terminated || r.truncated) break;
    }
    results.push_back(
        {task,
         {r.outcome, st.elapsed, static_cast<float>(st.episode_return),
          static_cast<float>(st.episode_cost), static_cast<float>(st.episode_min_clearance)},
         -1,
         st.episode_contact ? 1 : 0,
         r.moving_collision ? 1 : 0,
         st.episode_min_moving_distance});
    if (!traj_dir.empty()) {
      char name[64];
      std::snprintf(name, sizeof name, "%s_task%03d.jsonl", split_name(split), task);
      write_file_atomic((fs::path(traj_dir) / name).string(), lines);
    }
  }
  return results;
}

/// A server's envs in task order (env i runs tasks i, i+N, ...): every group steps until each
/// task's first episode has ended. The policy's output does not depend on the batch, so this
/// gives the same results as eval_in_process.
std::vector<TaskResult> eval_server(EnvStepper& be, const std::string& name, int n,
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
      results[static_cast<std::size_t>(task)] = {task, episode_of(io.out, i), -1, -1,
                                                 -1,   std::nan("")};
    }
    if (remaining > 0) act_and_submit(g);
  }
  while (be.pending() > 0) be.collect();  // leave no request in flight
  return results;
}

/// The server must run the requested split in order, on the same dataset and env as the policy.
void check_server(const nlohmann::json& spec, const EvalOptions& o, const agent::LoadedPolicy& lp,
                  int obs_dim) {
  const std::string where = "server '" + o.server + "'";
  const std::string split = spec.at("split").get<std::string>();
  if (split != o.split)
    throw std::runtime_error(where + " serves the " + split + " split but --split is " + o.split +
                             " (start it with --split " + o.split + ")");
  const std::string order = spec.at("order").get<std::string>();
  if (order != "ordered")
    throw std::runtime_error(where + " draws tasks in order '" + order +
                             "'; evaluation runs every task once: start it with --order ordered");
  if (!o.dataset.empty()) {
    const auto want = dataset_hash(load_dataset(o.dataset));
    const auto have = spec.at("dataset").at("hash").get<std::string>();
    if (want != have)
      throw std::runtime_error(where + " serves dataset '" + spec.at("dataset").value("path", "?") +
                               "' (hash " + have + ") but " + o.dataset + " has hash " + want);
  }
  if (obs_dim != lp.policy->obs_dim())
    throw std::runtime_error(o.policy + ": the policy takes obs_dim " +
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

std::unique_ptr<EnvStepper> connect(const std::string& name) {
#ifdef NAVENV_HAVE_PROTOCOL
  return std::make_unique<protocol::ServedStepper>(name, 10.0);
#else
  throw std::runtime_error("--server " + name +
                           ": this build has no protocol library (navenv::protocol)");
#endif
}

/// success_rate, collision_rate, timeout_rate, mmc (null without a success), costs, return.
void write_figures(const EpisodeStats& s, nlohmann::ordered_json& j) {
  j["tasks"] = s.episodes;
  j["success_rate"] = s.success_rate();
  j["collision_rate"] = s.collision_rate();
  j["timeout_rate"] = s.timeout_rate();
  j["mmc"] = s.success ? nlohmann::ordered_json(s.mmc()) : nlohmann::ordered_json(nullptr);
  j["mean_episode_cost"] = s.mean_cost();
  j["mean_return"] = s.mean_return();
}

// Percent of the tasks whose `flag` (1 or 0) is set; nan unless every task's is known (>= 0).
double percent_of_tasks(const std::vector<TaskResult>& tasks, int TaskResult::*flag) {
  long n = 0;
  for (const TaskResult& t : tasks) {
    if (t.*flag < 0) return std::nan("");
    n += t.*flag;
  }
  return tasks.empty() ? std::nan("")
                       : 100.0 * static_cast<double>(n) / static_cast<double>(tasks.size());
}

}  // namespace

double Evaluation::contact_rate() const { return percent_of_tasks(tasks, &TaskResult::contact); }

double Evaluation::moving_collision_rate() const {
  return percent_of_tasks(tasks, &TaskResult::moving_collision);
}

double Evaluation::mean_min_moving_distance(int* count) const {
  double sum = 0;
  int n = 0;
  for (const TaskResult& t : tasks)
    if (t.episode.outcome == Outcome::success && std::isfinite(t.min_moving_distance)) {
      sum += t.min_moving_distance;
      ++n;
    }
  if (count) *count = n;
  return n ? sum / n : std::nan("");
}

EpisodeStats Evaluation::all() const {
  EpisodeStats s;
  for (const TaskResult& t : tasks) s.add(t.episode);
  return s;
}

std::vector<std::pair<int, EpisodeStats>> Evaluation::per_map() const {
  std::vector<std::pair<int, EpisodeStats>> out;
  if (!maps_known) return out;
  int maps = 0;
  for (const auto& t : tasks) maps = std::max(maps, t.map + 1);
  std::vector<EpisodeStats> by_map(static_cast<std::size_t>(maps));
  for (const auto& t : tasks)
    if (t.map >= 0) by_map[static_cast<std::size_t>(t.map)].add(t.episode);
  for (int m = 0; m < maps; ++m)
    if (by_map[static_cast<std::size_t>(m)].episodes > 0)
      out.emplace_back(m, by_map[static_cast<std::size_t>(m)]);
  return out;
}

Evaluation evaluate(const EvalOptions& o) {
  std::unique_ptr<EnvStepper> server_envs;
  int max_batch = 1;
  if (!o.server.empty()) {
    server_envs = connect(o.server);
    for (int g = 0; g < server_envs->num_groups(); ++g)
      max_batch = std::max(max_batch, server_envs->group(g).count);
  } else if (o.dataset.empty()) {
    throw std::runtime_error("--dataset is required without --server");
  }
  agent::LoadedPolicy lp = agent::load_policy(o.policy, max_batch);
  Evaluation e;
  e.source = o.dataset;
  e.trained_steps = lp.global_step;
  std::optional<Dataset> maps_of;  // the tasks' maps, for the per-map figures
  if (server_envs) {
    const nlohmann::json& spec = server_envs->spec();
    check_server(spec, o, lp, server_envs->obs_dim());
    const int n = spec.at("dataset").at("num_tasks").get<int>();
    e.dataset_hash = spec.at("dataset").at("hash").get<std::string>();
    e.source = spec.at("dataset").value("path", "?") + " via server '" + o.server + "'";
    e.tasks =
        eval_server(*server_envs, o.server, n, spec.at("max_episode_steps").get<int>(), *lp.policy);
    if (!o.dataset.empty()) maps_of = load_dataset(o.dataset);  // its hash was checked
  } else {
    EnvConfig cfg;
    if (!o.config.empty())
      cfg = load_env_config(o.config);
    else if (lp.meta.contains("env_config"))
      cfg = env_config_from_json(lp.meta.at("env_config"), o.policy + ": meta.env_config");
    const Scenario sc(load_dataset(o.dataset, cfg.vehicle), cfg);
    if (sc.obs_dim() != lp.policy->obs_dim())
      throw std::runtime_error(o.policy + ": the policy takes obs_dim " +
                               std::to_string(lp.policy->obs_dim()) + " but the env gives " +
                               std::to_string(sc.obs_dim()) + " (frame_stack/n_rays differ)");
    e.dataset_hash = dataset_hash(sc.dataset());
    e.tasks = eval_in_process(sc, parse_split(o.split), *lp.policy, o.trajectories);
    e.beam_collisions = cfg.episode.collision_test == CollisionTest::polamp_beams;
    e.moving_known = sc.max_moving() > 0;
    maps_of = sc.dataset();
  }
  if (maps_of) {
    const auto& tasks = maps_of->tasks(parse_split(o.split));
    for (auto& t : e.tasks) t.map = tasks.at(static_cast<std::size_t>(t.task)).map;
    e.maps_known = true;
  }
  return e;
}

nlohmann::ordered_json evaluation_json(const Evaluation& e, const EvalOptions& o) {
  nlohmann::ordered_json j;
  j["policy"] = o.policy;
  j["dataset"] = e.source;
  j["dataset_hash"] = e.dataset_hash;
  j["split"] = o.split;
  j["trained_steps"] = e.trained_steps;
  write_figures(e.all(), j);
  // Under the reference's beam test, which can miss an overlap: the episodes with an exact one.
  if (e.beam_collisions) j["contact_rate"] = e.contact_rate();
  if (e.moving_known) {
    // Where the collisions came from, and the clearance kept from the moving obstacles.
    const double moving = e.moving_collision_rate();
    j["moving_collision_rate"] = moving;
    j["static_collision_rate"] = e.all().collision_rate() - moving;
    int n = 0;
    const double d = e.mean_min_moving_distance(&n);
    j["mmc_moving"] = n ? nlohmann::ordered_json(d) : nlohmann::ordered_json(nullptr);
  }
  if (e.maps_known) {
    auto& pm = j["per_map"] = nlohmann::ordered_json::array();
    for (const auto& [m, sum] : e.per_map()) {
      nlohmann::ordered_json row;
      row["map"] = m;
      write_figures(sum, row);
      pm.push_back(row);
    }
  }
  auto& per = j["per_task"] = nlohmann::ordered_json::array();
  for (const auto& t : e.tasks) {
    per.push_back({{"task", t.task},
                   {"map", t.map},
                   {"outcome", outcome_name(t.episode.outcome)},
                   {"length", t.episode.length},
                   {"return", t.episode.ret},
                   {"episode_cost", t.episode.cost},
                   {"episode_min_clearance", t.episode.min_clearance}});
    if (e.beam_collisions) per.back()["contact"] = t.contact == 1;
    if (e.moving_known) {
      per.back()["moving_collision"] = t.moving_collision == 1;
      per.back()["min_moving_distance"] = std::isfinite(t.min_moving_distance)
                                              ? nlohmann::ordered_json(t.min_moving_distance)
                                              : nlohmann::ordered_json(nullptr);
    }
  }
  return j;
}

void print_evaluation(const Evaluation& e, const EvalOptions& o) {
  std::printf("%-5s %-10s %6s %9s %9s %9s\n", "task", "outcome", "steps", "return", "cost",
              "min_clr");
  for (const auto& t : e.tasks)
    std::printf("%-5d %-10s %6d %9.2f %9.2f %9.3f\n", t.task, outcome_name(t.episode.outcome),
                t.episode.length, t.episode.ret, t.episode.cost, t.episode.min_clearance);
  const auto maps = e.per_map();
  if (maps.size() > 1) {
    std::printf("\n%-5s %6s %8s %8s %10s %8s %10s\n", "map", "tasks", "SR %", "CR %", "timeout %",
                "MMC m", "mean cost");
    for (const auto& [m, sum] : maps)
      std::printf("%-5d %6ld %8.2f %8.2f %10.2f %8.3f %10.3f\n", m, sum.episodes,
                  sum.success_rate(), sum.collision_rate(), sum.timeout_rate(), sum.mmc(),
                  sum.mean_cost());
  }
  const EpisodeStats all = e.all();
  std::printf("\n%s, %s split of %s (%d tasks), %lld training steps:\n", o.policy.c_str(),
              o.split.c_str(), e.source.c_str(), static_cast<int>(e.tasks.size()),
              static_cast<long long>(e.trained_steps));
  std::printf(
      "SR %.2f %%  CR %.2f %%  timeout %.2f %%  MMC %.3f m  mean episode cost %.3f  mean "
      "return %.2f\n",
      all.success_rate(), all.collision_rate(), all.timeout_rate(), all.mmc(), all.mean_cost(),
      all.mean_return());
  if (e.beam_collisions)
    std::printf(
        "episodes with an exact contact %.2f %% (collisions above are the reference's beam test)\n",
        e.contact_rate());
  if (e.moving_known) {
    int n = 0;
    const double d = e.mean_min_moving_distance(&n);
    std::printf(
        "collisions with moving obstacles %.2f %%, with the map's %.2f %%; MMC to the moving "
        "obstacles %.3f m (%d successes)\n",
        e.moving_collision_rate(), all.collision_rate() - e.moving_collision_rate(), d, n);
  }
}

}  // namespace navenv::train
