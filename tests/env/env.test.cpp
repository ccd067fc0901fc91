// Kinematics, cost, reward terms, goal, termination and truncation of one env (spec 1, 4, 5).
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "navenv/env/env.hpp"
#include "scenes.hpp"

using namespace navenv;
using Catch::Matchers::WithinAbs;

TEST_CASE("kinematic bicycle: hand-computed steps") {
  const VehicleConfig v;
  double a = 0, w = 0;
  bool os = false, ost = false;

  SECTION("one step from rest") {
    const CarState n = integrate(v, CarState{}, 1.0, 0.1, &a, &w, &os, &ost);
    CHECK_THAT(n.v, WithinAbs(0.1, 1e-15));
    CHECK_THAT(n.gamma, WithinAbs(0.01, 1e-15));
    CHECK_THAT(n.x, WithinAbs(0.01, 1e-15));  // v' cos(theta) dt with the new speed
    CHECK_THAT(n.y, WithinAbs(0.0, 1e-15));
    CHECK_THAT(n.theta, WithinAbs(0.1 / 2.5 * std::tan(0.01) * 0.1, 1e-15));
    CHECK_FALSE(os);
    CHECK_FALSE(ost);
  }
  SECTION("heading enters x and y before it turns") {
    CarState s;
    s.theta = kPi / 2;
    s.v = 1.0;
    s.gamma = 0.2;
    const CarState n = integrate(v, s, 0.0, 0.0, &a, &w, &os, &ost);
    CHECK_THAT(n.x, WithinAbs(0.0, 1e-15));
    CHECK_THAT(n.y, WithinAbs(0.1, 1e-15));
    CHECK_THAT(n.theta, WithinAbs(kPi / 2 + 1.0 / 2.5 * std::tan(0.2) * 0.1, 1e-15));
  }
  SECTION("actions are clipped and flagged") {
    const CarState n = integrate(v, CarState{}, 7.0, -0.5, &a, &w, &os, &ost);
    CHECK(a == 5.0);
    CHECK(w == -0.2617994);
    CHECK(os);
    CHECK(ost);
    CHECK_THAT(n.v, WithinAbs(0.5, 1e-15));
    CHECK_THAT(n.gamma, WithinAbs(-0.02617994, 1e-15));
  }
  SECTION("an action exactly at the bound is not over") {
    integrate(v, CarState{}, -5.0, 0.2617994, &a, &w, &os, &ost);
    CHECK_FALSE(os);
    CHECK_FALSE(ost);
  }
  SECTION("speed and steering saturate") {
    CarState s;
    s.v = 2.7;
    s.gamma = 0.78;
    CarState n = integrate(v, s, 5.0, 0.2617994, &a, &w, &os, &ost);
    CHECK(n.v == v.v_max);
    CHECK(n.gamma == v.gamma_max);
    s.v = 0.1;
    n = integrate(v, s, -5.0, 0.0, &a, &w, &os, &ost);
    CHECK(n.v == 0.0);  // no reverse
  }
  SECTION("heading wraps to (-pi, pi]") {
    CarState s;
    s.theta = kPi - 1e-4;
    s.v = 2.0;
    s.gamma = 0.5;
    const CarState n = integrate(v, s, 0.0, 0.0, &a, &w, &os, &ost);
    const double raw = kPi - 1e-4 + 2.0 / 2.5 * std::tan(0.5) * 0.1;
    CHECK_THAT(n.theta, WithinAbs(raw - 2 * kPi, 1e-12));
  }
}

namespace {

const std::string kFarGoal = R"({"x": 100, "y": 0, "theta": 0, "v": 0, "gamma": 0})";

struct Fixture {
  std::unique_ptr<Scenario> sc;
  EnvState st;
  std::vector<float> obs;
  Fixture(const nlohmann::json& scene, EnvConfig cfg = {})
      : sc(test::make_scenario(scene, cfg)), st(make_env_state(*sc)), obs(sc->obs_dim()) {
    reset_env(*sc, st, Split::train, 0, obs.data());
  }
  StepResult step(double a, double w) { return step_env(*sc, st, Split::train, a, w, obs.data()); }
};

}  // namespace

