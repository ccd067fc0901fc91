#include "navenv/env/env_stepper.hpp"

#include <stdexcept>

namespace navenv {

InProcessStepper::InProcessStepper(const Scenario& sc, VecEnvConfig cfg, int groups)
    : env_(sc, cfg), spec_(env_spec_json(sc)) {
  if (groups < 1 || cfg.num_envs % groups != 0)
    throw std::invalid_argument("groups (" + std::to_string(groups) + ") must divide num_envs (" +
                                std::to_string(cfg.num_envs) + ")");
  bounds_ = navenv::action_bounds(spec_, "in-process env");
  const int per = cfg.num_envs / groups;
  const auto n = static_cast<std::size_t>(groups);
  bufs_.reserve(n);
  actions_.reserve(n);
  for (int g = 0; g < groups; ++g) {
    bufs_.emplace_back(per, sc.obs_dim());
    actions_.emplace_back(static_cast<std::size_t>(per) * VecEnv::action_dim, 0.0f);
    GroupArrays a;
    a.group = g;
    a.first = g * per;
    a.count = per;
    a.obs_dim = sc.obs_dim();
    a.action_dim = VecEnv::action_dim;
    a.actions = actions_.back().data();
    a.out = bufs_.back().view();
    groups_.push_back(a);
  }
  queue_.assign(n + 1, 0);
}

std::string InProcessStepper::describe() const {
  return "in-process VecEnv (" + std::to_string(num_envs()) + " envs, " +
         std::to_string(num_groups()) + " groups, sequential)";
}

void InProcessStepper::reset_all() {
  for (const GroupArrays& a : groups_) env_.reset(a.first, a.count, a.out);
}

void InProcessStepper::submit_step(int g) {
  queue_[queue_end_ % queue_.size()] = g;
  ++queue_end_;
}

int InProcessStepper::collect() {
  if (queue_begin_ == queue_end_) throw std::logic_error("collect() with nothing submitted");
  const int g = queue_[queue_begin_ % queue_.size()];
  ++queue_begin_;
  const GroupArrays& a = groups_[static_cast<std::size_t>(g)];
  env_.step(a.first, a.count, a.actions, a.out);
  return g;
}

}  // namespace navenv
