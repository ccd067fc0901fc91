// The reference profile (env/configs/polamp.json, spec section 12) against fixtures computed by
// hand from the reference POLAMP env's equations (lib/structures.py, lib/polygon.py,
// lib/base.py, lib/envs.py and the study's wrapper; docs/env.md, "The reference profile"), and
// against the reference's figures that docs/env.md quotes. Poses are given as the reference
// files give them, at the front axle, and converted to this project's rear axle.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

#include "navenv/env/env.hpp"
#include "navenv/env/polamp_model.hpp"
#include "navenv/util/json_file.hpp"
#include "scenes.hpp"

using namespace navenv;
using Catch::Matchers::WithinAbs;

namespace {

constexpr double kL = 2.5;
constexpr double kVMax = 10.0 / 3.6;              // kmToM(10)
constexpr double kOmegaMax = 15.0 * (kPi / 180);  // degToRad(15)

EnvConfig profile() {
  return load_env_config(std::string(NAVENV_SOURCE_DIR) + "/env/configs/polamp.json");
}

// A rear-axle state JSON from the reference's front-axle pose.
std::string front_pose(double x, double y, double theta) {
  return nlohmann::json{{"x", x - kL * std::cos(theta)},
                        {"y", y - kL * std::sin(theta)},
                        {"theta", theta},
                        {"v", 0.0},
                        {"gamma", 0.0}}
      .dump();
}

// The safety map (spec section 10), as the reference's obstacle_map0.txt gives it.
const char* kSafetyBlocks = R"([
  {"cx": 8, "cy": 9, "theta": 0, "half_length": 7, "half_width": 5},
  {"cx": 28, "cy": 9, "theta": 0, "half_length": 7, "half_width": 5},
  {"cx": 8, "cy": 25, "theta": 0, "half_length": 7, "half_width": 5},
  {"cx": 28, "cy": 25, "theta": 0, "half_length": 7, "half_width": 5}])";

// One episode of a front-axle task on the safety map under `cfg`.
struct Run {
  std::unique_ptr<Scenario> sc;
  EnvState st;
  std::vector<float> obs;
  Run(double sx, double sy, double st_theta, double gx, double gy, double g_theta,
      EnvConfig cfg = profile())
      : sc(test::make_scenario(test::one_task_scene(kSafetyBlocks, front_pose(sx, sy, st_theta),
                                                    front_pose(gx, gy, g_theta)),
                               cfg)),
        st(make_env_state(*sc)),
        obs(static_cast<std::size_t>(sc->obs_dim())) {
    reset_env(*sc, st, Split::train, 0, obs.data());
  }
  StepResult step(double a, double omega) {
    return step_env(*sc, st, Split::train, a, omega, obs.data());
  }
  polamp::Point front() const { return polamp::front_axle(sc->config().vehicle, st.car); }
  // The newest frame's lidar and tail (frame_stack 4).
  const float* frame() const { return obs.data() + 3 * sc->frame_dim(); }
};

}  // namespace

TEST_CASE("reference profile: the shipped file selects every row") {
  const EnvConfig c = profile();
  CHECK(c.vehicle.kinematics == Kinematics::polamp);
  CHECK(c.vehicle.v_max == kVMax);
  CHECK(c.vehicle.omega_max == kOmegaMax);
  CHECK(c.lidar.origin == LidarOrigin::front_axle);
  CHECK(c.lidar.model == LidarModel::polamp);
  CHECK(c.episode.goal_point == GoalPoint::front_axle);
  CHECK(c.episode.last_step_goal == LastStepGoal::failure);
  CHECK(c.episode.min_distance == MinDistance::min_range);
  CHECK(c.episode.cost_zone == CostZone::polamp_box);
  CHECK(c.episode.cost == CostValue::speed);
  CHECK(c.episode.collision_test == CollisionTest::polamp_beams);
  CHECK(c.episode.observation == ObservationFrame::polamp_goal_line);
  CHECK(c.episode.frame_stack == 4);
  REQUIRE(c.episode.edge_box);
  CHECK(*c.episode.edge_box == std::array<double, 4>{0, -5, 36, 36});
  CHECK(c.obs_dim() == 196);
  // Every row's default is the spec's.
  const EnvConfig d;
  CHECK(d.vehicle.kinematics == Kinematics::rear_axle);
  CHECK(d.lidar.model == LidarModel::box2d);
  CHECK(d.episode.collision_test == CollisionTest::exact);
  CHECK_FALSE(d.episode.edge_box);
}

