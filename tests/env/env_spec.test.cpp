// How the env describes itself: obs_bounds (every observation of long rollouts lies within
// them), env_spec_json and vec_env_spec_json.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "navenv/env/dataset.hpp"
#include "navenv/env/env_spec.hpp"
#include "navenv/env/vector_env.hpp"
#include "navenv/util/rng.hpp"
#include "scenes.hpp"

using namespace navenv;

namespace {

std::string dataset_path(const std::string& name) {
  return std::string(NAVENV_SOURCE_DIR) + "/datasets/" + name + ".json";
}

// Random actions beyond the action box (up to twice each bound), held for a random number of
// steps, so that speed and steering saturate both ways and the car drives far.
struct Actor {
  Rng rng;
  std::vector<float> held;
  std::vector<int> left;
  double a_max, om_max;
  Actor(int n, const VehicleConfig& v, std::uint64_t seed)
      : rng(seed),
        held(static_cast<std::size_t>(n) * 2),
        left(static_cast<std::size_t>(n), 0),
        a_max(v.a_max),
        om_max(v.omega_max) {}
  void fill(std::vector<float>& acts) {
    for (std::size_t e = 0; e < left.size(); ++e) {
      if (left[e]-- <= 0) {
        left[e] = static_cast<int>(rng.below(60));
        const bool extreme = rng.below(2) == 0;
        held[2 * e] = static_cast<float>(extreme ? (rng.below(4) ? 2 : -2) * a_max
                                                 : rng.uniform(-2 * a_max, 2 * a_max));
        held[2 * e + 1] = static_cast<float>(extreme ? (rng.below(2) ? 2 : -2) * om_max
                                                     : rng.uniform(-2 * om_max, 2 * om_max));
      }
      // Jitter around the held action now and then.
      const bool jitter = rng.below(4) == 0;
      acts[2 * e] = jitter ? static_cast<float>(rng.uniform(-2 * a_max, 2 * a_max)) : held[2 * e];
      acts[2 * e + 1] = held[2 * e + 1];
    }
  }
};

}  // namespace

