#include "navenv/agent/lagrange.hpp"

#include <algorithm>
#include <cmath>

namespace navenv::agent {

Lagrange::Lagrange(const AgentConfig& c)
    : rule(c.lagrangian == Rule::gradient || c.lagrangian == Rule::pid ? c.lagrangian : Rule::none),
      limit(c.cost_limit),
      lambda_max(c.lambda_max),
      lr(c.lambda_lr),
      kp(c.pid_kp),
      ki(c.pid_ki),
      kd(c.pid_kd),
      alpha_p(c.pid_delta_p_ema_alpha),
      alpha_d(c.pid_delta_d_ema_alpha),
      d_delay(c.pid_d_delay),
      cost_ds(1, 0.0),
      lambda(rule == Rule::none ? 0.0 : c.lambda_init) {}

double Lagrange::update(double jc) {
  switch (rule) {
    case Rule::none: lambda = 0.0; break;
    case Rule::gradient: {
      // loss = -lambda * (J_c - d): its gradient is -(J_c - d); one Adam step (torch defaults).
      const double g = -(jc - limit);
      constexpr double b1 = 0.9, b2 = 0.999, eps = 1e-8;
      ++adam_t;
      adam_m = b1 * adam_m + (1 - b1) * g;
      adam_v = b2 * adam_v + (1 - b2) * g * g;
      const double mhat = adam_m / (1 - std::pow(b1, static_cast<double>(adam_t)));
      const double vhat = adam_v / (1 - std::pow(b2, static_cast<double>(adam_t)));
      lambda -= lr * mhat / (std::sqrt(vhat) + eps);
      lambda = std::clamp(lambda, 0.0, lambda_max);
      break;
    }
    case Rule::pid: {
      const double delta = jc - limit;
      pid_i = std::max(0.0, pid_i + delta * ki);
      delta_p = alpha_p * delta_p + (1 - alpha_p) * delta;
      cost_d = alpha_d * cost_d + (1 - alpha_d) * jc;
      const double pid_d = std::max(0.0, cost_d - cost_ds.front());
      lambda = std::clamp(kp * delta_p + pid_i + kd * pid_d, 0.0, lambda_max);
      cost_ds.push_back(cost_d);
      if (static_cast<int>(cost_ds.size()) > d_delay) cost_ds.erase(cost_ds.begin());
      break;
    }
  }
  return lambda;
}

}  // namespace navenv::agent
