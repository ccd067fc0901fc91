#pragma once
/// @file trajectory.hpp
/// The trajectory line format shared by navenv-replay, navenv-eval --trajectories and
/// navenv-render --trajectory: one JSON object per step (step 0 = the state after reset).

#include <nlohmann/json.hpp>

#include "navenv/env/env.hpp"

namespace navenv {

/// step, x, y, theta, v, gamma, obs, [a, omega when `action` is given], reward, cost,
/// terminated, truncated, collision, goal_reached, min_clearance, over_speed, over_steer.
nlohmann::ordered_json trajectory_line(int step, const EnvState& st, const float* obs, int obs_dim,
                                       const StepResult& r, const float* action = nullptr);

/// Adds outcome, episode_return, episode_cost, episode_length, episode_min_clearance to the
/// line of an episode's last step.
void add_episode_summary(nlohmann::ordered_json& line, const EnvState& st, const StepResult& r);

}  // namespace navenv
