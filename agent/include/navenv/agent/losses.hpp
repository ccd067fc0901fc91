#pragma once
/// @file losses.hpp
/// The PPO losses as small pure functions over raw arrays, each returning its value and writing
/// its gradient (checked against finite differences in tests/agent/losses.test.cpp), and the
/// update's pure diagnostics (explained variance).
/// Batches are column-major: sample b's action is actions[b * A .. b * A + A).

namespace navenv::agent {

/// log N(action; mean, diag(exp(log_std))^2), one sample of dimension A.
template <class T>
T gaussian_log_prob(const T* mean, const T* log_std, const T* action, int A);
/// Entropy of the diagonal Gaussian: sum_k (log_std_k + 0.5 * log(2 pi e)).
template <class T>
double gaussian_entropy(const T* log_std, int A);

/// The largest action dimension ppo_policy_loss takes (the learner's is 2).
inline constexpr int kMaxPolicyLossActions = 16;

struct PolicyLossStats {
  double loss = 0;     ///< pg_loss - ent_coef * entropy
  double pg_loss = 0;  ///< -mean_b min(r_b A_b, clip(r_b) A_b)
  double entropy = 0;
  double approx_kl = 0;  ///< mean((r - 1) - log r) (Schulman's k3 estimator)
  double clipfrac = 0;   ///< fraction with |r - 1| > clip
  double ratio_min = 0, ratio_max = 0;
};

/// Clipped surrogate with entropy bonus over B samples of action dimension A:
///   L = -1/B sum_b min(r_b adv_b, clip(r_b, 1 - eps, 1 + eps) adv_b) - ent_coef * H,
///   r_b = exp(log pi(a_b) - old_logp_b).
/// Writes dL/dmean (A x B) to dmean and dL/dlog_std (A) to dlog_std. A is at most
/// kMaxPolicyLossActions (std::invalid_argument otherwise).
template <class T>
PolicyLossStats ppo_policy_loss(const T* mean, const T* log_std, const T* actions,
                                const T* old_logp, const T* adv, int A, int B, double clip_eps,
                                double ent_coef, T* dmean, T* dlog_std);

/// Value loss 0.5/B sum_b (v_b - ret_b)^2; with clipping (CleanRL's clip_vloss) the larger of
/// that and (old_b + clip(v_b - old_b, +-eps) - ret_b)^2. Writes dL/dv (B) to dv.
template <class T>
double value_loss(const T* v, const T* old_v, const T* ret, int B, bool clip, double clip_eps,
                  T* dv);

/// x <- (x - mean) / (std + 1e-8), or only x - mean when scale is false.
template <class T>
void standardize(T* x, int B, bool scale);

/// The Lagrangian's penalised advantage (adv_r - lambda * adv_c) / (1 + lambda).
template <class T>
void penalized_advantage(const T* adv_r, const T* adv_c, int B, double lambda, T* out);

/// How much of the returns' variance the values explain: 1 - Var(ret - v) / Var(ret) over B
/// samples (population variances, as CleanRL's explained_var); 0 when Var(ret) is 0.
template <class T>
double explained_variance(const T* v, const T* ret, int B);

}  // namespace navenv::agent
