#pragma once
/// @file step_fields.hpp
/// The outputs of a step, listed once (in the manner of MuJoCo's mjxmacro.h). Everything that
/// names them all is made from NAVENV_STEP_FIELDS: the caller-owned StepOutputs, its owning
/// StepBuffers, the view of one group's arrays (GroupArrays), the shared-memory layout's field
/// table and offsets (protocol/layout.hpp) and the server's and learners' mappings. Adding an
/// output is one line here plus the code in VecEnv::reset/step that computes it.

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

// X(name, element type, width, info, meaning). Width: `one` value per env, or `obs` (obs_dim).
// Info: where a Gymnasium-style env reports the field (StepFieldInfo): `own` (a value of the
// step's tuple), `final` (the ended episode's last observation), `step` (the info of a step),
// `flag` (the same, as a bool), `reset` (the info of a reset and of a step), `end` (the info of
// the step that ended an episode) or `vector` (the vector's own bookkeeping, not an env's info).
// The order is the order of the arrays in the shared-memory segment (after the inputs), so a
// reordering changes the protocol's layout_hash.
#define NAVENV_STEP_FIELDS(X)                                                                      \
  X(obs, float, obs, own, "observation after the step; where an episode ended, see autoreset")     \
  X(final_obs, float, obs, final,                                                                  \
    "last observation of the episode that ended (rows where one ended)")                           \
  X(reward, float, one, own, "reward of the step")                                                 \
  X(cost, float, one, step, "safety cost of the step (speed within the margin of an obstacle)")    \
  X(terminated, std::uint8_t, one, own, "1 where the episode ended by success or collision")       \
  X(truncated, std::uint8_t, one, own, "1 where it ended at the step limit or a non-finite state") \
  X(env_id, std::int32_t, one, vector, "index of the env in the vector")                           \
  X(task_id, std::int32_t, one, reset,                                                             \
    "task of the step (the finished episode's on an autoreset)")                                   \
  X(elapsed_step, std::int32_t, one, step, "steps of the episode after this step")                 \
  X(min_clearance, float, one, step, "smallest lidar clearance of the step [m]")                   \
  X(collision, std::uint8_t, one, flag, "1 where the car touched an obstacle or left the map")     \
  X(goal_reached, std::uint8_t, one, flag, "1 where the car is at the goal within the tolerances") \
  X(over_speed, std::uint8_t, one, flag, "1 where |a| exceeded a_max (the action was clipped)")    \
  X(over_steer, std::uint8_t, one, flag, "1 where |omega| exceeded omega_max (clipped)")           \
  X(episode_return, float, one, end, "return of the episode that ended (rows where one ended)")    \
  X(episode_cost, float, one, end, "summed cost of the episode that ended")                        \
  X(episode_length, std::int32_t, one, end, "steps of the episode that ended")                     \
  X(outcome, std::uint8_t, one, end, "Outcome of the episode that ended; none (0) elsewhere")      \
  X(episode_min_clearance, float, one, end, "smallest clearance over the episode that ended [m]")  \
  X(next_task_id, std::int32_t, one, vector, "task the env runs now (after any autoreset)")

// The fields of one env's step report (StepResult, env.hpp) that are also step outputs above
// and keys of a trajectory line (trajectory.hpp), under the same names: the struct, VecEnv's
// copy into the outputs and the line are made from it. X(name, type); the order is the order
// of a trajectory line's keys, so a reordering changes the lines written.
// clang-format off
#define NAVENV_STEP_RESULT_FIELDS(X)                                                          \
  X(reward, double) X(cost, double) X(terminated, bool) X(truncated, bool) X(collision, bool) \
  X(goal_reached, bool) X(min_clearance, double) X(over_speed, bool) X(over_steer, bool)
// clang-format on

