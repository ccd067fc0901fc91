#pragma once
/// @file config.hpp
/// The learner's configuration: one plain struct, a comment per field (CleanRL style). PPO is
/// this config with `lagrangian = none` (the multiplier held at zero); LPPO sets it to
/// gradient or pid (in JSON "none", "gradient", "pid"). Parsed from JSON at the edge; every key is
/// optional and unknown keys are errors, so a typo never silently falls back to a default.

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace navenv::agent {

/// Bounds of validate(): sizes past them can only be mistakes.
/// navenv::kMaxEnvs of env/config.hpp, which this library does not include (navenv-train
/// static_asserts that they agree).
inline constexpr int kMaxNumEnvs = 1 << 16;
inline constexpr int kMaxRolloutSteps = 1 << 20;
inline constexpr std::int64_t kMaxBatch = (std::int64_t{1} << 31) - 1;  ///< an int indexes it
inline constexpr int kMaxLayerWidth = 1 << 16;

/// The rule of the Lagrange multiplier (lagrange.hpp). A value outside the three is one that
/// agent_config_from_json read from an unknown name; validate() refuses it.
enum class Lagrangian : std::uint8_t {
  none,      ///< PPO: lambda held at 0
  gradient,  ///< gradient ascent with Adam (OmniSafe's PPO-Lag)
  pid,       ///< the PID Lagrangian (Stooke et al. 2020)
};
/// The rule's name in JSON: "none", "gradient" or "pid" ("unknown" for a value outside them).
const char* to_string(Lagrangian rule);

struct AgentConfig {
  // --- run ---
  std::uint64_t seed = 1;              ///< seeds the learner RNG and the envs
  std::int64_t total_steps = 8000000;  ///< env steps (all envs) to train for
  int num_envs = 64;                   ///< parallel envs
  int groups = 2;                      ///< env groups for double buffering (num_envs % groups == 0)
  int rollout_steps = 256;    ///< steps per env per rollout (batch = num_envs * rollout_steps)
  int checkpoint_every = 20;  ///< iterations between checkpoints (the last one is always saved)
  int update_threads =
      2;  ///< 2: each minibatch's two halves train on two threads (same bytes as 1)

  // --- networks ---
  std::vector<int> actor_hidden = {64, 64};   ///< tanh hidden layer sizes of the policy mean
  std::vector<int> critic_hidden = {64, 64};  ///< tanh hidden layer sizes of both critics
  double init_log_std = 0.0;                  ///< initial state-independent log std
  double log_std_max = 5.0;   ///< ceiling on the log std after each step: actions are clipped to
                              ///< [-1, 1], so the entropy bonus would grow the std without bound
  double log_std_min = -5.0;  ///< floor on the log std after each step (= log_std_max holds it):
                              ///< correlated noise makes exploring costly, and PPO shrinks it
  double noise_correlation = 0.0;  ///< rho of the AR(1) exploration noise per env and action:
                                   ///< e_t = rho e_(t-1) + sqrt(1 - rho^2) xi_t, each action
                                   ///< still N(mean, std), but a steering offset lasts about
                                   ///< 1 / (1 - rho) steps; 0: independent per step

  // --- PPO ---
  double learning_rate = 3e-4;  ///< Adam step size of actor and critics
  bool anneal_lr = true;        ///< linear decay of the learning rate to 0 over total_steps
  double gamma = 0.995;  ///< reward discount (0.99 stalls at ~60 % SR on safety: the long detours
                         ///< need the goal bonus)
  double gae_lambda = 0.95;    ///< GAE lambda (reward and cost)
  int num_minibatches = 32;    ///< minibatches per epoch
  int update_epochs = 10;      ///< passes over the batch
  double clip_coef = 0.2;      ///< surrogate clip epsilon
  bool clip_vloss = false;     ///< clip value updates to +-clip_coef around the old values
  double ent_coef = 0.01;      ///< entropy bonus weight
  double max_grad_norm = 0.5;  ///< global gradient-norm clip, per network (<= 0: off)
  double target_kl = 0.0;      ///< stop the epochs when approx KL exceeds it (<= 0: off)
  bool norm_adv = true;        ///< standardise reward advantages per minibatch
  bool norm_obs = true;        ///< running mean/std observation normalisation
  double obs_clip = 10.0;      ///< clip of the normalised observation
  bool norm_reward = true;     ///< divide rewards by the running std of the discounted return
  double reward_clip = 10.0;   ///< clip of the scaled reward

  // --- Lagrangian (LPPO) ---
  Lagrangian lagrangian = Lagrangian::none;  ///< the multiplier's rule (none: PPO)
  double cost_limit =
      20.0;  ///< target mean episode cost d (20: docs/notes/2026-12-safety-settings.md)
  double cost_gamma = 0.995;  ///< cost discount
  bool norm_cost_adv = true;  ///< standardise cost advantages per minibatch (else centre only)
  double lambda_init = 0.0;   ///< initial multiplier
  double lambda_lr = 0.035;   ///< gradient rule: Adam step size of the multiplier
  double lambda_max = 100.0;  ///< upper clamp of the multiplier (both rules)
  double pid_kp = 0.1;        ///< PID: proportional gain
  double pid_ki = 0.01;       ///< PID: integral gain
  double pid_kd = 0.01;       ///< PID: derivative gain
  int pid_d_delay = 10;       ///< PID: iterations between the costs the derivative compares
  double pid_delta_p_ema_alpha = 0.95;  ///< PID: EMA factor of the proportional error
  double pid_delta_d_ema_alpha = 0.95;  ///< PID: EMA factor of the cost fed to the derivative

  // Defined for any values (validate refuses the ones that do not fit an int).
  int batch_size() const {
    return static_cast<int>(static_cast<std::int64_t>(num_envs) * rollout_steps);
  }
  int minibatch_size() const { return num_minibatches > 0 ? batch_size() / num_minibatches : 0; }
  bool uses_cost() const { return lagrangian != Lagrangian::none; }
};

/// Parses a config. Throws std::runtime_error naming `source` and the field on a missing type,
/// an unknown key or an invalid value (e.g. "ppo.json: gamma: must be in (0, 1]").
AgentConfig agent_config_from_json(const nlohmann::json& j, const std::string& source);
/// Every field written (the resolved config of a run).
nlohmann::json to_json(const AgentConfig& c);
/// Checks ranges (with upper bounds on values that can only be mistakes, docs/agent.md),
/// divisibility and that num_envs * rollout_steps fits kMaxBatch; throws std::runtime_error
/// naming `source` and the field.
void validate(const AgentConfig& c, const std::string& source);

}  // namespace navenv::agent
