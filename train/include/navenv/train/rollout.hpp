#pragma once
/// @file rollout.hpp
/// One rollout of the learner over an EnvStepper's group pipeline.
#include <vector>

#include "navenv/agent/learner.hpp"
#include "navenv/env/env_stepper.hpp"
#include "navenv/env/episode_stats.hpp"

namespace navenv::train {

/// Collects `steps` steps of every group into the learner, and the bootstrap values. Every group
/// gets its first actions and is submitted; then whenever a group comes back it is recorded and
/// sent off again, so a server steps one group while the learner computes another's actions.
class Rollout {
 public:
  explicit Rollout(int groups) : steps_done_(static_cast<std::size_t>(groups), 0) {}
  /// Adds the episodes that ended to `episodes`. Returns false if stop_requested() cut the
  /// rollout short (one process only: ranks finish their rollouts together, and stop after the
  /// next update instead); the groups in flight are collected first.
  bool run(agent::Learner& learner, EnvStepper& stepper, int steps, EpisodeStats& episodes);

 private:
  std::vector<int> steps_done_;
};

}  // namespace navenv::train
