#pragma once
/// @file env_spec.hpp
/// How the env describes itself to a learner: the observation's field names, the action's names
/// and bounds, the outcome names, the autoreset mode, the episode limit and the full env config.
/// The server publishes it in its segment; the learner programs, navenv-eval and the Python
/// package read it from there or, in-process, from this function.

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "navenv/env/config.hpp"
#include "navenv/env/scenario.hpp"

namespace navenv {

/// Version of the env_spec_json object's keys (bumped when a key changes meaning).
inline constexpr int kEnvSpecVersion = 1;

/// Names of the obs_dim observation values, oldest frame first when frames are stacked
/// ("frame0.range_0", ...; without stacking "range_0", ..., "dx", ...).
std::vector<std::string> obs_field_names(const EnvConfig& c);

/// The env's description: env, env_spec_version, frame_dim, frame_stack, n_rays, obs_fields,
/// action_fields, action_low, action_high, autoreset ("same-step"), outcomes (indexed by
/// Outcome), max_episode_steps and env_config.
nlohmann::json env_spec_json(const Scenario& sc);

/// The physical action bounds of a spec (action_low, action_high), checked to be finite and
/// ordered; `where` names the spec's source in errors.
struct ActionBounds {
  std::vector<float> low, high;
};
ActionBounds action_bounds(const nlohmann::json& spec, const std::string& where);

}  // namespace navenv