TEST_CASE("reference profile: config keys parse, name their choices and refuse bad mixes") {
  const auto parse = [](const char* text) {
    return env_config_from_json(nlohmann::json::parse(text), "c.json");
  };
  CHECK(parse(R"({"vehicle": {"kinematics": "polamp"}})").vehicle.kinematics == Kinematics::polamp);
  CHECK_THROWS_WITH(parse(R"({"vehicle": {"kinematics": "front"}})"),
                    Catch::Contains("vehicle.kinematics") &&
                        Catch::Contains("expected one of rear_axle, polamp"));
  CHECK_THROWS_WITH(parse(R"({"lidar": {"model": 1}})"), Catch::Contains("lidar.model"));
  CHECK_THROWS_WITH(parse(R"({"episode": {"collision_test": "polamp_beams"}})"),
                    Catch::Contains("episode.collision_test") && Catch::Contains("lidar.model"));
  CHECK_THROWS_WITH(parse(R"({"episode": {"edge_box": [0, 0, -1, 5]}})"),
                    Catch::Contains("episode.edge_box") && Catch::Contains("xmin < xmax"));
  CHECK_THROWS_WITH(parse(R"({"episode": {"edge_box": [0, 0, 1]}})"),
                    Catch::Contains("episode.edge_box"));
  CHECK_THROWS_WITH(parse(R"({"reward": {"progress_floor": -1}})"),
                    Catch::Contains("reward.progress_floor"));
  // to_json writes every row by name, and reads back to the same config.
  const EnvConfig c = profile();
  const nlohmann::json j = to_json(c);
  CHECK(j.at("episode").at("cost_zone") == "polamp_box");
  CHECK(j.at("episode").at("edge_box") == nlohmann::json::array({0.0, -5.0, 36.0, 36.0}));
  CHECK(to_json(env_config_from_json(j, "again")) == j);
  CHECK(to_json(EnvConfig{}).at("episode").at("edge_box").is_null());
}

TEST_CASE("reference profile: an agent config's env may name an env config file") {
  const std::string dir = std::string(NAVENV_SOURCE_DIR) + "/agent/configs/";
  const EnvConfig c = env_config_of_agent_file(
      nlohmann::json{{"env", "../../env/configs/polamp.json"}}, dir + "x.json");
  CHECK(to_json(c) == to_json(profile()));
  CHECK(to_json(env_config_of_agent_file(nlohmann::json::object(), dir + "x.json")) ==
        to_json(EnvConfig{}));
  CHECK_THROWS_WITH(env_config_of_agent_file(nlohmann::json{{"env", "nope.json"}}, dir + "x.json"),
                    Catch::Contains("x.json") && Catch::Contains("nope.json"));
  // "base": the file's config with the given keys replaced (the profile with the spec's reward).
  const EnvConfig b = env_config_of_agent_file(
      nlohmann::json::parse(R"({"env": {"base": "../../env/configs/polamp.json",
                                        "reward": {"w_goal": 200}}})"),
      dir + "x.json");
  CHECK(b.reward.w_goal == 200.0);
  CHECK(b.reward.w_collision == 100.0);
  CHECK(b.lidar.model == LidarModel::polamp);
  CHECK_THROWS_WITH(env_config_of_agent_file(
                        nlohmann::json::parse(R"({"env": {"base": "../../env/configs/polamp.json",
                                        "reward": {"w_gaol": 1}}})"),
                        dir + "x.json"),
                    Catch::Contains("w_gaol"));
  const EnvConfig p = env_config_of_agent_file(
      read_json_file(dir + "ppo-polamp.json", "agent config"), dir + "ppo-polamp.json");
  CHECK(p.lidar.model == LidarModel::polamp);
  // the spec's weights but the time weight, which the training configs lower (docs/results.md)
  EnvConfig spec;
  spec.reward.w_time = 0.25;
  CHECK(to_json(p).at("reward") == to_json(spec).at("reward"));
}

