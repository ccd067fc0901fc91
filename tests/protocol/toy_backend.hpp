#pragma once
// A trivial env behind the protocol (tests only): obs row = (env_id, position, step), the
// action's first component moves the position, episodes end after `episode_len` steps or when
// the position leaves [-10, 10]. Enough to check that every field lands in the right row.

#include <atomic>
#include <cmath>
#include <functional>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include "navenv/protocol/server.hpp"

namespace toy {

inline constexpr int kObsDim = 3;
inline constexpr int kActionDim = 2;

class Backend : public navenv::protocol::Backend {
 public:
  explicit Backend(int num_envs, int episode_len = 5)
      : pos_(static_cast<std::size_t>(num_envs), 0.0f),
        steps_(static_cast<std::size_t>(num_envs), 0),
        episode_len_(episode_len) {}

  void reset(const navenv::GroupArrays& g) override {
    for (int i = 0; i < g.count; ++i) reset_row(g, i, g.first + i);
  }

  void reset_some(const navenv::GroupArrays& g, const std::uint8_t* ops,
                  const std::uint64_t* seeds) override {
    if (!partial_resets) {
      navenv::protocol::Backend::reset_some(g, ops, seeds);  // the default: refused
      return;
    }
    ++partial_resets_served;
    {
      std::lock_guard<std::mutex> lock(hook_mutex);
      if (on_reset_some) on_reset_some(g, ops, seeds);
    }
    for (int i = 0; i < g.count; ++i) {
      if (ops[i] == 0) continue;
      reset_row(g, i, g.first + i);
      if (ops[i] == 2) g.out.task_id[i] = g.out.next_task_id[i] = static_cast<int>(seeds[i]);
    }
  }

  void step(const navenv::GroupArrays& g) override {
    for (int i = 0; i < g.count * kActionDim; ++i)
      if (!std::isfinite(g.actions[i]))
        throw std::invalid_argument("env " + std::to_string(g.first + i / kActionDim) +
                                    ": non-finite action");
    for (int i = 0; i < g.count; ++i) {
      const int e = g.first + i;
      const auto u = static_cast<std::size_t>(e);
      pos_[u] += g.actions[i * kActionDim];
      ++steps_[u];
      const bool out = std::fabs(pos_[u]) > 10.0f;
      const bool timeout = steps_[u] >= episode_len_;
      g.out.reward[i] = g.actions[i * kActionDim];
      g.out.cost[i] = g.actions[i * kActionDim + 1];
      g.out.env_id[i] = e;
      g.out.task_id[i] = e;
      g.out.elapsed_step[i] = steps_[u];
      g.out.collision[i] = out;
      g.out.terminated[i] = out;
      g.out.truncated[i] = !out && timeout;
      g.out.outcome[i] = 0;
      write_obs(g.out.obs + i * kObsDim, e);
      if (out || timeout) {
        write_obs(g.out.final_obs + i * kObsDim, e);
        g.out.episode_length[i] = steps_[u];
        g.out.outcome[i] = out ? 2 : 3;
        start(e);
        write_obs(g.out.obs + i * kObsDim, e);
      }
      g.out.next_task_id[i] = e;
    }
    ++steps_served;
  }

  // The test thread reads and sets these while the server thread serves. The ring orders the
  // accesses, but through the segment's two mappings (client and server), which ThreadSanitizer
  // cannot follow: hence atomics and a mutex.
  std::atomic<int> steps_served{0};
  std::atomic<int> partial_resets_served{0};
  /// false: reset_some is the base class's (refused).
  std::atomic<bool> partial_resets{true};
  /// Guards on_reset_some and whatever it records.
  std::mutex hook_mutex;
  /// Called at the start of each reset_some with the server's copies of the inputs (tests:
  /// a client rewriting the segment's arrays meanwhile).
  std::function<void(const navenv::GroupArrays&, const std::uint8_t*, const std::uint64_t*)>
      on_reset_some;

 private:
  void reset_row(const navenv::GroupArrays& g, int i, int e) {
    start(e);
    write_obs(g.out.obs + i * kObsDim, e);
    g.out.env_id[i] = e;
    g.out.task_id[i] = e;
    g.out.next_task_id[i] = e;
    g.out.elapsed_step[i] = 0;
    g.out.reward[i] = 0;
    g.out.cost[i] = 0;
    g.out.terminated[i] = g.out.truncated[i] = 0;
    g.out.outcome[i] = 0;
  }
  void start(int e) {
    pos_[static_cast<std::size_t>(e)] = 0;
    steps_[static_cast<std::size_t>(e)] = 0;
  }
  void write_obs(float* row, int e) const {
    row[0] = static_cast<float>(e);
    row[1] = pos_[static_cast<std::size_t>(e)];
    row[2] = static_cast<float>(steps_[static_cast<std::size_t>(e)]);
  }
  std::vector<float> pos_;
  std::vector<int> steps_;
  int episode_len_;
};

}  // namespace toy
