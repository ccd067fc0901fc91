#include "navenv/train/metrics_row.hpp"

#include <algorithm>
#include <vector>

namespace navenv::train {

agent::MetricsRow metrics_row(const agent::Learner& learner, std::int64_t batch,
                              const EpisodeStats& episodes, const agent::UpdateStats& update,
                              const IterationTimes& times) {
  return metrics_row({learner.iteration(), learner.global_step(), batch}, episodes, update, times,
                     learner.collective());
}

agent::MetricsRow metrics_row(const IterationCounts& counts, const EpisodeStats& ep,
                              const agent::UpdateStats& us, const IterationTimes& t,
                              agent::Collective& comm) {
  agent::MetricsRow r;
  // Every rank's steps/s this iteration (its own batch over its own iteration time).
  std::int64_t batch = counts.batch;
  const double mine = static_cast<double>(batch) / t.iteration;
  const std::vector<double> ranks = comm.allgather(&mine, 1);
  r.world_size = comm.size();
  r.rank_steps_per_s_min = *std::min_element(ranks.begin(), ranks.end());
  r.rank_steps_per_s_max = *std::max_element(ranks.begin(), ranks.end());
  batch *= r.world_size;  // the global batch
  r.iteration = counts.iteration;
  r.env_steps = counts.env_steps;
  r.wall_time_s = t.wall;
  r.steps_per_s = static_cast<double>(batch) / t.iteration;
  r.rollout_steps_per_s = static_cast<double>(batch) / t.rollout;
  r.rollout_s = t.rollout;
  r.update_s = us.seconds;
  r.episodes = ep.episodes;
  r.mean_return = ep.mean_return();
  r.mean_episode_cost = ep.mean_cost();
  r.mean_episode_length = ep.mean_length();
  r.success_rate = ep.success_rate();
  r.collision_rate = ep.collision_rate();
  r.timeout_rate = ep.timeout_rate();
  r.mean_min_clearance = ep.mean_min_clearance();
  r.lambda = us.lambda;
  r.learning_rate = us.learning_rate;
  r.pg_loss = us.pg_loss;
  r.v_loss = us.v_loss;
  r.c_loss = us.c_loss;
  r.entropy = us.entropy;
  r.approx_kl = us.approx_kl;
  r.clipfrac = us.clipfrac;
  r.explained_variance = us.explained_variance;
  r.epochs = us.epochs;
  r.update_samples_per_s = us.samples_per_second;
  return r;
}

}  // namespace navenv::train