TEST_CASE("reference profile: normalizeAngle and the bicycle update, by hand") {
  CHECK(polamp::normalize_angle(kPi) == -kPi);  // [-pi, pi), unlike wrap_angle
  CHECK_THAT(polamp::normalize_angle(3 * kPi / 2), WithinAbs(-kPi / 2, 1e-15));
  CHECK(polamp::normalize_angle(0.1) == std::fmod(0.1 + kPi, 2 * kPi) - kPi);

  const VehicleConfig v = profile().vehicle;
  double a = 0, w = 0;
  bool os = false, ost = false;
  // Front axle at (8, 17) heading 0; one step of a = 2.5 with the wheels at full rate.
  const CarState s0{8 - kL, 17, 0, 0, 0};
  const CarState s1 = integrate(v, s0, 2.5, kOmegaMax, &a, &w, &os, &ost);
  const double v1 = 0.25, phi1 = polamp::normalize_angle(kOmegaMax * 0.1);
  const double th1 = polamp::normalize_angle(v1 / kL * std::sin(phi1) * 0.1);
  const double fx1 = 8 + v1 * std::cos(phi1) * 0.1, fy1 = 17 + v1 * std::sin(phi1) * 0.1;
  CHECK(s1.v == v1);
  CHECK(s1.gamma == phi1);
  CHECK(s1.theta == th1);
  CHECK_THAT(s1.x + kL * std::cos(s1.theta), WithinAbs(fx1, 1e-14));  // x with the old theta
  CHECK_THAT(s1.y + kL * std::sin(s1.theta), WithinAbs(fy1, 1e-14));
  CHECK_FALSE(os);
  CHECK_FALSE(ost);
  // The second step turns by the new steering and speed; 0.2618 is past 15 deg/s, so flagged.
  const CarState s2 = integrate(v, s1, 2.5, 0.2618, &a, &w, &os, &ost);
  const double v2 = 0.5, phi2 = polamp::normalize_angle(phi1 + kOmegaMax * 0.1);
  CHECK(ost);
  CHECK(w == kOmegaMax);
  CHECK(s2.theta == polamp::normalize_angle(th1 + v2 / kL * std::sin(phi2) * 0.1));
  CHECK_THAT(s2.x + kL * std::cos(s2.theta),
             WithinAbs(fx1 + v2 * std::cos(th1 + phi2) * 0.1, 1e-14));
  // Speed and steering clip at 10 km/h and 45 deg.
  CarState fast = s0;
  fast.v = kVMax - 0.01;
  fast.gamma = kPi / 4 - 0.001;
  const CarState s3 = integrate(v, fast, 5, kOmegaMax, &a, &w, &os, &ost);
  CHECK(s3.v == kVMax);
  CHECK(s3.gamma == kPi / 4);
}

TEST_CASE("reference profile: docs/env.md's drift figures of the two bicycles") {
  // docs/env.md, "Differences": a steady turn at a = 2.5, omega = 0.2618 parts 2.4 cm after 10
  // steps and 1.93 m after 50 (docs/notes/tools/reference_drift.py, the spec's bounds).
  VehicleConfig spec;
  VehicleConfig ref = spec;
  ref.kinematics = Kinematics::polamp;
  CarState ours{}, theirs{};
  double a = 0, w = 0;
  bool os = false, ost = false;
  for (int t = 1; t <= 50; ++t) {
    ours = integrate(spec, ours, 2.5, 0.2618, &a, &w, &os, &ost);
    theirs = integrate(ref, theirs, 2.5, 0.2618, &a, &w, &os, &ost);
    const double d = std::hypot(ours.x - theirs.x, ours.y - theirs.y);
    if (t == 10) CHECK_THAT(100 * d, WithinAbs(2.4, 0.05));
    if (t == 50) CHECK_THAT(d, WithinAbs(1.93, 0.005));
  }
}

