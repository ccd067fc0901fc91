// The adapter navenv-server serves: a group split over threads steps exactly as one thread
// does, and a refused step moves no env.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "navenv/env/config.hpp"
#include "navenv/env/dataset.hpp"
#include "navenv/env/scenario.hpp"
#include "navenv/env/vector_env.hpp"
#include "navenv/protocol/vec_env_backend.hpp"

namespace {

const std::string kDataset = std::string(NAVENV_SOURCE_DIR) + "/datasets/safety.json";
constexpr int kEnvs = 7;  // not a multiple of the threads: the parts differ in length

// One process's envs and the group of all of them over its own buffers.
struct Served {
  Served(const navenv::Scenario& sc, int threads)
      : env(sc, {kEnvs, navenv::Split::train, navenv::TaskOrder::random, 3}),
        buffers(kEnvs, sc.obs_dim()),
        actions(static_cast<std::size_t>(kEnvs) * navenv::VecEnv::action_dim, 0.0f),
        backend(env, threads, -1) {
    g.count = kEnvs;
    g.obs_dim = sc.obs_dim();
    g.action_dim = navenv::VecEnv::action_dim;
    g.actions = actions.data();
    g.out = buffers.view();
  }
  std::vector<float> obs() const { return buffers.obs; }

  navenv::VecEnv env;
  navenv::StepBuffers buffers;
  std::vector<float> actions;
  navenv::protocol::VecEnvBackend backend;
  navenv::GroupArrays g;
};

}  // namespace

TEST_CASE("a group split over threads steps as on one thread", "[vec_env_backend][threads]") {
  const navenv::Scenario sc(navenv::load_dataset(kDataset), navenv::EnvConfig{});
  Served one(sc, 1), three(sc, 3);
  one.backend.reset(one.g);
  three.backend.reset(three.g);
  REQUIRE(one.obs() == three.obs());
  for (int t = 0; t < 40; ++t) {
    for (std::size_t k = 0; k < one.actions.size(); ++k)
      one.actions[k] = three.actions[k] =
          static_cast<float>(std::sin(0.3 * t + 0.7 * static_cast<double>(k)));
    one.backend.step(one.g);
    three.backend.step(three.g);
    REQUIRE(one.obs() == three.obs());
    REQUIRE(std::memcmp(one.buffers.reward.data(), three.buffers.reward.data(),
                        sizeof(float) * kEnvs) == 0);
  }
}

TEST_CASE("a refused step of a split group moves no env", "[vec_env_backend][threads]") {
  const navenv::Scenario sc(navenv::load_dataset(kDataset), navenv::EnvConfig{});
  Served s(sc, 3);
  s.backend.reset(s.g);
  const std::vector<float> before = s.obs();
  s.actions.back() = std::numeric_limits<float>::quiet_NaN();  // the last part's last env
  CHECK_THROWS_AS(s.backend.step(s.g), std::invalid_argument);
  CHECK(s.obs() == before);
}
