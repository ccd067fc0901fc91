#pragma once
/// @file learner.hpp
/// PPO / Lagrangian PPO over a vector of envs, independent of how the envs are stepped
/// (in-process VecEnv or the shared-memory server). One iteration:
///
///   for t in [0, rollout_steps), for each env group [first, first + count):
///       act(first, count, obs, actions)        // sample, store; the caller steps the envs
///       record(first, count, reward, cost, terminated, truncated, final_obs)
///   bootstrap(first, count, obs)               // V of the observation after the last step
///   update(mean_episode_cost)                  // lambda, GAE, PPO epochs
///
/// Groups advance independently, so the caller can double-buffer (compute one group's actions
/// while the other is being stepped). Rollout storage is time-major, column t * num_envs + env.
/// act/record/bootstrap allocate nothing.
///
/// Data-parallel (set_collective with R ranks, each with its own envs): global_step() counts the
/// steps of all ranks; update() merges the normaliser statistics, standardises advantages over
/// the global minibatch, averages every gradient and the KL over the ranks, so all ranks take
/// the same steps. With the default SingleProcess collective it is the plain learner.

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <vector>

#include "navenv/agent/collective.hpp"
#include "navenv/agent/config.hpp"
#include "navenv/agent/lagrange.hpp"
#include "navenv/agent/mlp.hpp"
#include "navenv/agent/normalizer.hpp"
#include "navenv/agent/policy.hpp"
#include "navenv/util/rng.hpp"

namespace navenv::agent {

/// What one update did, X(type, name, meaning): the figures are means over the minibatches that
/// ran. UpdateStats and the bindings' dicts of it (navenv._agent, navenv._train) are made from
/// this table.
#define NAVENV_UPDATE_STATS(X)                                                \
  X(double, lambda, "multiplier used for this update")                        \
  X(double, learning_rate, "after annealing")                                 \
  X(double, pg_loss, "policy-gradient loss")                                  \
  X(double, v_loss, "value loss")                                             \
  X(double, c_loss, "cost-value loss")                                        \
  X(double, entropy, "policy entropy")                                        \
  X(double, approx_kl, "approximate KL")                                      \
  X(double, clipfrac, "fraction of ratios clipped")                           \
  X(double, explained_variance, "of the reward critic on the batch")          \
  X(double, first_ratio_min, "smallest ratio on the first minibatch (1)")     \
  X(double, first_ratio_max, "largest ratio on the first minibatch (1)")      \
  X(int, epochs, "epochs started (fewer than update_epochs after a KL stop)") \
  X(int, minibatches, "minibatches run")                                      \
  X(bool, kl_stop, "the KL stop ended the update")                            \
  X(double, seconds, "wall time of the update")                               \
  X(double, samples_per_second, "minibatches * minibatch_size / seconds")

/// What one update did: the fields of NAVENV_UPDATE_STATS.
struct UpdateStats {
#define NAVENV_X(type, name, meaning) type name = type();
  NAVENV_UPDATE_STATS(NAVENV_X)
#undef NAVENV_X
};

/// Thrown by Learner::update when the update left a non-finite loss, weight or multiplier. The
/// learner's state is then unusable: it must not be saved over a finite checkpoint.
struct NonFiniteError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class HelperThread;      // agent/src/helper_thread.hpp: the update's second thread
struct PolicyLossStats;  // losses.hpp

class Learner {
 public:
  /// obs_dim and the physical action bounds come from the env (spec section 6). Validates the
  /// config first, and refuses a rollout that would not fit the machine's memory, naming the
  /// memory it would need.
  Learner(AgentConfig cfg, int obs_dim, std::vector<float> act_low, std::vector<float> act_high);

  const AgentConfig& config() const { return cfg_; }
  int obs_dim() const { return policy.obs_dim(); }
  int act_dim() const { return policy.act_dim(); }

