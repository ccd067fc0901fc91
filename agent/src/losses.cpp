#include "navenv/agent/losses.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace navenv::agent {

namespace {
constexpr double kHalfLog2Pi = 0.91893853320467274178;  // 0.5 * log(2 pi)
constexpr int kMaxActions = kMaxPolicyLossActions;

// gaussian_log_prob with std = exp(log_std) given: the same operations, so the same bits.
template <class T>
T log_prob_with_std(const T* mean, const T* log_std, const T* std, const T* action, int A) {
  T s = T(0);
  for (int k = 0; k < A; ++k) {
    const T z = (action[k] - mean[k]) / std[k];
    s += T(-0.5) * z * z - log_std[k] - static_cast<T>(kHalfLog2Pi);
  }
  return s;
}
}  // namespace

template <class T>
T gaussian_log_prob(const T* mean, const T* log_std, const T* action, int A) {
  T s = T(0);
  for (int k = 0; k < A; ++k) {
    const T z = (action[k] - mean[k]) / std::exp(log_std[k]);
    s += T(-0.5) * z * z - log_std[k] - static_cast<T>(kHalfLog2Pi);
  }
  return s;
}

template <class T>
double gaussian_entropy(const T* log_std, int A) {
  double h = 0;
  for (int k = 0; k < A; ++k) h += static_cast<double>(log_std[k]) + 0.5 + kHalfLog2Pi;
  return h;
}

template <class T>
PolicyLossStats ppo_policy_loss(const T* mean, const T* log_std, const T* actions,
                                const T* old_logp, const T* adv, int A, int B, double clip_eps,
                                double ent_coef, T* dmean, T* dlog_std) {
  PolicyLossStats st;
  st.ratio_min = 1e300;
  st.ratio_max = -1e300;
  for (int k = 0; k < A; ++k) dlog_std[k] = T(0);
  // The exponentials of log-std once per minibatch, not per sample (the same values).
  if (A < 1 || A > kMaxActions)
    throw std::invalid_argument("ppo_policy_loss: action dimension " + std::to_string(A) +
                                " outside 1.." + std::to_string(kMaxActions));
  T std_t[kMaxActions];
  double std_d[kMaxActions];
  for (int k = 0; k < A; ++k) {
    std_t[k] = std::exp(log_std[k]);
    std_d[k] = std::exp(static_cast<double>(log_std[k]));
  }
  const double invB = 1.0 / B;
  double pg = 0, kl = 0, clipped = 0;
  for (int b = 0; b < B; ++b) {
    const T* mu = mean + static_cast<std::ptrdiff_t>(b) * A;
    const T* a = actions + static_cast<std::ptrdiff_t>(b) * A;
    T* dmu = dmean + static_cast<std::ptrdiff_t>(b) * A;
    const T logp = log_prob_with_std(mu, log_std, std_t, a, A);
    const double logratio = static_cast<double>(logp) - static_cast<double>(old_logp[b]);
    const double r = std::exp(logratio);
    const double ad = adv[b];
    const double rc = std::clamp(r, 1.0 - clip_eps, 1.0 + clip_eps);
    const double u = r * ad, c = rc * ad;
    pg -= std::min(u, c);
    kl += (r - 1.0) - logratio;
    if (std::abs(r - 1.0) > clip_eps) clipped += 1;
    st.ratio_min = std::min(st.ratio_min, r);
    st.ratio_max = std::max(st.ratio_max, r);
    // d(-min)/dlogp: -r * adv where the unclipped term is the minimum, else 0 (clip is flat).
    const double g = (u <= c) ? -r * ad * invB : 0.0;
    for (int k = 0; k < A; ++k) {
      const double sd = std_d[k];
      const double z = (static_cast<double>(a[k]) - static_cast<double>(mu[k])) / sd;
      dmu[k] = static_cast<T>(g * z / sd);
      dlog_std[k] = static_cast<T>(static_cast<double>(dlog_std[k]) + g * (z * z - 1.0));
    }
  }
  st.pg_loss = pg * invB;
  st.entropy = gaussian_entropy(log_std, A);
  st.loss = st.pg_loss - ent_coef * st.entropy;
  st.approx_kl = kl * invB;
  st.clipfrac = clipped * invB;
  for (int k = 0; k < A; ++k)
    dlog_std[k] = static_cast<T>(static_cast<double>(dlog_std[k]) - ent_coef);
  return st;
}