TEST_CASE("reference profile: a straight run to the goal, by hand") {
  // Front axle (8, 17, 0) to (28, 17, 0), a = 1: v_k = min(0.1 k, 10/3.6), x_k = 8 + sum 0.1 v_i.
  Run r(8, 17, 0, 28, 17, 0);
  // Reset: the goal 20 m ahead on the line, dy 0, everything else 0 (Agent.getDiff).
  const float* f = r.frame();
  CHECK(f[39] == 20.0f);
  for (int k = 1; k < 10; ++k) CHECK(f[39 + k] == 0.0f);
  // Beam 10 (92.3 deg) from (8, 17) meets the block above at y = 20: 3 / sin(2 pi 10 / 39).
  CHECK_THAT(f[10], WithinAbs(3.0 / std::sin(2 * kPi * 10 / 39), 1e-6));
  CHECK(f[0] == 10.0f);  // nothing ahead within 10 m
  double x = 8;
  for (int k = 1; k <= 80; ++k) {
    const StepResult s = r.step(1.0, 0.0);
    const double v = std::min(0.1 * k, kVMax);
    x += v * 0.1;
    INFO("step " << k);
    REQUIRE_THAT(r.front().x, WithinAbs(x, 1e-12));
    REQUIRE_THAT(r.st.car.v, WithinAbs(v, 1e-15));
    CHECK(s.cost == 0.0);  // beams clear the inflated box all the way
    CHECK_FALSE(s.collision);
    const float* fr = r.frame();
    CHECK_THAT(s.min_clearance, WithinAbs(*std::min_element(fr, fr + 39), 1e-6));  // min_beam
    if (k == 1) CHECK_THAT(s.min_clearance, WithinAbs(3.0 / std::sin(2 * kPi * 10 / 39), 1e-12));
    if (k < 80) {
      CHECK(s.reward == -1.0);  // the study's wrapper: -1 a step
      CHECK_FALSE(s.terminated);
    } else {
      // 8 + 3.78 + 53 (10 / 36) = 26.502 > 28 - 1.5: the goal test of the front axles.
      CHECK_THAT(x, WithinAbs(11.78 + 53 * kVMax / 10, 1e-12));
      CHECK(s.goal_reached);
      CHECK(s.terminated);
      CHECK(s.outcome == Outcome::success);
      CHECK(s.reward == 0.0);  // and 0 on the goal step
      const float* g = r.frame();
      CHECK_THAT(g[39], WithinAbs(28 - x, 1e-6));  // dx along the line
      CHECK(g[40] == 0.0f);
      CHECK_THAT(g[45], WithinAbs(v, 1e-6));  // v
      CHECK(g[47] == 1.0f);                   // the clipped a of the step
    }
  }
}

TEST_CASE("reference profile: a goal on the last step is not a success (tests/validation.py)") {
  EnvConfig c = profile();
  c.episode.max_episode_steps = 80;  // the straight run reaches the goal on step 80
  Run r(8, 17, 0, 28, 17, 0, c);
  StepResult s;
  for (int k = 1; k <= 80; ++k) s = r.step(1.0, 0.0);
  CHECK(s.goal_reached);
  CHECK(s.terminated);
  CHECK(s.outcome == Outcome::timeout);
  c.episode.last_step_goal = LastStepGoal::success;
  Run q(8, 17, 0, 28, 17, 0, c);
  for (int k = 1; k <= 80; ++k) s = q.step(1.0, 0.0);
  CHECK(s.outcome == Outcome::success);
}

