#include "navenv/agent/normalizer.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace navenv::agent {

RunningMeanStd::RunningMeanStd(int d)
    : dim(d),
      mean(static_cast<std::size_t>(d), 0.0),
      var(static_cast<std::size_t>(d), 1.0),
      scratch_mean(static_cast<std::size_t>(d), 0.0),
      scratch_m2(static_cast<std::size_t>(d), 0.0) {}

namespace {
// Chan's merge of (count, mean, var) with a batch of n samples of moments (bmean, bm2).
void merge(RunningMeanStd& r, std::size_t k, double n, double bmean, double bm2) {
  const double tot = r.count + n;
  const double delta = bmean - r.mean[k];
  const double m2 = r.var[k] * r.count + bm2 + delta * delta * r.count * n / tot;
  r.mean[k] += delta * n / tot;
  r.var[k] = m2 / tot;
}
}  // namespace

void RunningMeanStd::update(const float* x, int n, int stride) {
  if (n <= 0) return;
  const auto d = static_cast<std::size_t>(dim);
  std::fill(scratch_mean.begin(), scratch_mean.end(), 0.0);
  std::fill(scratch_m2.begin(), scratch_m2.end(), 0.0);
  for (int i = 0; i < n; ++i) {  // Welford over the batch
    const float* row = x + static_cast<std::ptrdiff_t>(i) * stride;
    const double inv = 1.0 / (i + 1);
    for (std::size_t k = 0; k < d; ++k) {
      const double v = row[k];
      const double delta = v - scratch_mean[k];
      scratch_mean[k] += delta * inv;
      scratch_m2[k] += delta * (v - scratch_mean[k]);
    }
  }
  for (std::size_t k = 0; k < d; ++k) merge(*this, k, n, scratch_mean[k], scratch_m2[k]);
  count += n;
}

void RunningMeanStd::update_scalars(const double* x, int n) {
  assert(dim == 1);
  if (n <= 0) return;
  double m = 0, m2 = 0;
  for (int i = 0; i < n; ++i) {
    const double delta = x[i] - m;
    m += delta / (i + 1);
    m2 += delta * (x[i] - m);
  }
  merge(*this, 0, n, m, m2);
  count += n;
}

void RunningMeanStd::merge_moments(double n, const double* m, const double* v) {
  if (n <= 0) return;
  for (std::size_t k = 0; k < static_cast<std::size_t>(dim); ++k)
    merge(*this, k, n, m[k], v[k] * n);
  count += n;
}

void RunningMeanStd::clear() {
  count = 0;
  std::fill(mean.begin(), mean.end(), 0.0);
  std::fill(var.begin(), var.end(), 0.0);
}

ObsNormalizer::ObsNormalizer(int dim, bool en, double c) : enabled(en), clip(c), rms(dim) {}

void ObsNormalizer::update(const float* obs, int n) {
  if (enabled) rms.update(obs, n, rms.dim);
}

template <class T>
void ObsNormalizer::normalize(const float* obs, int n, T* out) const {
  const int d = rms.dim;
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < d; ++k) {
      const std::ptrdiff_t idx = static_cast<std::ptrdiff_t>(i) * d + k;
      if (!enabled) {
        out[idx] = static_cast<T>(obs[idx]);
        continue;
      }
      const auto ku = static_cast<std::size_t>(k);
      const double z = (obs[idx] - rms.mean[ku]) / std::sqrt(rms.var[ku] + 1e-8);
      out[idx] = static_cast<T>(std::clamp(z, -clip, clip));
    }
}
template void ObsNormalizer::normalize<float>(const float*, int, float*) const;
template void ObsNormalizer::normalize<double>(const float*, int, double*) const;

RewardScaler::RewardScaler(int num_envs, bool en, double g, double c)
    : enabled(en), gamma(g), clip(c), returns(static_cast<std::size_t>(num_envs), 0.0) {}

void RewardScaler::scale(int first, int n, const float* reward, const std::uint8_t* done,
                         float* out, RunningMeanStd* delta) {
  if (!enabled) {
    std::copy(reward, reward + n, out);
    return;
  }
  double* g = returns.data() + first;
  for (int i = 0; i < n; ++i) g[i] = g[i] * gamma + reward[i];
  rms.update_scalars(g, n);
  if (delta) delta->update_scalars(g, n);
  const double inv = 1.0 / std::sqrt(rms.var[0] + 1e-8);
  for (int i = 0; i < n; ++i) {
    out[i] = static_cast<float>(std::clamp(reward[i] * inv, -clip, clip));
    if (done[i]) g[i] = 0.0;
  }
}

}  // namespace navenv::agent
