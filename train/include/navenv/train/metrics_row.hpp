#pragma once
/// @file metrics_row.hpp
/// An iteration's row of metrics.csv (navenv::agent::kMetricsColumns), from its episodes, its
/// update and its times.
#include <cstdint>

#include "navenv/agent/collective.hpp"
#include "navenv/agent/learner.hpp"
#include "navenv/agent/metrics.hpp"
#include "navenv/env/episode_stats.hpp"

namespace navenv::train {

/// Times of one iteration [s].
struct IterationTimes {
  double rollout = 0, iteration = 0;  ///< this rank's rollout, and its rollout + update
  double wall = 0;                    ///< since training started
};

/// Where the run stands after an update.
struct IterationCounts {
  std::int64_t iteration = 0;  ///< iterations completed
  std::int64_t env_steps = 0;  ///< env steps so far (all ranks)
  std::int64_t batch = 0;      ///< this rank's env steps per iteration
};

/// The row of an iteration. `episodes` are those of all ranks (merge_over_ranks). Collective:
/// every rank calls it (it gathers each rank's steps/s).
agent::MetricsRow metrics_row(const IterationCounts& counts, const EpisodeStats& episodes,
                              const agent::UpdateStats& update, const IterationTimes& times,
                              agent::Collective& comm);

/// The row after `learner`'s latest update. `batch` is this rank's; `episodes` those of all
/// ranks (merge_over_ranks). Collective: every rank calls it (it gathers each rank's steps/s).
agent::MetricsRow metrics_row(const agent::Learner& learner, std::int64_t batch,
                              const EpisodeStats& episodes, const agent::UpdateStats& update,
                              const IterationTimes& times);

}  // namespace navenv::train