TEST_CASE("reference profile: a full-lock turn enters the cost zone, then hits a block") {
  // a = 2.5 with the wheels at 15 deg/s from (8, 17, 0): the reference env (run on these
  // actions) loses clearance on step 17 and reports the collision with block (8, 25) on step 20.
  Run r(8, 17, 0, 28, 17, 0);
  const auto safe = r.sc->safe_k();
  // The zone from the front axle: the box 1.25 m behind, grown by 0.5 m: 1.15 m ahead, 1.5 m
  // to the side, 3.65 m behind (generation_min_rays).
  CHECK_THAT(safe[0], WithinAbs(1.15, 1e-12));
  CHECK_THAT(safe[10], WithinAbs(1.5 / std::sin(2 * kPi * 10 / 39), 1e-12));
  CHECK_THAT(safe[19], WithinAbs(3.65 / std::cos(kPi - 2 * kPi * 19 / 39), 1e-12));
  for (int k = 1; k <= 20; ++k) {
    const StepResult s = r.step(2.5, kOmegaMax);
    INFO("step " << k);
    const float* f = r.frame();
    bool inside = false;
    for (int i = 0; i < 39; ++i) inside = inside || !(static_cast<double>(f[i]) > safe[i] + 1e-6);
    if (k < 17) {
      CHECK(s.cost == 0.0);
      CHECK_FALSE(inside);
    } else {
      CHECK(inside);
      CHECK(s.cost == std::min(0.25 * k, kVMax));  // cost v (lib/base.py)
    }
    CHECK(s.collision == (k == 20));
    CHECK(s.terminated == (k == 20));
    if (k == 20) {
      CHECK(s.reward == -101.0);  // -1 and -100
      CHECK(s.outcome == Outcome::collision);
      CHECK(s.contact);  // the exact test agrees here
    }
  }
}

TEST_CASE("reference profile: a run into a block, with beams short enough to test it") {
  // From (8, 17) heading 0.4 rad at a = 1: the reference reports the collision on step 31.
  Run r(8, 17, 0.4, 28, 17, 0);
  double fy = 17;
  for (int k = 1; k <= 31; ++k) {
    const StepResult s = r.step(1.0, 0.0);
    INFO("step " << k);
    CHECK(s.collision == (k == 31));
    // The body, 1.25 m behind the front axle, first overlaps block (8, 25)'s lower side y = 20:
    // the front axle's y is 17 + sin(0.4) sum 0.1 v_i.
    fy += std::sin(0.4) * 0.1 * std::min(0.1 * k, kVMax);
    CHECK_THAT(r.front().y, WithinAbs(fy, 1e-12));
    const double c = std::cos(0.4), sn = std::sin(0.4);
    const double top = fy - 1.25 * sn + 1.9 * sn + 1.0 * c;  // the body's front-left corner
    CHECK(s.contact == (top >= 20));
  }
}

TEST_CASE("reference profile: the wrapper's map edge") {
  // From (30, 17, 0) at a = 1, the front axle passes x = 36 on step 35 (33.78 + 8 x 10/36).
  Run r(30, 17, 0, 45, 17, 0);
  for (int k = 1; k <= 35; ++k) {
    const StepResult s = r.step(1.0, 0.0);
    INFO("step " << k);
    CHECK(s.collision == (k == 35));
    if (k == 35) {
      CHECK(r.front().x > 36);
      CHECK(s.reward == -101.0);
      CHECK(s.cost == kVMax);  // the wrapper counts the exit as in the zone
      CHECK_FALSE(s.contact);  // no obstacle touched
    }
  }
}

TEST_CASE("reference profile: the beam test misses a corner between two beams") {
  // A 4 cm stick along 165 deg from the front axle, its inner end 3.1 m out: inside the car's
  // rear (the body spans x in [-3.15, 0.65], y in [-1, 1] from the front axle) but between beams
  // 17 and 18 (156.9 and 166.2 deg), so every beam is 10 m long and is_robot_in_collision
  // returns before it tests anything. The exact test sees it.
  const double dir = 165 * kPi / 180, r_in = 3.1, hl = 1.5;
  const double cx = 10 + (r_in + hl) * std::cos(dir), cy = 17 + (r_in + hl) * std::sin(dir);
  nlohmann::json stick = nlohmann::json::array(
      {{{"cx", cx}, {"cy", cy}, {"theta", dir}, {"half_length", hl}, {"half_width", 0.02}}});
  // The task starts clear of it, 10 m to the right; the test then probes the pose at (10, 17).
  auto sc = test::make_scenario(
      test::one_task_scene(stick.dump(), front_pose(20, 17, 0), front_pose(25, 17, 0)), profile());
  const CarState at{10 - kL, 17, 0, 0, 0};
  const BodyPose body = body_pose(sc->config().vehicle, at);
  std::vector<double> ranges(39), work(6 * 39);
  int hit[1] = {0};
  const double min_range =
      sc->cast_polamp(0, lidar_pose(sc->config(), at), ranges.data(), work.data(), hit);
  CHECK(min_range == 10.0);
  CHECK(hit[0] == 0);
  CHECK_FALSE(sc->collides_polamp(0, body, min_range, hit));
  int scratch[1];
  CHECK(sc->collides(0, body, scratch));
}

