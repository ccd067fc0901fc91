#pragma once
/// @file lagrange.hpp
/// The Lagrange multiplier of LPPO, updated once per iteration from the mean episode cost J_c
/// against the cost limit d. Two rules:
///  - "gradient": gradient ascent on lambda * (J_c - d) with Adam, clamped to [0, lambda_max]
///    (OmniSafe's PPO-Lag, lagrange.py).
///  - "pid": the PID Lagrangian of Stooke, Achiam & Abbeel (ICML 2020), Algorithm 2 with
///    OmniSafe's EMA smoothing of the proportional error and the cost fed to the derivative.
/// "none" holds lambda at 0 (plain PPO).

#include <cstdint>
#include <string>
#include <vector>

#include "navenv/agent/config.hpp"

namespace navenv::agent {

struct Lagrange {
  using Rule = Lagrangian;
  explicit Lagrange(const AgentConfig& c);

  /// One update from this iteration's mean episode cost; returns the new lambda.
  double update(double mean_episode_cost);

  Rule rule;
  double limit, lambda_max;
  // gradient rule: the multiplier before the clamp is Adam's parameter
  double lr, adam_m = 0, adam_v = 0;
  std::int64_t adam_t = 0;
  // pid rule
  double kp, ki, kd, alpha_p, alpha_d;
  int d_delay;
  double pid_i = 0, delta_p = 0, cost_d = 0;
  std::vector<double> cost_ds;  ///< last d_delay smoothed costs, oldest first (starts as {0})
  double lambda = 0;            ///< the multiplier
};

}  // namespace navenv::agent