TEST_CASE("obs_bounds hold every observation of long random rollouts") {
  const std::string name = GENERATE("safety", "polamp12");
  const int frame_stack = GENERATE(1, 4);
  const Split split = GENERATE(Split::train, Split::val);
  CAPTURE(name, frame_stack, split_name(split));
  EnvConfig cfg;
  cfg.episode.frame_stack = frame_stack;
  const Scenario sc(load_dataset(dataset_path(name), cfg.vehicle), cfg);
  const ObsBounds ob = obs_bounds(sc);
  const int d = sc.obs_dim(), fd = sc.frame_dim(), rays = cfg.lidar.n_rays;
  REQUIRE(ob.low.size() == static_cast<std::size_t>(d));
  REQUIRE(ob.high.size() == static_cast<std::size_t>(d));
  for (int k = 0; k < d; ++k) {
    CAPTURE(k);
    CHECK(std::isfinite(ob.low[k]));
    CHECK(std::isfinite(ob.high[k]));
    CHECK(ob.low[k] <= ob.high[k]);
    CHECK(ob.low[k] == ob.low[k % fd]);  // the same bounds for every stacked frame
    CHECK(ob.high[k] == ob.high[k % fd]);
  }
  for (int r = 0; r < rays; ++r) {
    CHECK(ob.low[r] == 0.0f);
    CHECK(ob.high[r] == static_cast<float>(cfg.lidar.range_max));
  }
  const VehicleConfig& v = cfg.vehicle;
  CHECK(ob.low[rays + 2] == static_cast<float>(-kPi));  // dtheta
  CHECK(ob.high[rays + 2] == static_cast<float>(kPi));
  CHECK(ob.low[rays + 6] <= static_cast<float>(v.v_min));  // v: at least the vehicle's range
  CHECK(ob.high[rays + 6] >= static_cast<float>(v.v_max));
  CHECK(ob.high[rays + 7] >= static_cast<float>(v.gamma_max));
  CHECK(ob.low[rays + 8] == static_cast<float>(-v.a_max));  // a_prev: the clipped action
  CHECK(ob.high[rays + 9] == static_cast<float>(v.omega_max));

  const int n = 48, steps = 2000;
  VecEnv env(sc, {n, split, TaskOrder::random, 3});
  StepBuffers b(n, d);
  std::vector<float> lo(static_cast<std::size_t>(fd), std::numeric_limits<float>::infinity());
  std::vector<float> hi(static_cast<std::size_t>(fd), -std::numeric_limits<float>::infinity());
  int outside = 0;
  std::string first_outside;
  auto check_row = [&](const float* row, const char* what) {
    for (int k = 0; k < d; ++k) {
      const float x = row[k];
      if (!(x >= ob.low[k] && x <= ob.high[k])) {
        if (outside++ == 0)
          first_outside = std::string(what) + " value " + std::to_string(k) + " = " +
                          std::to_string(x) + " outside [" + std::to_string(ob.low[k]) + ", " +
                          std::to_string(ob.high[k]) + "]";
      }
      lo[k % fd] = std::min(lo[k % fd], x);
      hi[k % fd] = std::max(hi[k % fd], x);
    }
  };
  env.reset(0, n, b.view());
  for (int e = 0; e < n; ++e) check_row(&b.obs[static_cast<std::size_t>(e) * d], "reset obs");
  Actor actor(n, v, 17);
  std::vector<float> acts(static_cast<std::size_t>(n) * 2);
  int ends = 0;
  for (int t = 0; t < steps; ++t) {
    actor.fill(acts);
    env.step(0, n, acts.data(), b.view());
    for (int e = 0; e < n; ++e) {
      check_row(&b.obs[static_cast<std::size_t>(e) * d], "obs");
      if (b.terminated[e] || b.truncated[e]) {
        ++ends;
        check_row(&b.final_obs[static_cast<std::size_t>(e) * d], "final_obs");
      }
    }
  }
  CAPTURE(first_outside);
  CHECK(outside == 0);
  CHECK(ends > n);
  // The rollouts reached the limits the bounds come from: full speed, full lock both ways,
  // the clipped actions.
  CHECK(hi[rays + 6] == static_cast<float>(v.v_max));
  CHECK(lo[rays + 7] == static_cast<float>(-v.gamma_max));
  CHECK(hi[rays + 7] == static_cast<float>(v.gamma_max));
  CHECK(lo[rays + 8] == static_cast<float>(-v.a_max));
  CHECK(hi[rays + 9] == static_cast<float>(v.omega_max));
  // Some ray came within a few centimetres of the car's outline (1 m beside the centre).
  CHECK(*std::min_element(lo.begin(), lo.begin() + rays) < 1.1f);
}