template <class T>
double value_loss(const T* v, const T* old_v, const T* ret, int B, bool clip, double clip_eps,
                  T* dv) {
  const double invB = 1.0 / B;
  double loss = 0;
  for (int b = 0; b < B; ++b) {
    const double e = static_cast<double>(v[b]) - static_cast<double>(ret[b]);
    double g = e;
    double l = e * e;
    if (clip) {
      const double d = static_cast<double>(v[b]) - static_cast<double>(old_v[b]);
      const double dc = std::clamp(d, -clip_eps, clip_eps);
      const double ec = static_cast<double>(old_v[b]) + dc - static_cast<double>(ret[b]);
      if (ec * ec > l) {
        l = ec * ec;
        g = (std::abs(d) < clip_eps) ? ec : 0.0;
      }
    }
    loss += 0.5 * l;
    dv[b] = static_cast<T>(g * invB);
  }
  return loss * invB;
}

template <class T>
void standardize(T* x, int B, bool scale) {
  double m = 0;
  for (int b = 0; b < B; ++b) m += static_cast<double>(x[b]);
  m /= B;
  double var = 0;
  for (int b = 0; b < B; ++b)
    var += (static_cast<double>(x[b]) - m) * (static_cast<double>(x[b]) - m);
  // Unbiased std, as torch's .std() in CleanRL.
  const double sd = B > 1 ? std::sqrt(var / (B - 1)) : 0.0;
  const double inv = scale ? 1.0 / (sd + 1e-8) : 1.0;
  for (int b = 0; b < B; ++b) x[b] = static_cast<T>((static_cast<double>(x[b]) - m) * inv);
}

template <class T>
void penalized_advantage(const T* adv_r, const T* adv_c, int B, double lambda, T* out) {
  const double inv = 1.0 / (1.0 + lambda);
  for (int b = 0; b < B; ++b)
    out[b] = static_cast<T>(
        (static_cast<double>(adv_r[b]) - lambda * static_cast<double>(adv_c[b])) * inv);
}

template <class T>
double explained_variance(const T* v, const T* ret, int B) {
  // The residual ret - v is taken in T, then accumulated in double.
  double mr = 0, mres = 0;
  for (int b = 0; b < B; ++b) {
    mr += ret[b];
    mres += ret[b] - v[b];
  }
  mr /= B;
  mres /= B;
  double vr = 0, vres = 0;
  for (int b = 0; b < B; ++b) {
    vr += (ret[b] - mr) * (ret[b] - mr);
    const double e = ret[b] - v[b] - mres;
    vres += e * e;
  }
  return vr > 0 ? 1.0 - vres / vr : 0.0;
}

#define NAVENV_INSTANTIATE(T)                                                                   \
  template T gaussian_log_prob<T>(const T*, const T*, const T*, int);                           \
  template double gaussian_entropy<T>(const T*, int);                                           \
  template PolicyLossStats ppo_policy_loss<T>(const T*, const T*, const T*, const T*, const T*, \
                                              int, int, double, double, T*, T*);                \
  template double value_loss<T>(const T*, const T*, const T*, int, bool, double, T*);           \
  template void standardize<T>(T*, int, bool);                                                  \
  template void penalized_advantage<T>(const T*, const T*, int, double, T*);
NAVENV_INSTANTIATE(float)
NAVENV_INSTANTIATE(double)
#undef NAVENV_INSTANTIATE
template double explained_variance<float>(const float*, const float*, int);
template double explained_variance<double>(const double*, const double*, int);

}  // namespace navenv::agent
