#pragma once
// A tiny synthetic task for learner tests: each step shows a target t ~ U[-1, 1] (obs =
// [t, 1, noise]); the physical action a in [-2, 2] earns reward -|a - 1.5 t| and costs max(0, a).
// Episodes are truncated after 5 steps, so the truncation bootstrap is exercised.
#include <cmath>
#include <cstdint>
#include <vector>

#include "navenv/agent/learner.hpp"
#include "navenv/util/rng.hpp"

struct SyntheticEnv {
  static constexpr int obs_dim = 3, episode = 5;
  explicit SyntheticEnv(int num, std::uint64_t seed)
      : n(num),
        rng(seed),
        obs(3 * num),
        final_obs(3 * num),
        reward(num),
        cost(num),
        term(num),
        trunc(num),
        t(num),
        len(num, 0) {
    for (int i = 0; i < n; ++i) draw(i, obs.data());
  }
  void draw(int i, float* o) {
    t[i] = rng.uniform(-1, 1);
    o[3 * i] = static_cast<float>(t[i]);
    o[3 * i + 1] = 1.0f;
    o[3 * i + 2] = static_cast<float>(0.1 * rng.normal());
  }
  // Steps envs [first, first + count) with count physical actions.
  void step(int first, int count, const float* a) {
    for (int j = 0; j < count; ++j) {
      const int i = first + j;
      reward[i] = static_cast<float>(-std::abs(a[j] - 1.5 * t[i]));
      cost[i] = std::max(0.0f, a[j]);
      term[i] = 0;
      trunc[i] = ++len[i] == episode;
      episode_cost_acc[i] += cost[i];
      if (trunc[i]) {
        draw(i, final_obs.data());
        len[i] = 0;
        finished_costs.push_back(episode_cost_acc[i]);
        episode_cost_acc[i] = 0;
      }
      draw(i, obs.data());
    }
  }
  int n;
  navenv::Rng rng;
  std::vector<float> obs, final_obs, reward, cost;
  std::vector<std::uint8_t> term, trunc;
  std::vector<double> t;
  std::vector<int> len;
  std::vector<double> episode_cost_acc = std::vector<double>(static_cast<std::size_t>(n), 0.0);
  std::vector<double> finished_costs;
};

inline navenv::agent::AgentConfig synthetic_config() {
  navenv::agent::AgentConfig c;
  c.num_envs = 8;
  c.groups = 2;
  c.rollout_steps = 32;
  c.num_minibatches = 4;
  c.update_epochs = 10;
  c.learning_rate = 3e-3;
  c.total_steps = 256 * 60;
  c.actor_hidden = {16};
  c.critic_hidden = {16};
  c.init_log_std = 0.0;
  c.gamma = 0.99;
  c.ent_coef = 0.0;
  return c;
}

// One iteration with two groups stepped alternately; returns the update's stats.
inline navenv::agent::UpdateStats iterate(navenv::agent::Learner& l, SyntheticEnv& env) {
  const auto& c = l.config();
  const int g = c.num_envs / c.groups;
  std::vector<float> actions(static_cast<std::size_t>(c.num_envs));
  env.finished_costs.clear();
  for (int s = 0; s < c.rollout_steps; ++s)
    for (int first = 0; first < c.num_envs; first += g) {
      l.act(first, g, env.obs.data() + 3 * first, actions.data() + first);
      env.step(first, g, actions.data() + first);
      l.record(first, g, env.reward.data() + first, env.cost.data() + first,
               env.term.data() + first, env.trunc.data() + first, env.final_obs.data() + 3 * first);
    }
  for (int first = 0; first < c.num_envs; first += g)
    l.bootstrap(first, g, env.obs.data() + 3 * first);
  double mc = 0;
  for (double x : env.finished_costs) mc += x;
  std::optional<double> jc;
  if (!env.finished_costs.empty()) jc = mc / static_cast<double>(env.finished_costs.size());
  return l.update(jc);
}

// Mean |a - 1.5 t| and mean cost of the deterministic policy on fresh targets.
inline std::pair<double, double> evaluate(navenv::agent::Learner& l) {
  navenv::Rng rng(999);
  double err = 0, cost = 0;
  for (int i = 0; i < 200; ++i) {
    const double t = rng.uniform(-1, 1);
    const float o[3] = {static_cast<float>(t), 1.0f, 0.0f};
    float a = 0;
    l.policy.act_mean(o, 1, &a);
    err += std::abs(a - 1.5 * t);
    cost += std::max(0.0f, a);
  }
  return {err / 200, cost / 200};
}
