#pragma once
/// @file episode_stats.hpp
/// Sums over finished episodes: a training iteration's figures (metrics.csv), a split's in an
/// evaluation (the paper's SR, CR, MMC, episode cost), a soak run's counts. One struct for all,
/// so that a success rate means the same everywhere.
#include <cmath>

#include "navenv/env/outcome.hpp"
#include "navenv/env/step_fields.hpp"

namespace navenv {

/// One finished episode as the env reports it on its last step (float32, as a server sends it).
struct Episode {
  Outcome outcome = Outcome::none;
  int length = 0;
  float ret = 0, cost = 0, min_clearance = 0;
};

/// Row i of a step's outputs, where an episode ended there (outcome none elsewhere).
inline Episode episode_of(const StepOutputs& out, int i) {
  return {static_cast<Outcome>(out.outcome[i]), out.episode_length[i], out.episode_return[i],
          out.episode_cost[i], out.episode_min_clearance[i]};
}

/// Counts and sums over episodes; the means and rates are nan without an episode.
struct EpisodeStats {
  long episodes = 0, success = 0, collision = 0, timeout = 0;
  double ret = 0, cost = 0, length = 0, min_clearance = 0;  ///< sums over all episodes
  double success_min_clearance = 0;  ///< sum over the successful episodes (the paper's MMC)

  void add(const Episode& e) {
    ++episodes;
    success += e.outcome == Outcome::success;
    collision += e.outcome == Outcome::collision;
    timeout += e.outcome == Outcome::timeout;
    ret += e.ret;
    cost += e.cost;
    length += e.length;
    min_clearance += e.min_clearance;
    if (e.outcome == Outcome::success) success_min_clearance += e.min_clearance;
  }
  /// The episodes that ended at this step of a group (rows whose outcome is not none).
  void add(const GroupArrays& g) {
    for (int i = 0; i < g.count; ++i)
      if (static_cast<Outcome>(g.out.outcome[i]) != Outcome::none) add(episode_of(g.out, i));
  }

  double mean_return() const { return mean(ret); }
  double mean_cost() const { return mean(cost); }
  double mean_length() const { return mean(length); }
  /// Mean of the episodes' smallest clearance, over all episodes.
  double mean_min_clearance() const { return mean(min_clearance); }
  /// The paper's MMC: the mean smallest clearance over the successful episodes.
  double mmc() const {
    return success ? success_min_clearance / static_cast<double>(success) : std::nan("");
  }
  /// Percentages of the episodes.
  double success_rate() const { return percent(success); }
  double collision_rate() const { return percent(collision); }
  double timeout_rate() const { return percent(timeout); }

 private:
  double mean(double sum) const {
    return episodes ? sum / static_cast<double>(episodes) : std::nan("");
  }
  double percent(long n) const {
    return episodes ? 100.0 * static_cast<double>(n) / static_cast<double>(episodes) : std::nan("");
  }
};

}  // namespace navenv