TEST_CASE("cost on both sides of the 0.5 m safety margin") {
  // Wall face at x = 10; car moving at 1 m/s toward it along +x.
  const std::string wall =
      R"([{"cx": 11, "cy": 0, "theta": 0, "half_length": 1, "half_width": 5}])";
  auto run = [&](double front_gap) {
    const double cx = 10 - 1.9 - front_gap - 0.1;  // the step moves the car 0.1 m forward
    Fixture f(test::one_task_scene(wall, test::state_at_centre(cx, 0, 0, 1.0), kFarGoal));
    return f.step(0.0, 0.0);
  };
  const StepResult inside = run(0.49);
  CHECK_THAT(inside.min_clearance, WithinAbs(0.49, 1e-4));
  CHECK_THAT(inside.cost, WithinAbs(1.0, 1e-12));
  const StepResult outside = run(0.51);
  CHECK_THAT(outside.min_clearance, WithinAbs(0.51, 1e-4));
  CHECK(outside.cost == 0.0);
  CHECK_THAT(inside.reward, WithinAbs(outside.reward, 1e-9));  // the cost never enters the reward
}

TEST_CASE("every reward term") {
  const RewardConfig w;
  SECTION("time and progress") {
    Fixture f(test::one_task_scene("[]", test::state_at_centre(0, 0, 0, 1.0), kFarGoal));
    const StepResult r = f.step(0.0, 0.0);  // 0.1 m closer to the goal
    CHECK_THAT(r.reward, WithinAbs(-w.w_time + w.w_progress * 0.1, 1e-9));
    CHECK_FALSE(r.terminated);
  }
  SECTION("over_speed and over_steer penalties") {
    Fixture f(test::one_task_scene("[]", test::state_at_centre(0, 0), kFarGoal));
    const StepResult r = f.step(-6.0, 0.3);  // braking at rest: no motion
    CHECK(r.over_speed);
    CHECK(r.over_steer);
    CHECK_THAT(r.reward, WithinAbs(-w.w_time - w.w_over_speed - w.w_over_steer, 1e-9));
  }
  SECTION("goal bonus and goal tolerance") {
    // Goal 1.55 m ahead of the rear axle; one step at 1 m/s covers 0.1 m -> 1.45 < 1.5.
    const std::string goal = R"({"x": 1.55, "y": 0, "theta": 0, "v": 0, "gamma": 0})";
    Fixture f(
        test::one_task_scene("[]", R"({"x": 0, "y": 0, "theta": 0, "v": 1, "gamma": 0})", goal));
    const StepResult r = f.step(0.0, 0.0);
    CHECK(r.goal_reached);
    CHECK(r.terminated);
    CHECK(r.outcome == Outcome::success);
    CHECK_THAT(r.reward, WithinAbs(w.w_goal - w.w_time + w.w_progress * 0.1, 1e-9));

    const std::string far = R"({"x": 1.65, "y": 0, "theta": 0, "v": 0, "gamma": 0})";  // 1.55 left
    Fixture g(
        test::one_task_scene("[]", R"({"x": 0, "y": 0, "theta": 0, "v": 1, "gamma": 0})", far));
    CHECK_FALSE(g.step(0.0, 0.0).goal_reached);
  }
  SECTION("collision penalty ends the episode") {
    const std::string wall =
        R"([{"cx": 3, "cy": 0, "theta": 0, "half_length": 1, "half_width": 5}])";
    Fixture f(test::one_task_scene(wall, test::state_at_centre(0.05, 0, 0, 1.0), kFarGoal));
    const StepResult r = f.step(0.0, 0.0);  // front reaches 2.05 > 2: overlap
    CHECK(r.collision);
    CHECK(r.terminated);
    CHECK(r.outcome == Outcome::collision);
    CHECK_THAT(r.reward, WithinAbs(-w.w_collision - w.w_time + w.w_progress * 0.1, 1e-9));
  }
  SECTION("goal and collision in the same step count as a collision") {
    const std::string wall =
        R"([{"cx": 3, "cy": 0, "theta": 0, "half_length": 1, "half_width": 5}])";
    // The goal pose itself is clear of the wall (datasets refuse one that is not); the car
    // reaches its tolerance in the step that hits the wall.
    const std::string goal = R"({"x": -1.3, "y": 0, "theta": 0, "v": 0, "gamma": 0})";
    Fixture f(test::one_task_scene(wall, test::state_at_centre(0.05, 0, 0, 1.0), goal));
    const StepResult r = f.step(0.0, 0.0);
    CHECK(r.collision);
    CHECK_FALSE(r.goal_reached);
    CHECK(r.outcome == Outcome::collision);
  }
  SECTION("weights come from the config") {
    EnvConfig c;
    c.reward.w_time = 0.25;
    c.reward.w_progress = 0.0;
    Fixture f(test::one_task_scene("[]", test::state_at_centre(0, 0, 0, 1.0), kFarGoal), c);
    CHECK_THAT(f.step(0.0, 0.0).reward, WithinAbs(-0.25, 1e-12));
  }
}

