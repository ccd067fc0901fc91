#pragma once
/// @file env_stepper.hpp
/// How a learner steps envs through per-group arrays (navenv::GroupArrays): it writes a group's
/// actions, submits the group, collects any finished group and reads its outputs in place. The
/// envs run in this process (InProcessStepper, here) or in a navenv-server
/// (navenv::protocol::ServedStepper, which double-buffers the groups).
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "navenv/env/env_spec.hpp"
#include "navenv/env/scenario.hpp"
#include "navenv/env/vector_env.hpp"

namespace navenv {

/// N envs in G groups, stepped group by group; the same calls whether they run here or served.
class EnvStepper {
 public:
  virtual ~EnvStepper() = default;
  virtual int num_envs() const = 0;
  virtual int num_groups() const = 0;
  virtual int obs_dim() const = 0;
  /// The env's spec (navenv::env_spec_json); a server adds split, order, dataset, seed, ...
  virtual const nlohmann::json& spec() const = 0;
  /// The physical action bounds of spec().
  const ActionBounds& action_bounds() const { return bounds_; }
  /// One line for logs and config.json ("navenv server 'x' (pid 12, 64 envs, 2 groups)").
  virtual std::string describe() const = 0;
  /// Group g's arrays; outputs valid from its collection to its next submission.
  virtual const GroupArrays& group(int g) const = 0;
  /// New episodes in every env; waits.
  virtual void reset_all() = 0;
  /// Steps group g with the actions in group(g).actions (asynchronous when served).
  virtual void submit_step(int g) = 0;
  /// Waits for a submitted group to finish and returns it.
  virtual int collect() = 0;
  /// Groups submitted and not yet collected.
  virtual int pending() const = 0;

 protected:
  ActionBounds bounds_;
};

/// The envs in this process: submit_step only queues; collect steps the oldest queued group.
class InProcessStepper final : public EnvStepper {
 public:
  /// Throws std::invalid_argument unless `groups` divides cfg.num_envs.
  InProcessStepper(const Scenario& sc, VecEnvConfig cfg, int groups);
  int num_envs() const override { return env_.num_envs(); }
  int num_groups() const override { return static_cast<int>(groups_.size()); }
  int obs_dim() const override { return env_.obs_dim(); }
  const nlohmann::json& spec() const override { return spec_; }
  std::string describe() const override;
  const GroupArrays& group(int g) const override { return groups_[static_cast<std::size_t>(g)]; }
  void reset_all() override;
  void submit_step(int g) override;
  int collect() override;
  int pending() const override { return static_cast<int>(queue_end_ - queue_begin_); }

 private:
  VecEnv env_;
  nlohmann::json spec_;
  std::vector<StepBuffers> bufs_;
  std::vector<std::vector<float>> actions_;
  std::vector<GroupArrays> groups_;
  std::vector<int> queue_;  // ring of submitted groups
  std::size_t queue_begin_ = 0, queue_end_ = 0;
};

}  // namespace navenv
