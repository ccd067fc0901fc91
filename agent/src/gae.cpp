#include "navenv/agent/gae.hpp"

namespace navenv::agent {

void compute_gae(int T, int n, const float* rewards, const float* values, const float* final_values,
                 const std::uint8_t* terminated, const std::uint8_t* truncated, double gamma,
                 double lambda, float* advantages, float* returns) {
  for (int i = 0; i < n; ++i) {
    double next_adv = 0.0;
    for (int t = T - 1; t >= 0; --t) {
      const std::ptrdiff_t k = static_cast<std::ptrdiff_t>(t) * n + i;
      const bool term = terminated[k] != 0, trunc = truncated[k] != 0;
      double next_value;
      if (term)
        next_value = 0.0;
      else if (trunc)
        next_value = final_values[k];
      else
        next_value = values[k + n];
      const double delta = rewards[k] + gamma * next_value - values[k];
      const double carry = (term || trunc) ? 0.0 : gamma * lambda * next_adv;
      const double adv = delta + carry;
      advantages[k] = static_cast<float>(adv);
      returns[k] = static_cast<float>(adv + values[k]);
      next_adv = adv;
    }
  }
}

}  // namespace navenv::agent
