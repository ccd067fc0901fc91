// Tests of agent/src/lagrange.cpp: lambda rises while the cost is above the limit and decays
// (to 0) while it is below, for both rules; "none" holds it at 0.
#include <catch2/catch.hpp>

#include "navenv/agent/lagrange.hpp"

using navenv::agent::AgentConfig;
using navenv::agent::Lagrange;
using navenv::agent::Lagrangian;

TEST_CASE("lambda rises above the cost limit and decays below it", "[lagrange]") {
  AgentConfig c;
  c.lagrangian = GENERATE(Lagrangian::gradient, Lagrangian::pid);
  c.cost_limit = 10.0;
  c.lambda_init = 0.0;
  Lagrange g(c);
  INFO("rule " << to_string(c.lagrangian));
  double prev = g.lambda;
  for (int i = 0; i < 50; ++i) {
    const double l = g.update(30.0);
    CHECK(l >= prev);
    prev = l;
  }
  CHECK(prev > 0.5);
  const double peak = prev;
  // (The gradient rule's Adam momentum keeps lambda rising for a few updates after the flip.)
  for (int i = 0; i < 400; ++i) {
    prev = g.update(2.0);
    CHECK(prev >= 0.0);
  }
  CHECK(prev < peak);
  CHECK(prev == 0.0);
}

TEST_CASE("gradient rule: Adam steps of lambda_lr toward the sign of J_c - d", "[lagrange]") {
  AgentConfig c;
  c.lagrangian = Lagrangian::gradient;
  c.cost_limit = 25.0;
  c.lambda_lr = 0.035;
  c.lambda_init = 0.001;
  Lagrange g(c);
  CHECK(g.update(40.0) == Approx(0.001 + 0.035).epsilon(1e-6));  // first Adam step: exactly lr
  CHECK(g.update(40.0) == Approx(0.001 + 0.070).epsilon(1e-6));
}

TEST_CASE("PID rule, first update by hand", "[lagrange]") {
  AgentConfig c;
  c.lagrangian = Lagrangian::pid;
  c.cost_limit = 10.0;
  c.pid_kp = 0.1;
  c.pid_ki = 0.01;
  c.pid_kd = 0.01;
  c.pid_delta_p_ema_alpha = 0.95;
  c.pid_delta_d_ema_alpha = 0.95;
  Lagrange g(c);
  // delta = 20; I = 0.2; delta_p = 0.05 * 20 = 1; cost_d = 0.05 * 30 = 1.5; D = 1.5 - 0
  CHECK(g.update(30.0) == Approx(0.1 * 1.0 + 0.2 + 0.01 * 1.5));
}

TEST_CASE("PPO: the multiplier is held at zero", "[lagrange]") {
  AgentConfig c;
  c.lagrangian = Lagrangian::none;
  c.lambda_init = 5.0;
  Lagrange g(c);
  CHECK(g.lambda == 0.0);
  CHECK(g.update(1e6) == 0.0);
}