  /// Samples actions for envs [first, first + count) from their raw observations (count x
  /// obs_dim) and writes count x act_dim physical (clipped) actions. Updates the observation
  /// normaliser and stores the normalised observation, unclipped sample, log-prob and values.
  void act(int first, int count, const float* obs, float* actions);
  /// Stores the step's outcome for the same envs. final_obs (count x obs_dim, raw) is read only
  /// in rows that were truncated and not terminated, to bootstrap them.
  void record(int first, int count, const float* reward, const float* cost,
              const std::uint8_t* terminated, const std::uint8_t* truncated,
              const float* final_obs);
  /// After rollout_steps act/record pairs: values of the observation the rollout stopped at.
  void bootstrap(int first, int count, const float* obs);
  /// True when every env has rollout_steps records and a bootstrap.
  bool rollout_complete() const;
  /// Updates lambda from the iteration's mean episode cost (unchanged if no episode ended),
  /// computes GAE and runs the PPO epochs. Starts the next rollout. Throws NonFiniteError,
  /// naming the iteration, when a loss or a parameter came out non-finite. Data-parallel, the
  /// mean is over the episodes of all ranks (the same on every rank), so lambda stays equal.
  UpdateStats update(std::optional<double> mean_episode_cost);

  /// Trains as one of collective.size() ranks (kept by reference; call before the first act,
  /// or after a checkpoint was loaded). Reseeds the action noise for collective.rank().
  void set_collective(Collective& collective);
  Collective& collective() const { return *comm_; }
  /// FNV-1a of the learned state (parameters, Adam moments, normaliser statistics, multiplier):
  /// equal on all ranks while they agree.
  std::uint64_t state_checksum() const;

  /// Drops a partial rollout (after loading a checkpoint, or when the envs were reset).
  void restart_rollout();
  /// Env steps of the current, not yet trained rollout, of all ranks (counted in global_step()).
  std::int64_t pending_steps() const;

  std::int64_t global_step() const { return global_step_; }
  std::int64_t iteration() const { return iteration_; }
  /// Sets both counters (load_checkpoint does, then restart_rollout()).
  void set_counters(std::int64_t global_step, std::int64_t iteration);
  double lambda() const { return lagrange.lambda; }

  /// The current rollout as stored, time-major (row t * num_envs + env): read by the bindings
  /// and by the tests that check another learner against this one, step by step.
  struct RolloutView {
    std::span<const float> obs_normalized;     ///< rows x obs_dim, as the networks saw them
    std::span<const float> actions_unclipped;  ///< rows x act_dim, the samples before clipping
    std::span<const float> logprob;            ///< rows
    std::span<const float> values;             ///< rows + num_envs: the bootstrap values are last
    std::span<const float> cost_values;        ///< as values (zero unless the config uses the cost)
    std::span<const float> rewards;            ///< rows, after reward scaling
  };
  RolloutView rollout_view() const {
    return {obs_normalized_, act_unclipped_, logprob_, values_, cost_values_, rewards_};
  }

  // The learned state; public for checkpoints and tests.
  Policy policy;
  Mlp<float> critic, cost_critic;
  Adam<float> actor_opt, critic_opt, cost_opt;
  Lagrange lagrange;
  RewardScaler reward_scaler;

 private:
  void seed_rng();
  void values_of(Mlp<float>& net, const float* obs_n, int n, float* out);
  // The steps of update(), in the order it runs them.
  void merge_statistics();
  void compute_advantages();
  double annealed_learning_rate() const;
  void shuffle_rollout();
  void gather_minibatch(int mb);
  void gather_columns(int first, int count);
  void normalize_advantages(double lambda);
  PolicyLossStats train_minibatch(double lr);
  // A minibatch is trained in phases. The parallel ones run part 0 on this thread and part 1
  // on the helper (or both here, in order, with one update thread): the same bytes either way.
  enum class Phase { kForward, kBackward, kReduce, kNorm, kStep };
  void parallel(Phase p);
  void run_phase(Phase p, int part);
  static void phase_job(void* self) {
    auto* l = static_cast<Learner*>(self);
    l->run_phase(l->phase_, 1);
  }
  int active_nets() const { return cfg_.uses_cost() ? 3 : 2; }
  void start_next_rollout();
  void check_finite(const UpdateStats& st) const;

