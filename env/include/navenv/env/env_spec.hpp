#pragma once
/// @file env_spec.hpp
/// How the env describes itself to a learner: the observation's field names, the action's names
/// and bounds, the outcome names, the autoreset mode, the episode limit and the full env config.
/// The server publishes it in its segment; the learner programs, navenv-eval and the Python
/// package read it from there or, in-process, from this function.

#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

#include "navenv/env/config.hpp"
#include "navenv/env/scenario.hpp"
#include "navenv/env/vector_env.hpp"

namespace navenv {

/// Version of the env_spec_json object's keys (bumped when a key changes meaning).
/// Version 2: obs_low/obs_high; autoreset moved to vec_env_spec_json and may be any mode.
inline constexpr int kEnvSpecVersion = 2;

/// Names of the obs_dim observation values, oldest frame first when frames are stacked
/// ("frame0.range_0", ...; without stacking "range_0", ..., "dx", ...).
std::vector<std::string> obs_field_names(const EnvConfig& c);

/// Bounds of every observation value (obs_dim each, as float32 rounds them): ranges in
/// [0, range_max], angles in [-pi, pi], speed, steering and the previous action within the
/// vehicle's limits and the dataset's start and goal states; dx and dy within the longest
/// start-goal distance plus the longest drive of an episode (v_max dt max_episode_steps).
struct ObsBounds {
  std::vector<float> low, high;
};
ObsBounds obs_bounds(const Scenario& sc);

/// The env's description: env, env_spec_version, frame_dim, frame_stack, n_rays, obs_fields,
/// obs_low, obs_high (obs_bounds; null for an infinite bound), action_fields, action_low,
/// action_high, outcomes (indexed by Outcome), max_episode_steps and env_config.
nlohmann::json env_spec_json(const Scenario& sc);

/// A VecEnv's description, as navenv-server publishes it and the Python package reports it:
/// env_spec_json plus dataset {name, version, hash, path, num_tasks}, split, order, seed,
/// autoreset ("same-step", "next-step", "disabled"), num_envs, obs_dim and action_dim. A server
/// passes `server_threads`, the threads that split a group's step, published as "threads"; the
/// in-process env has none. (The protocol server adds its own keys: protocol_version, layout,
/// num_groups, ...)
nlohmann::json vec_env_spec_json(const VecEnv& env, const std::string& dataset_path,
                                 std::optional<int> server_threads = std::nullopt);

/// The physical action bounds of a spec (action_low, action_high), checked to be finite and
/// ordered; `where` names the spec's source in errors.
struct ActionBounds {
  std::vector<float> low, high;
};
ActionBounds action_bounds(const nlohmann::json& spec, const std::string& where);

}  // namespace navenv
