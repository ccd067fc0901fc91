// Tests of agent/src/checkpoint.cpp's policy file from parts (the PyTorch learner's export):
// the same JSON as policy_to_json(Learner), and what it refuses.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <string>

#include "navenv/agent/checkpoint.hpp"
#include "navenv/agent/learner.hpp"
#include "synthetic.hpp"

using namespace navenv::agent;

TEST_CASE("a policy file from a Policy equals the learner's own", "[checkpoint]") {
  const auto c = synthetic_config();
  Learner l(c, SyntheticEnv::obs_dim, {-2.0f}, {2.0f});
  SyntheticEnv env(c.num_envs, 5);
  iterate(l, env);
  iterate(l, env);
  const nlohmann::json meta = {{"dataset", "d.json"}, {"env_config", {{"x", 1}}}};
  const auto want = policy_to_json(l, meta);
  const auto got = policy_to_json(l.policy, l.config(), l.global_step(), l.iteration(), meta);
  CHECK(got.dump() == want.dump());
}

TEST_CASE("a policy file from parts refuses what load_policy would refuse", "[checkpoint]") {
  const auto c = synthetic_config();
  Policy p(SyntheticEnv::obs_dim, {-2.0f}, {2.0f}, c.actor_hidden, 0.0, true, 10.0, 1);
  CHECK_NOTHROW(policy_to_json(p, c, 0, 0));
  SECTION("a NaN weight") {
    p.net.params()[3] = std::numeric_limits<float>::quiet_NaN();
    CHECK_THROWS_WITH(policy_to_json(p, c, 0, 0), Catch::Contains("actor parameter 3"));
  }
  SECTION("a negative variance") {
    p.norm.rms.var[0] = -1;
    CHECK_THROWS_WITH(policy_to_json(p, c, 0, 0), Catch::Contains("obs normaliser"));
  }
  SECTION("hidden layers other than the config's") {
    auto c2 = c;
    c2.actor_hidden = {7};
    CHECK_THROWS_WITH(policy_to_json(p, c2, 0, 0), Catch::Contains("actor_hidden"));
  }
  SECTION("an invalid config") {
    auto c2 = c;
    c2.gamma = 2;
    CHECK_THROWS_WITH(policy_to_json(p, c2, 0, 0), Catch::Contains("gamma"));
  }
}
