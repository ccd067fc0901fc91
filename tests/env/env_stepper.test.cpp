// InProcessStepper: the groups' arrays, the queue of submitted groups, and the same outputs as
// the vector env stepped directly.
#include <catch2/catch.hpp>

#include <cstring>
#include <string>
#include <vector>

#include "navenv/env/config.hpp"
#include "navenv/env/dataset.hpp"
#include "navenv/env/env_stepper.hpp"

using namespace navenv;

namespace {
const Scenario& scenario() {
  static const Scenario sc(load_dataset(std::string(NAVENV_SOURCE_DIR) + "/datasets/safety.json"),
                           EnvConfig{});
  return sc;
}
}  // namespace

TEST_CASE("groups must divide num_envs", "[env_stepper]") {
  CHECK_THROWS_WITH(InProcessStepper(scenario(), {6, Split::train, TaskOrder::random, 1}, 4),
                    Catch::Contains("groups (4) must divide num_envs (6)"));
  CHECK_THROWS(InProcessStepper(scenario(), {6, Split::train, TaskOrder::random, 1}, 0));
}

TEST_CASE("groups are collected in the order they were submitted", "[env_stepper]") {
  InProcessStepper s(scenario(), {6, Split::train, TaskOrder::random, 1}, 3);
  CHECK(s.num_envs() == 6);
  CHECK(s.num_groups() == 3);
  CHECK(s.group(2).first == 4);
  CHECK(s.group(2).count == 2);
  s.reset_all();
  s.submit_step(2);
  s.submit_step(0);
  CHECK(s.pending() == 2);
  CHECK(s.collect() == 2);
  CHECK(s.collect() == 0);
  CHECK(s.pending() == 0);
  CHECK_THROWS_AS(s.collect(), std::logic_error);
}

TEST_CASE("stepping through the stepper gives the vector env's bytes", "[env_stepper]") {
  const Scenario& sc = scenario();
  const VecEnvConfig cfg{4, Split::train, TaskOrder::random, 5};
  InProcessStepper s(sc, cfg, 2);
  VecEnv env(sc, cfg);
  StepBuffers a(2, sc.obs_dim()), b(2, sc.obs_dim());
  s.reset_all();
  env.reset(0, 2, a.view());
  env.reset(2, 2, b.view());
  for (int t = 0; t < 50; ++t)
    for (int g = 0; g < 2; ++g) {
      const GroupArrays& io = s.group(g);
      for (int k = 0; k < io.count * 2; ++k) io.actions[k] = (k % 2 ? 0.1f : 1.0f) * (g ? -1 : 1);
      s.submit_step(g);
      REQUIRE(s.collect() == g);
      StepBuffers& mine = g ? b : a;
      env.step(io.first, io.count, io.actions, mine.view());
      REQUIRE(std::memcmp(io.out.obs, mine.view().obs,
                          sizeof(float) * static_cast<std::size_t>(io.count * sc.obs_dim())) == 0);
      REQUIRE(std::memcmp(io.out.reward, mine.view().reward, sizeof(float) * 2) == 0);
    }
}