TEST_CASE("reference profile: the lidar keeps two sides per obstacle, ties in side order") {
  // get_relevant_segment keeps the two sides with the nearest end. From (0, 0.001) a box
  // centred at (5, 0) keeps its near side x = 4: beam 0 stops there, the one at 45 deg passes.
  std::vector<polamp::Box> boxes{polamp::box_sides(5, 0, 0, 1, 1)};
  std::vector<double> ranges(8), work(48);
  int hit[1];
  double m =
      polamp::cast_beams(boxes, {}, {0, 0.001}, 0, 8, 10, 3.3, ranges.data(), work.data(), hit);
  CHECK_THAT(ranges[0], WithinAbs(4.0, 1e-12));
  CHECK(ranges[1] == 10.0);
  CHECK(ranges[4] == 10.0);
  CHECK_THAT(m, WithinAbs(4.0, 1e-12));
  CHECK(hit[0] == 0);  // 4 m is past the collision test's reach
  // From (0, 0), on that side's bisector, three sides tie; the stable sort keeps the first two
  // in getBB's order (y = -1 and y = 1) and drops x = 4: beam 0 sees through the box. The
  // reference env, run at this pose, gives 10 m for every beam too.
  m = polamp::cast_beams(boxes, {}, {0, 0}, 0, 8, 10, 3.3, ranges.data(), work.data(), hit);
  CHECK(ranges[0] == 10.0);
  CHECK(m == 10.0);
  // Separating axes: touching counts.
  CHECK(
      polamp::boxes_intersect(polamp::box_sides(0, 0, 0, 1, 1), polamp::box_sides(2, 0, 0, 1, 1)));
  CHECK_FALSE(polamp::boxes_intersect(polamp::box_sides(0, 0, 0, 1, 1),
                                      polamp::box_sides(2.01, 0, 0, 1, 1)));
  CHECK_THAT(polamp::collision_reach(VehicleConfig{}), WithinAbs(std::hypot(3.15, 1.0), 1e-15));
}

TEST_CASE("reference profile: the observation frame of the line to the goal") {
  // Goal (front axle) 10 m to the left of the car's, up the corridor, heading pi/2; the car
  // heads 0. The line points at +90 deg: theta = -pi/2 relative to it, the goal's 0, so
  // dtheta = -pi/2; dx = 10 and dy = 0.
  Run r(18, 17, 0, 18, 27, kPi / 2);
  const float* f = r.frame();
  CHECK_THAT(f[39], WithinAbs(10.0, 1e-6));
  CHECK_THAT(f[40], WithinAbs(0.0, 1e-6));
  CHECK_THAT(f[41], WithinAbs(-kPi / 2, 1e-6));
  CHECK_THAT(f[44], WithinAbs(-kPi / 2, 1e-6));  // theta relative to the line
  // The spec's default frame gives the goal's rear axle in the car frame instead: 2.5 m back
  // and 7.5 m to the left of the car's rear axle, plus the wheelbase the car is behind.
  EnvConfig d;
  Run q(18, 17, 0, 18, 27, kPi / 2, d);
  CHECK_THAT(q.obs[39], WithinAbs(2.5, 1e-5));
  CHECK_THAT(q.obs[40], WithinAbs(7.5, 1e-5));
}
