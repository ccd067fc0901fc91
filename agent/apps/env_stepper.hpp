#pragma once
// How the learner programs step envs: in this process (navenv::VecEnv, sequential) or in a
// navenv-server over shared memory (group double buffering). Both hand out the same per-group
// arrays (navenv::GroupArrays): the learner writes actions, submits a group, collects any
// finished group and reads its outputs in place.
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "navenv/env/env_spec.hpp"
#include "navenv/env/scenario.hpp"
#include "navenv/env/vector_env.hpp"

namespace navenv::apps {

class EnvStepper {
 public:
  virtual ~EnvStepper() = default;
  virtual int num_envs() const = 0;
  virtual int num_groups() const = 0;
  virtual int obs_dim() const = 0;
  /// The env's spec (navenv::env_spec_json); a server adds split, order, dataset, seed, ...
  virtual const nlohmann::json& spec() const = 0;
  /// True when the envs run in a server (whose spec has split, order and dataset).
  virtual bool served() const = 0;
  /// The physical action bounds of spec().
  const ActionBounds& action_bounds() const { return bounds_; }
  virtual std::string describe() const = 0;
  /// Group g's arrays; outputs valid from its collection to its next submission.
  virtual const GroupArrays& group(int g) const = 0;
  /// New episodes in every env; waits.
  virtual void reset_all() = 0;
  /// Steps group g with the actions in group(g).actions (asynchronous for the server).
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
  InProcessStepper(const Scenario& sc, VecEnvConfig cfg, int groups);
  int num_envs() const override { return env_.num_envs(); }
  int num_groups() const override { return static_cast<int>(groups_.size()); }
  int obs_dim() const override { return env_.obs_dim(); }
  const nlohmann::json& spec() const override { return spec_; }
  bool served() const override { return false; }
  std::string describe() const override;
  const GroupArrays& group(int g) const override { return groups_[static_cast<std::size_t>(g)]; }
  void reset_all() override;
  void submit_step(int g) override;
  int collect() override;
  int pending() const override { return static_cast<int>(queue_end_ - queue_begin_); }
  VecEnv& env() { return env_; }

 private:
  VecEnv env_;
  nlohmann::json spec_;
  std::vector<StepBuffers> bufs_;
  std::vector<std::vector<float>> actions_;
  std::vector<GroupArrays> groups_;
  std::vector<int> queue_;  // ring of submitted groups
  std::size_t queue_begin_ = 0, queue_end_ = 0;
};

/// Attaches to a running navenv-server by name (only when built with navenv::protocol).
std::unique_ptr<EnvStepper> connect_server(const std::string& name, double connect_timeout_s);
/// True when this build can talk to a server.
bool have_protocol();

}  // namespace navenv::apps
