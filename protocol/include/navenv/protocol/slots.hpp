#pragma once
/// @file slots.hpp
/// Typed views of one group's arrays inside a mapped segment. The server writes env results
/// straight into them (data written once, where the learner reads it); the client reads them
/// in place.

#include <cstdint>
#include <span>

#include "navenv/protocol/layout.hpp"

namespace navenv::protocol {

/// Raw pointers to one group's arrays (rows = envs first .. first + count - 1).
struct GroupSlots {
  int group = 0, first = 0, count = 0, obs_dim = 0, action_dim = 0;
  float* actions = nullptr;  ///< count x action_dim, written by the client
  float* obs = nullptr;      ///< count x obs_dim; after an episode ends: the next one's first
  float* final_obs = nullptr;  ///< count x obs_dim; rows where an episode ended this step
  float* reward = nullptr;
  float* cost = nullptr;
  std::uint8_t* terminated = nullptr;
  std::uint8_t* truncated = nullptr;
  std::int32_t* env_id = nullptr;
  std::int32_t* task_id = nullptr;
  std::int32_t* elapsed_step = nullptr;
  float* min_clearance = nullptr;
  std::uint8_t* collision = nullptr;
  std::uint8_t* goal_reached = nullptr;
  std::uint8_t* over_speed = nullptr;
  std::uint8_t* over_steer = nullptr;
  float* episode_return = nullptr;
  float* episode_cost = nullptr;
  std::int32_t* episode_length = nullptr;
  std::uint8_t* outcome = nullptr;  ///< 0 none, 1 success, 2 collision, 3 timeout
  float* episode_min_clearance = nullptr;
  std::int32_t* next_task_id = nullptr;
};

/// The slots of group g of a segment whose base is `base` (the group table must be filled).
GroupSlots group_slots(std::byte* base, const GroupDesc& desc, int group, int obs_dim,
                       int action_dim);

/// What the client sees of a group: spans over the shared arrays, no copies. Outputs are
/// valid between the group's completion and its next submission.
struct GroupView {
  int group = 0, first = 0, count = 0, obs_dim = 0, action_dim = 0;
  std::span<float> actions;
  std::span<const float> obs, final_obs, reward, cost, min_clearance, episode_return,
      episode_cost, episode_min_clearance;
  std::span<const std::uint8_t> terminated, truncated, collision, goal_reached, over_speed,
      over_steer, outcome;
  std::span<const std::int32_t> env_id, task_id, elapsed_step, episode_length, next_task_id;

  /// Row i (env first + i) of obs / final_obs / actions.
  std::span<const float> obs_row(int i) const { return obs.subspan(std::size_t(i) * obs_dim, obs_dim); }
  std::span<const float> final_obs_row(int i) const {
    return final_obs.subspan(std::size_t(i) * obs_dim, obs_dim);
  }
  std::span<float> action_row(int i) const {
    return actions.subspan(std::size_t(i) * action_dim, action_dim);
  }
};

GroupView make_view(const GroupSlots& s);

}  // namespace navenv::protocol
