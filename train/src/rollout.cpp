#include "navenv/train/rollout.hpp"

#include <algorithm>

#include "navenv/train/stop.hpp"

namespace navenv::train {

bool Rollout::run(agent::Learner& learner, EnvStepper& stepper, int steps, EpisodeStats& episodes) {
  const bool interruptible = learner.collective().size() == 1;
  const int groups = stepper.num_groups();
  std::fill(steps_done_.begin(), steps_done_.end(), 0);
  for (int g = 0; g < groups; ++g) {
    const auto& io = stepper.group(g);
    learner.act(io.first, io.count, io.out.obs, io.actions);
    stepper.submit_step(g);
  }
  while (stepper.pending() > 0) {
    const int g = stepper.collect();
    const auto& io = stepper.group(g);
    learner.record(io.first, io.count, io.out.reward, io.out.cost, io.out.terminated,
                   io.out.truncated, io.out.final_obs);
    episodes.add(io);
    if (++steps_done_[static_cast<std::size_t>(g)] < steps &&
        !(interruptible && stop_requested())) {
      learner.act(io.first, io.count, io.out.obs, io.actions);
      stepper.submit_step(g);
    }
  }
  if (interruptible && stop_requested()) return false;
  for (int g = 0; g < groups; ++g) {
    const auto& io = stepper.group(g);
    learner.bootstrap(io.first, io.count, io.out.obs);
  }
  return true;
}

}  // namespace navenv::train