TEST_CASE("optional goal heading and speed checks") {
  const std::string goal = R"({"x": 1.0, "y": 0, "theta": 1.0, "v": 0, "gamma": 0})";
  EnvConfig c;
  c.episode.goal_heading_tolerance = 0.5;
  Fixture f(test::one_task_scene("[]", R"({"x": 0, "y": 0, "theta": 0, "v": 1, "gamma": 0})", goal),
            c);
  CHECK_FALSE(f.step(0.0, 0.0).goal_reached);  // heading off by 1 rad
  c.episode.goal_heading_tolerance = 1.1;
  c.episode.goal_speed_tolerance = 0.5;
  Fixture g(test::one_task_scene("[]", R"({"x": 0, "y": 0, "theta": 0, "v": 1, "gamma": 0})", goal),
            c);
  CHECK_FALSE(g.step(0.0, 0.0).goal_reached);  // speed 1 vs goal 0
  Fixture h(test::one_task_scene("[]", R"({"x": 0, "y": 0, "theta": 0, "v": 1, "gamma": 0})", goal),
            c);
  CHECK(h.step(-5.0, 0.0).goal_reached);  // braked to 0.5: within tolerance
}

TEST_CASE("truncation at max_episode_steps") {
  Fixture f(test::one_task_scene("[]", test::state_at_centre(0, 0), kFarGoal));
  for (int i = 1; i < 250; ++i) {
    const StepResult r = f.step(0.0, 0.0);
    REQUIRE_FALSE(r.truncated);
    REQUIRE_FALSE(r.terminated);
  }
  const StepResult last = f.step(0.0, 0.0);
  CHECK(last.truncated);
  CHECK_FALSE(last.terminated);
  CHECK(last.outcome == Outcome::timeout);
  CHECK(f.st.elapsed == 250);
}

TEST_CASE("observation layout of one frame") {
  // Car at rear axle (1, 2) heading 90 deg, goal at (1, 7): 5 m straight ahead.
  const std::string start =
      R"({"x": 1, "y": 2, "theta": 1.5707963267948966, "v": 0.5, "gamma": 0.1})";
  const std::string goal = R"({"x": 1, "y": 7, "theta": 3.0, "v": 2.0, "gamma": 0})";
  Fixture f(test::one_task_scene("[]", start, goal));
  REQUIRE(f.obs.size() == 49);
  const float* t = f.obs.data() + 39;
  CHECK_THAT(t[0], WithinAbs(5.0, 1e-5));  // dx forward
  CHECK_THAT(t[1], WithinAbs(0.0, 1e-5));  // dy left
  CHECK_THAT(t[2], WithinAbs(3.0 - kPi / 2, 1e-6));
  CHECK_THAT(t[3], WithinAbs(1.5, 1e-6));
  CHECK_THAT(t[4], WithinAbs(-0.1, 1e-6));
  CHECK_THAT(t[5], WithinAbs(kPi / 2, 1e-6));
  CHECK_THAT(t[6], WithinAbs(0.5, 1e-6));
  CHECK_THAT(t[7], WithinAbs(0.1, 1e-6));
  CHECK(t[8] == 0.0f);  // previous action is 0 after reset
  CHECK(t[9] == 0.0f);
  for (int k = 0; k < 39; ++k) CHECK(f.obs[k] == 10.0f);  // open plane

  f.step(9.0, -0.1);
  CHECK(t[8] == 5.0f);  // the clipped action applied
  CHECK(t[9] == -0.1f);
}

TEST_CASE("frame stack: oldest first, first frame repeated at reset") {
  EnvConfig c;
  c.episode.frame_stack = 3;
  Fixture f(test::one_task_scene("[]", test::state_at_centre(0, 0, 0, 1.0), kFarGoal), c);
  REQUIRE(f.obs.size() == 3 * 49);
  const std::vector<float> f0(f.obs.begin(), f.obs.begin() + 49);
  for (int k = 1; k < 3; ++k)
    CHECK(std::vector<float>(f.obs.begin() + 49 * k, f.obs.begin() + 49 * (k + 1)) == f0);
  f.step(0.0, 0.0);
  const std::vector<float> f1(f.obs.begin() + 98, f.obs.end());
  CHECK(f1 != f0);
  CHECK(std::vector<float>(f.obs.begin(), f.obs.begin() + 49) == f0);
  CHECK(std::vector<float>(f.obs.begin() + 49, f.obs.begin() + 98) == f0);
  f.step(0.0, 0.0);
  CHECK(std::vector<float>(f.obs.begin(), f.obs.begin() + 49) == f0);
  CHECK(std::vector<float>(f.obs.begin() + 49, f.obs.begin() + 98) == f1);
  f.step(0.0, 0.0);
  CHECK(std::vector<float>(f.obs.begin(), f.obs.begin() + 49) == f1);
}