  std::int64_t global_step_ = 0, iteration_ = 0;
  Collective* comm_ = &single_process();
  // Data-parallel only: the merged statistics at the start of the rollout, and this rank's
  // samples since then (merged across ranks at the next update).
  RunningMeanStd obs_base_, obs_delta_, ret_base_, ret_delta_;
  AgentConfig cfg_;
  navenv::Rng
      rng_;  // reseeded from (seed, iteration) each iteration: checkpoints need no RNG state
  int rollout_steps_, num_envs_, act_dim_, obs_dim_;
  // Per env: records of this rollout, and whether its bootstrap came.
  std::vector<int> steps_recorded_, bootstrapped_;
  // Correlated exploration (noise_correlation > 0): each env's last standard-normal noise, and
  // whether its next one starts afresh (at a rollout's and an episode's first step).
  std::vector<float> noise_;
  std::vector<std::uint8_t> noise_fresh_;
  // Rollout storage (time-major columns): normalised observations, unclipped action samples,
  // their log-probs, the critics' values (and of the final observations of truncated steps).
  std::vector<float> obs_normalized_, act_unclipped_, logprob_, values_, cost_values_,
      final_values_, final_cost_values_;
  std::vector<float> rewards_, costs_, advantages_, returns_, cost_advantages_, cost_returns_;
  std::vector<std::uint8_t> terminated_, truncated_;
  // Scratch (sized once).
  std::vector<float> scratch_obs_, scratch_values_;
  std::vector<std::uint8_t> scratch_done_;
  std::vector<int> scratch_idx_;
  std::vector<std::int32_t> perm_;
  // One minibatch, gathered: its rollout columns, the old values the clipped value loss
  // compares with, and the losses' gradients with respect to the networks' outputs.
  std::vector<float> mb_obs_, mb_act_, mb_logprob_, mb_advantages_, mb_cost_advantages_,
      mb_returns_, mb_old_values_, mb_cost_returns_, mb_old_cost_values_, mb_grad_mean_,
      mb_grad_value_, mb_grad_cost_value_;
  double mb_learning_rate_ = 0, mb_value_loss_ = 0, mb_cost_loss_ = 0;
  int mb_index_ = 0;  // the minibatch gather_minibatch() took
  // Each network trains on the minibatch's two halves (columns [0, M/2) and [M/2, M)), each
  // with its workspace and gradient buffer (part 0's is the network's own grads()), summed in
  // a fixed order; the optimiser steps split the parameters in two fixed ranges.
  struct Halves {
    Mlp<float>::Workspace ws[2];
    std::vector<float> grads1;
    double norm_sq[2] = {0, 0};
    float grad_scale = 1;
  };
  Halves halves_[3];  // of the actor, the critic and the cost critic (LPPO only)
  Mlp<float>& net(int i) { return i == 0 ? policy.net : i == 1 ? critic : cost_critic; }
  Adam<float>& opt(int i) { return i == 0 ? actor_opt : i == 1 ? critic_opt : cost_opt; }
  // The networks' outputs on the minibatch.
  std::vector<float> mb_mean_, mb_value_, mb_cost_value_;
  Phase phase_ = Phase::kForward;

  // Owns the helper thread when update_threads is 2. The thread is not learned state: a copy
  // gets its own idle thread, an assignment keeps the target's.
  class HelperSlot {
   public:
    explicit HelperSlot(bool enabled);
    HelperSlot(const HelperSlot& o);
    HelperSlot& operator=(const HelperSlot&) { return *this; }
    ~HelperSlot();
    HelperThread* get() const { return thread_.get(); }

   private:
    std::unique_ptr<HelperThread> thread_;
  };
  HelperSlot helper_;

  friend struct LearnerTestAccess;  // tests/agent/mpi: writes the sampled actions of a rollout
};

}  // namespace navenv::agent
