#pragma once
/// @file gae.hpp
/// Generalised advantage estimation (Schulman et al. 2016), used for the reward and the cost.
/// Rollout arrays are time-major: entry t * n + i is env i at step t (T steps, n envs).

#include <cstdint>

namespace navenv::agent {

/// Computes advantages and returns (adv + value) of a T x n rollout.
///  - values: (T + 1) * n; values[t * n + i] = V(s_t), row T = V of the observation after the
///    last step (the bootstrap of episodes still running).
///  - final_values: V(final observation), read only where truncated and not terminated: a
///    truncated episode is bootstrapped from its final observation, a terminated one is not.
///  - the advantage recursion stops at every episode end (terminated or truncated).
/// delta_t = r_t + gamma * next_t - V(s_t);  A_t = delta_t + gamma * lambda * (1 - done_t) *
/// A_{t+1}.
void compute_gae(int T, int n, const float* rewards, const float* values, const float* final_values,
                 const std::uint8_t* terminated, const std::uint8_t* truncated, double gamma,
                 double lambda, float* advantages, float* returns);

}  // namespace navenv::agent
