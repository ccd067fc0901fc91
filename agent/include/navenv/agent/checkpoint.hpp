#pragma once
/// @file checkpoint.hpp
/// Checkpoints: one JSON file with a format name and version, the resolved config, the env's
/// observation size and action bounds, and the learned state. Parameter arrays are stored as
/// base64 of little-endian float32/float64 (exact and small). A full checkpoint also holds the
/// critics, the Adam states, the multiplier state, the reward scaler and the step counters; a
/// policy file (agent/policies/) holds the actor, log-std and observation normaliser only.
/// Files are read and written with navenv/util/json_file.hpp (read_json_file,
/// write_json_atomic: a temporary name renamed into place, never half-written).

#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "navenv/agent/config.hpp"
#include "navenv/agent/learner.hpp"
#include "navenv/agent/policy.hpp"
#include "navenv/util/json_file.hpp"

namespace navenv::agent {

inline constexpr int kCheckpointFormatVersion = 1;
inline constexpr const char* kCheckpointFormat = "navenv-agent-checkpoint";

/// Everything needed to resume training. `meta` is stored as is (navenv-train puts the env
/// config and dataset there, so navenv-eval steps the env the policy was trained on).
nlohmann::json checkpoint_to_json(const Learner& l,
                                  const nlohmann::json& meta = nlohmann::json::object());
/// The policy only (enough for navenv-eval).
nlohmann::json policy_to_json(const Learner& l,
                              const nlohmann::json& meta = nlohmann::json::object());
/// The policy file of a policy trained by another learner (the PyTorch one, navenv._agent): the
/// layout of policy_to_json(Learner) from a Policy, the config it was trained with and the step
/// counters. Validates `config` first (std::runtime_error naming the field).
nlohmann::json policy_to_json(const Policy& p, const AgentConfig& config, std::int64_t global_step,
                              std::int64_t iteration,
                              const nlohmann::json& meta = nlohmann::json::object());
/// Restores a full checkpoint into `l` (built from the same config sizes and env). Throws
/// std::runtime_error naming `source` and what does not match (format, version, sizes).
void load_checkpoint(Learner& l, const nlohmann::json& j, const std::string& source);

/// Data-parallel: every rank takes rank 0's learned state (its full checkpoint, exactly), e.g. at
/// the start and after rank 0 loaded --resume. Nothing to do for a single process.
void broadcast_state(Learner& l);

/// A policy loaded from a checkpoint or policy file, with the config it was trained with.
struct LoadedPolicy {
  AgentConfig config;
  std::unique_ptr<Policy> policy;
  std::int64_t global_step = 0;
  std::int64_t iteration = 0;
  nlohmann::json meta;  ///< what navenv-train stored (env_config, dataset), or an empty object
};
/// Reads either kind of file; max_batch sizes the policy's workspace.
LoadedPolicy load_policy(const std::string& path, int max_batch);

}  // namespace navenv::agent
