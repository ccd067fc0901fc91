#pragma once
/// @file vector_env.hpp
/// N environments in one process: the unit the server serves. Steps all envs or a contiguous
/// group [first, first + count) and writes results into caller-owned arrays (struct of arrays),
/// so the server can point them straight at shared memory. Three autoreset modes, as
/// Gymnasium's vector envs have them (AutoresetMode).

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "navenv/env/env.hpp"
#include "navenv/env/step_fields.hpp"
#include "navenv/util/rng.hpp"

namespace navenv {

/// How each env picks its next task.
enum class TaskOrder : std::uint8_t {
  random = 0,   ///< training: uniform draws from the split with the env's own RNG
  ordered = 1,  ///< evaluation: env i runs tasks i, i+N, i+2N, ... (mod split size)
};

/// What happens to an env whose episode ended (Gymnasium's gymnasium.vector.AutoresetMode).
enum class AutoresetMode : std::uint8_t {
  /// The ending step starts the next episode at once: obs is its first observation, final_obs
  /// the ended episode's last (navenv-train's mode).
  same_step = 0,
  /// The ending step returns the last observation; the env's next step() starts the next
  /// episode instead of stepping (its action is ignored) and reports reward 0, no flags.
  next_step = 1,
  /// The env waits for reset() or reset_some(); a step() that includes it is refused.
  disabled = 2,
};
/// "same-step", "next-step", "disabled".
const char* autoreset_name(AutoresetMode m);
/// The inverse of autoreset_name; throws std::invalid_argument naming the accepted values.
AutoresetMode parse_autoreset(std::string_view name);

struct VecEnvConfig {
  int num_envs = 1;
  Split split = Split::train;
  TaskOrder order = TaskOrder::random;
  std::uint64_t seed = 0;
  AutoresetMode autoreset = AutoresetMode::same_step;
};

/// Throws std::invalid_argument "num_envs must be >= 1 and <= 65536 (got N)" unless num_envs is
/// in [1, kMaxEnvs] (navenv/env/config.hpp).
void check_num_envs(long long num_envs);

class VecEnv {
 public:
  /// Throws check_num_envs's error, or std::invalid_argument when the split is empty.
  VecEnv(const Scenario& sc, VecEnvConfig cfg);

  const Scenario& scenario() const { return sc_; }
  const VecEnvConfig& config() const { return cfg_; }
  int num_envs() const { return cfg_.num_envs; }
  int obs_dim() const { return sc_.obs_dim(); }
  static constexpr int action_dim = 2;

  /// Starts a new episode in envs [first, first+count): tasks as TaskOrder says. Writes obs,
  /// env_id, task_id, next_task_id, elapsed_step (0), min_clearance; flags and rewards 0.
  void reset(int first, int count, const StepOutputs& out);

  /// reset() of the envs first + i whose ops[i] (a ResetOp) is not keep; reseed uses seeds[i]
  /// (which may be null when no op is reseed). Rows of kept envs are not written. An op outside
  /// ResetOp refuses the whole call with std::invalid_argument naming the env, before any
  /// state changes.
  void reset_some(int first, int count, const std::uint8_t* ops, const std::uint64_t* seeds,
                  const StepOutputs& out);

  /// Steps envs [first, first+count) with `actions` (count x 2 raw physical actions).
  /// A non-finite action anywhere in the range refuses the whole call with
  /// std::invalid_argument naming the env id, before any state changes. Where an episode
  /// ends, config().autoreset says what follows.
  void step(int first, int count, const float* actions, const StepOutputs& out);

  /// The check step() makes first: throws std::invalid_argument naming the env when an action
  /// in the range is non-finite, an env has not been reset, or (autoreset disabled) an env's
  /// episode has ended. Callers that split one request over threads run it on the whole range
  /// so that no part steps before a refusal.
  void check_actions(int first, int count, const float* actions) const;

  /// Overwrites env i's RNG stream and episode so that its next reset starts task `task`
  /// (tools that replay one task). Takes effect at the next reset of env i.
  void set_next_task(int env, int task);

  /// Gives envs [first, first+count) the task streams and episode counts of a VecEnv built
  /// with seed `seed` (env i: stream (seed, i)) and drops any set_next_task; takes effect at
  /// their next reset, which then starts what a fresh VecEnv with that seed starts. config()
  /// keeps the construction seed. Throws std::invalid_argument on a range outside the vector.
  void reseed(int first, int count, std::uint64_t seed);

  /// Gives env `env` the task stream (seed, 0), the stream env 0 of a VecEnv built with seed
  /// `seed` has (so with TaskOrder::random env i seeded with s runs what a one-env VecEnv of
  /// seed s runs: Gymnasium's per-env seeds), restarts its ordered walk (task env, env + N, ...)
  /// and drops any set_next_task; takes effect at its next reset.
  void seed_env(int env, std::uint64_t seed);

  /// True while env `env`'s episode has ended and it waits for its reset (next_step: its next
  /// step; disabled: reset/reset_some). Never true in same_step mode.
  bool ended(int env) const { return ended_[env] != 0; }

  const EnvState& state(int env) const { return states_[env]; }
  /// Steps truncated because the state became non-finite (spec: counted, logged).
  std::int64_t nonfinite_count() const { return nonfinite_; }

 private:
  int draw_task(int env);
  void check_range(int first, int count, const char* what) const;
  void reset_one(int i, int e, const StepOutputs& out);

  const Scenario& sc_;
  VecEnvConfig cfg_;
  std::vector<EnvState> states_;
  std::vector<Rng> rngs_;
  std::vector<std::int64_t> episodes_;  // episodes started per env (ordered task choice)
  std::vector<int> forced_task_;        // -1 or the task of the next reset
  std::vector<std::uint8_t> ended_;     // episode over, reset pending (next_step, disabled)
  std::int64_t nonfinite_ = 0;
};

}  // namespace navenv
