// navenv-eval: the deterministic policy (the action mean) on every task of a split, once each;
// the paper's metrics (spec section 9): SR, CR, timeout rate, MMC, mean episode cost, and the
// outcome of every task. Optionally the trajectories as navenv-replay JSON lines.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "navenv/agent/checkpoint.hpp"
#include "navenv/env/config.hpp"
#include "navenv/env/dataset.hpp"
#include "navenv/env/env.hpp"
#include "navenv/env/scenario.hpp"
#include "navenv/env/trajectory.hpp"

namespace fs = std::filesystem;
using namespace navenv;

namespace {

struct TaskResult {
  int task = 0;
  Outcome outcome = Outcome::none;
  int length = 0;
  double ret = 0, cost = 0, min_clearance = 0;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"navenv-eval: deterministic policy on every task of a split once; SR, CR, timeouts, MMC, cost"};
  std::string policy_path, dataset_path, split_text = "val", config_path, traj_dir;
  bool as_json = false;
  app.add_option("--policy", policy_path, "checkpoint or policy file (runs/X/policy.json, agent/policies/*.json)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--dataset", dataset_path, "dataset JSON")->required()->check(CLI::ExistingFile);
  app.add_option("--split", split_text, "train or val")->capture_default_str()->check(CLI::IsMember({"train", "val"}));
  app.add_option("--config", config_path, "env config JSON (default: the one stored with the policy)")
      ->check(CLI::ExistingFile);
  app.add_flag("--json", as_json, "print one JSON object instead of the table");
  app.add_option("--trajectories", traj_dir,
                 "write <DIR>/<split>_task<NNN>.jsonl per task (navenv-replay lines, for navenv-render)");
  CLI11_PARSE(app, argc, argv);

  try {
    agent::LoadedPolicy lp = agent::load_policy(policy_path, 1);
    EnvConfig cfg;
    if (!config_path.empty()) cfg = load_env_config(config_path);
    else if (lp.meta.contains("env_config")) cfg = env_config_from_json(lp.meta.at("env_config"), policy_path + ": meta.env_config");
    const Split split = parse_split(split_text);
    const Scenario sc(load_dataset(dataset_path, cfg.vehicle), cfg);
    if (sc.obs_dim() != lp.policy->obs_dim())
      throw std::runtime_error(policy_path + ": the policy takes obs_dim " + std::to_string(lp.policy->obs_dim()) +
                               " but the env gives " + std::to_string(sc.obs_dim()) + " (frame_stack/n_rays differ)");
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
      if (!traj_dir.empty()) lines += trajectory_line(0, st, obs.data(), sc.obs_dim(), r).dump() + "\n";
      for (int step = 1;; ++step) {
        lp.policy->act_mean(obs.data(), 1, action);
        r = step_env(sc, st, split, action[0], action[1], obs.data());
        if (!traj_dir.empty()) {
          auto j = trajectory_line(step, st, obs.data(), sc.obs_dim(), r, action);
          if (r.terminated || r.truncated) add_episode_summary(j, st, r);
          lines += j.dump() + "\n";
        }
        if (r.terminated || r.truncated) break;
      }
      results.push_back({task, r.outcome, st.elapsed, st.episode_return, st.episode_cost, st.episode_min_clearance});
      if (!traj_dir.empty()) {
        char name[64];
        std::snprintf(name, sizeof name, "%s_task%03d.jsonl", split_name(split), task);
        std::ofstream f(fs::path(traj_dir) / name, std::ios::trunc);
        f << lines;
        if (!f) throw std::runtime_error((fs::path(traj_dir) / name).string() + ": write failed");
      }
    }

    int succ = 0, coll = 0, tout = 0;
    double mmc = 0, cost = 0, ret = 0;
    for (const auto& t : results) {
      succ += t.outcome == Outcome::success;
      coll += t.outcome == Outcome::collision;
      tout += t.outcome == Outcome::timeout;
      if (t.outcome == Outcome::success) mmc += t.min_clearance;
      cost += t.cost;
      ret += t.ret;
    }
    const double N = n;
    const double sr = 100.0 * succ / N, cr = 100.0 * coll / N, tr = 100.0 * tout / N;
    const double mmc_v = succ ? mmc / succ : std::nan("");
    if (as_json) {
      nlohmann::ordered_json j;
      j["policy"] = policy_path;
      j["dataset"] = dataset_path;
      j["dataset_hash"] = dataset_hash(sc.dataset());
      j["split"] = split_text;
      j["trained_steps"] = lp.global_step;
      j["tasks"] = n;
      j["success_rate"] = sr;
      j["collision_rate"] = cr;
      j["timeout_rate"] = tr;
      j["mmc"] = succ ? nlohmann::ordered_json(mmc_v) : nlohmann::ordered_json(nullptr);
      j["mean_episode_cost"] = cost / N;
      j["mean_return"] = ret / N;
      auto& per = j["per_task"] = nlohmann::ordered_json::array();
      for (const auto& t : results)
        per.push_back({{"task", t.task}, {"outcome", outcome_name(t.outcome)}, {"length", t.length},
                       {"return", t.ret}, {"episode_cost", t.cost}, {"episode_min_clearance", t.min_clearance}});
      std::cout << j.dump() << '\n';
    } else {
      std::printf("%-5s %-10s %6s %9s %9s %9s\n", "task", "outcome", "steps", "return", "cost", "min_clr");
      for (const auto& t : results)
        std::printf("%-5d %-10s %6d %9.2f %9.2f %9.3f\n", t.task, outcome_name(t.outcome), t.length, t.ret, t.cost,
                    t.min_clearance);
      std::printf("\n%s, %s split of %s (%d tasks), %lld training steps:\n", policy_path.c_str(), split_text.c_str(),
                  dataset_path.c_str(), n, static_cast<long long>(lp.global_step));
      std::printf("SR %.2f %%  CR %.2f %%  timeout %.2f %%  MMC %.3f m  mean episode cost %.3f  mean return %.2f\n", sr,
                  cr, tr, mmc_v, cost / N, ret / N);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "navenv-eval: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