TEST_CASE("env_spec_json publishes the bounds; vec_env_spec_json adds the vector's settings") {
  EnvConfig cfg;
  cfg.episode.frame_stack = 2;
  const std::string path = dataset_path("safety");
  const Scenario sc(load_dataset(path, cfg.vehicle), cfg);
  const nlohmann::json spec = env_spec_json(sc);
  const ObsBounds ob = obs_bounds(sc);
  CHECK(spec.at("env_spec_version") == kEnvSpecVersion);
  CHECK(kEnvSpecVersion == 2);
  CHECK_FALSE(spec.contains("autoreset"));  // a property of the vector, not of the env
  REQUIRE(spec.at("obs_low").size() == static_cast<std::size_t>(sc.obs_dim()));
  REQUIRE(spec.at("obs_high").size() == static_cast<std::size_t>(sc.obs_dim()));
  REQUIRE(spec.at("obs_fields").size() == static_cast<std::size_t>(sc.obs_dim()));
  for (int k = 0; k < sc.obs_dim(); ++k) {
    CHECK(spec.at("obs_low")[static_cast<std::size_t>(k)].get<float>() == ob.low[k]);
    CHECK(spec.at("obs_high")[static_cast<std::size_t>(k)].get<float>() == ob.high[k]);
  }
  CHECK(spec.at("obs_fields")[0] == "frame0.range_0");

  for (auto mode : {AutoresetMode::same_step, AutoresetMode::next_step, AutoresetMode::disabled}) {
    const VecEnv env(sc, {6, Split::val, TaskOrder::ordered, 12, mode});
    const nlohmann::json j = vec_env_spec_json(env, path);
    CAPTURE(j.dump());
    CHECK(j.at("autoreset") == autoreset_name(mode));
    CHECK(j.at("num_envs") == 6);
    CHECK(j.at("obs_dim") == sc.obs_dim());
    CHECK(j.at("action_dim") == 2);
    CHECK(j.at("split") == "val");
    CHECK(j.at("order") == "ordered");
    CHECK(j.at("seed") == 12);
    const auto& ds = j.at("dataset");
    CHECK(ds.at("name") == "safety");
    CHECK(ds.at("version") == sc.dataset().version);
    CHECK(ds.at("hash") == dataset_hash(sc.dataset()));
    CHECK(ds.at("path") == path);
    CHECK(ds.at("num_tasks") == sc.dataset().tasks(Split::val).size());
    // Everything env_spec_json says, unchanged.
    for (const auto& [key, value] : spec.items()) CHECK(j.at(key) == value);
  }
  const VecEnv train(sc, {2, Split::train, TaskOrder::random, 0});
  const nlohmann::json t = vec_env_spec_json(train, path);
  CHECK(t.at("order") == "random");
  CHECK(t.at("split") == "train");
  CHECK(t.at("autoreset") == "same-step");
  CHECK(t.at("dataset").at("num_tasks") == sc.dataset().tasks(Split::train).size());
}

TEST_CASE("obs_bounds: the goal differences come from the dataset's goals") {
  auto j = test::one_task_scene("[]", R"({"x": 0, "y": 0, "theta": 0, "v": 2.0, "gamma": 0.5})",
                                R"({"x": 20, "y": 5, "theta": 1.0, "v": 1.5, "gamma": -0.2})");
  auto sc = test::make_scenario(j);
  const ObsBounds ob = obs_bounds(*sc);
  const VehicleConfig& v = sc->config().vehicle;
  const int rays = sc->config().lidar.n_rays;
  VecEnv env(*sc, {1, Split::train, TaskOrder::random, 0});
  StepBuffers b(1, sc->obs_dim());
  env.reset(0, 1, b.view());
  for (int k = 0; k < sc->obs_dim(); ++k) {
    CAPTURE(k, b.obs[k]);
    CHECK(b.obs[k] >= ob.low[k]);
    CHECK(b.obs[k] <= ob.high[k]);
  }
  CHECK(ob.low[rays + 3] == static_cast<float>(1.5 - v.v_max));  // dv = goal.v - v
  CHECK(ob.high[rays + 3] == static_cast<float>(1.5 - v.v_min));
  CHECK(ob.low[rays + 4] == static_cast<float>(-0.2 - v.gamma_max));  // dgamma
  CHECK(ob.high[rays + 4] == static_cast<float>(-0.2 + v.gamma_max));
  CHECK(ob.low[rays + 6] == static_cast<float>(v.v_min));
  CHECK(ob.high[rays + 6] == static_cast<float>(v.v_max));
  // dx, dy: the start-goal distance plus the longest drive of an episode, and a centimetre.
  const double reach =
      std::hypot(20.0, 5.0) + v.v_max * v.dt * sc->config().episode.max_episode_steps + 0.01;
  CHECK(ob.high[rays + 0] == static_cast<float>(reach));
  CHECK(ob.low[rays + 1] == static_cast<float>(-reach));
}