namespace navenv {

/// Elements per env of a step field.
enum class StepFieldWidth : std::uint8_t { one = 0, obs = 1 };

/// Where a Gymnasium-style env reports a step field (the table's info column).
enum class StepFieldInfo : std::uint8_t { own, final, step, flag, reset, end, vector };

/// Caller-owned output arrays for a range of `count` envs; row i belongs to env first + i.
/// Rows of `obs` fields are obs_dim floats. final_obs row i and the episode_* entries are
/// written only where the episode ended this step (terminated or truncated); elsewhere they
/// keep what they held. Any pointer except obs may be null to skip that field.
struct StepOutputs {
#define NAVENV_X(name, type, width, info, meaning) type* name = nullptr;
  NAVENV_STEP_FIELDS(NAVENV_X)
#undef NAVENV_X

  /// The same arrays from row `first` on (null pointers stay null).
  StepOutputs rows_from(std::ptrdiff_t first, int obs_dim) const;
};

/// Owns the arrays of one StepOutputs for `count` envs (tools, tests, in-process learners).
struct StepBuffers {
  StepBuffers(int count, int obs_dim);
  StepOutputs view();
  int count, obs_dim;
#define NAVENV_X(name, type, width, info, meaning) std::vector<type> name;
  NAVENV_STEP_FIELDS(NAVENV_X)
#undef NAVENV_X
};

/// What VecEnv::reset_some does with one env (GroupArrays::reset_op).
enum class ResetOp : std::uint8_t {
  keep = 0,    ///< nothing: its rows are not written
  reset = 1,   ///< a new episode from its current task stream
  reseed = 2,  ///< VecEnv::seed_env(env, seed) first, then a new episode
};

/// One group of envs [first, first + count) and its arrays: the actions that go in (count x
/// action_dim, written by the learner) and the step outputs that come out. The memory belongs
/// to whoever hands the view out (StepBuffers in a process, the segment of a server); the
/// env, the server and the learners read and write through it in place.
struct GroupArrays {
  int group = 0, first = 0, count = 0, obs_dim = 0, action_dim = 0;
  float* actions = nullptr;
  /// reset_some's inputs (VecEnv::reset_some): a ResetOp and a seed per env; null where the
  /// owner has none.
  std::uint8_t* reset_op = nullptr;
  std::uint64_t* reset_seed = nullptr;
  StepOutputs out;

  /// Row i (env first + i) of obs, final_obs and actions.
  std::span<const float> obs_row(int i) const {
    return {out.obs + static_cast<std::ptrdiff_t>(i) * obs_dim, static_cast<std::size_t>(obs_dim)};
  }
  std::span<const float> final_obs_row(int i) const {
    return {out.final_obs + static_cast<std::ptrdiff_t>(i) * obs_dim,
            static_cast<std::size_t>(obs_dim)};
  }
  std::span<float> action_row(int i) const {
    return {actions + static_cast<std::ptrdiff_t>(i) * action_dim,
            static_cast<std::size_t>(action_dim)};
  }
};

// Defined here so that the table is header-only (target navenv::step_fields).
inline StepOutputs StepOutputs::rows_from(std::ptrdiff_t first, int obs_dim) const {
  StepOutputs o;
  auto at = [](auto* p, std::ptrdiff_t n) { return p ? p + n : p; };
#define NAVENV_X(name, type, width, info, meaning) \
  o.name = at(name, StepFieldWidth::width == StepFieldWidth::obs ? first * obs_dim : first);
  NAVENV_STEP_FIELDS(NAVENV_X)
#undef NAVENV_X
  return o;
}

inline StepBuffers::StepBuffers(int n, int dim) : count(n), obs_dim(dim) {
  const auto rows = static_cast<std::size_t>(n);
#define NAVENV_X(name, type, width, info, meaning)                                                \
  name.resize(StepFieldWidth::width == StepFieldWidth::obs ? rows * static_cast<std::size_t>(dim) \
                                                           : rows);
  NAVENV_STEP_FIELDS(NAVENV_X)
#undef NAVENV_X
}

inline StepOutputs StepBuffers::view() {
  StepOutputs o;
#define NAVENV_X(name, type, width, info, meaning) o.name = name.data();
  NAVENV_STEP_FIELDS(NAVENV_X)
#undef NAVENV_X
  return o;
}

}  // namespace navenv
