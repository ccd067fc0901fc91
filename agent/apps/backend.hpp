#pragma once
// How the learner apps step envs: in this process (navenv::VecEnv, sequential) or in a
// navenv-server over shared memory (group double buffering). Both expose the same per-group
// views: the learner writes actions, submits a group, collects any finished group and reads
// its outputs in place.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "navenv/env/scenario.hpp"
#include "navenv/env/vector_env.hpp"

namespace navenv::apps {

/// One group's arrays (rows = envs first .. first + count - 1).
struct GroupIo {
  int first = 0, count = 0;
  float* actions = nullptr;
  const float *obs = nullptr, *final_obs = nullptr, *reward = nullptr, *cost = nullptr;
  const std::uint8_t *terminated = nullptr, *truncated = nullptr, *outcome = nullptr;
  const float *episode_return = nullptr, *episode_cost = nullptr, *episode_min_clearance = nullptr;
  const std::int32_t *episode_length = nullptr, *task_id = nullptr;
};

class Backend {
 public:
  virtual ~Backend() = default;
  virtual int num_envs() const = 0;
  virtual int num_groups() const = 0;
  virtual int obs_dim() const = 0;
  virtual std::vector<float> action_low() const = 0;
  virtual std::vector<float> action_high() const = 0;
  virtual std::string describe() const = 0;
  /// The server's env spec (split, order, dataset hash, env_config, ...); null in-process.
  virtual const nlohmann::json* server_spec() const { return nullptr; }
  /// Group g's arrays; outputs valid from its collection to its next submission.
  virtual const GroupIo& group(int g) const = 0;
  /// New episodes in every env; waits.
  virtual void reset_all() = 0;
  /// Steps group g with the actions in group(g).actions (asynchronous for the server).
  virtual void submit_step(int g) = 0;
  /// Waits for a submitted group to finish and returns it.
  virtual int collect() = 0;
  /// Groups submitted and not yet collected.
  virtual int pending() const = 0;
};

/// The envs in this process: submit_step only queues; collect steps the oldest queued group.
class InProcessBackend final : public Backend {
 public:
  InProcessBackend(const Scenario& sc, VecEnvConfig cfg, int groups);
  int num_envs() const override { return env_.num_envs(); }
  int num_groups() const override { return static_cast<int>(io_.size()); }
  int obs_dim() const override { return env_.obs_dim(); }
  std::vector<float> action_low() const override;
  std::vector<float> action_high() const override;
  std::string describe() const override;
  const GroupIo& group(int g) const override { return io_[static_cast<std::size_t>(g)]; }
  void reset_all() override;
  void submit_step(int g) override;
  int collect() override;
  int pending() const override { return static_cast<int>(queue_end_ - queue_begin_); }
  VecEnv& env() { return env_; }

 private:
  const Scenario& sc_;
  VecEnv env_;
  std::vector<StepBuffers> bufs_;
  std::vector<std::vector<float>> actions_;
  std::vector<GroupIo> io_;
  std::vector<int> queue_;  // ring of submitted groups
  std::size_t queue_begin_ = 0, queue_end_ = 0;
};

/// Attaches to a running navenv-server by name (only when built with navenv::protocol).
std::unique_ptr<Backend> connect_server(const std::string& name, double connect_timeout_s);
/// True when this build can talk to a server.
bool have_protocol();

}  // namespace navenv::apps
