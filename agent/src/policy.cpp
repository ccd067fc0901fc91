#include "navenv/agent/policy.hpp"

#include <algorithm>
#include <stdexcept>

namespace navenv::agent {

namespace {
std::vector<int> layer_sizes(int in, const std::vector<int>& hidden, int out) {
  std::vector<int> s{in};
  s.insert(s.end(), hidden.begin(), hidden.end());
  s.push_back(out);
  return s;
}
}  // namespace

Policy::Policy(int obs_dim, std::vector<float> lo, std::vector<float> hi,
               const std::vector<int>& hid, double init_log_std, bool norm_obs, double obs_clip,
               int max_batch)
    : net(layer_sizes(obs_dim, hid, static_cast<int>(lo.size())), max_batch,
          static_cast<int>(lo.size())),
      norm(obs_dim, norm_obs, obs_clip),
      low(std::move(lo)),
      high(std::move(hi)),
      hidden(hid),
      scratch_(static_cast<std::size_t>(max_batch) * static_cast<std::size_t>(obs_dim)) {
  if (low.empty() || low.size() != high.size())
    throw std::invalid_argument("Policy: action bounds of different sizes");
  for (std::size_t k = 0; k < low.size(); ++k)
    if (!(low[k] < high[k])) throw std::invalid_argument("Policy: action bound low >= high");
  for (float& ls : net.extra()) ls = static_cast<float>(init_log_std);
}

void Policy::act_mean(const float* obs, int n, float* actions) {
  norm.normalize(obs, n, scratch_.data());
  const auto mean = net.forward(scratch_.data(), n);
  to_env(mean.data(), n, actions);
}

void Policy::to_env(const float* u, int n, float* actions) const {
  const int A = act_dim();
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < A; ++k) {
      const std::ptrdiff_t idx = static_cast<std::ptrdiff_t>(i) * A + k;
      const float c = std::clamp(u[idx], -1.0f, 1.0f);
      const auto ku = static_cast<std::size_t>(k);
      actions[idx] = low[ku] + 0.5f * (c + 1.0f) * (high[ku] - low[ku]);
    }
}

}  // namespace navenv::agent
