// Moving obstacles: the motion programs against hand-computed poses, and the env's collision
// test, lidar, cost, clearance and observation slots against a moving box (docs/env.md,
// "Moving obstacles").
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <vector>

#include "navenv/env/env.hpp"
#include "navenv/env/moving.hpp"
#include "scenes.hpp"

using namespace navenv;
using Catch::Matchers::WithinAbs;

namespace {

MovingObstacle path_mover(Motion motion, std::vector<Point2> path, double v) {
  MovingObstacle m;
  m.motion = motion;
  m.v = v;
  m.path = std::move(path);
  return m;
}

// The state after step k, stepped from the start as the env does.
MoverState after(const MovingObstacle& m, int k) { return mover_trajectory(m, k, 0.1).back(); }

}  // namespace

TEST_CASE("constant motion: the car's bicycle at the box centre, by hand") {
  MovingObstacle m;
  m.x = 1;
  m.y = 2;
  m.theta = 0.5;
  m.v = 2;
  SECTION("straight") {
    const MoverState s = after(m, 3);
    CHECK_THAT(s.x, WithinAbs(1 + 3 * 0.2 * std::cos(0.5), 1e-12));
    CHECK_THAT(s.y, WithinAbs(2 + 3 * 0.2 * std::sin(0.5), 1e-12));
    CHECK(s.theta == 0.5);
    CHECK(s.v == 2);
  }
  SECTION("steering: the heading enters x and y before it turns") {
    m.steer = 0.3;
    m.wheelbase = 2.0;
    const double dth = 2.0 / 2.0 * std::tan(0.3) * 0.1;
    const MoverState s = after(m, 2);
    CHECK_THAT(s.x, WithinAbs(1 + 0.2 * std::cos(0.5) + 0.2 * std::cos(0.5 + dth), 1e-12));
    CHECK_THAT(s.y, WithinAbs(2 + 0.2 * std::sin(0.5) + 0.2 * std::sin(0.5 + dth), 1e-12));
    CHECK_THAT(s.theta, WithinAbs(0.5 + 2 * dth, 1e-12));
  }
  SECTION("negative speed backs up") {
    m.v = -1;
    CHECK_THAT(after(m, 10).x, WithinAbs(1 - std::cos(0.5), 1e-12));
  }
}

TEST_CASE("waypoints: along the polyline at speed v, then stopped at its end") {
  // (0, 0) -> (1, 0) -> (1, 2) at 1 m/s: 0.1 m a step.
  const MovingObstacle m = path_mover(Motion::waypoints, {{1, 0}, {1, 2}}, 1.0);
  const MoverState s0 = mover_start(m);
  CHECK(s0.x == 0);
  CHECK(s0.theta == 0);
  CHECK(s0.v == 1);
  const MoverState s5 = after(m, 5);
  CHECK_THAT(s5.x, WithinAbs(0.5, 1e-12));
  CHECK_THAT(s5.y, WithinAbs(0.0, 1e-12));
  const MoverState s15 = after(m, 15);  // 1.5 m: half a metre up the second segment
  CHECK_THAT(s15.x, WithinAbs(1.0, 1e-12));
  CHECK_THAT(s15.y, WithinAbs(0.5, 1e-12));
  CHECK_THAT(s15.theta, WithinAbs(kPi / 2, 1e-12));
  CHECK(s15.v == 1);
  const MoverState s40 = after(m, 40);  // 4 m > 3 m of path: parked at the end
  CHECK(s40.x == 1);
  CHECK(s40.y == 2);
  CHECK(s40.v == 0);
  CHECK_THAT(s40.theta, WithinAbs(kPi / 2, 1e-12));
}

TEST_CASE("shuttle: out and back along the segment, heading fixed, v signed") {
  MovingObstacle m = path_mover(Motion::shuttle, {{2, 0}}, 1.0);  // (0, 0) <-> (2, 0)
  const MoverState s10 = after(m, 10), s30 = after(m, 30), s40 = after(m, 40);
  CHECK_THAT(s10.x, WithinAbs(1.0, 1e-12));
  CHECK(s10.v == 1);
  CHECK_THAT(after(m, 20).x, WithinAbs(2.0, 1e-12));  // at the far end, turning back
  CHECK_THAT(s30.x, WithinAbs(1.0, 1e-12));
  CHECK(s30.v == -1);
  CHECK(s30.theta == 0);  // it reverses: the heading stays
  CHECK_THAT(s40.x, WithinAbs(0.0, 1e-12));
  CHECK(s40.v == 1);
  // A closed form in the step: the thousandth lap is where the first one was.
  CHECK_THAT(after(m, 40 * 1000 + 10).x, WithinAbs(1.0, 1e-9));
}

TEST_CASE("motion names round-trip and a bad one is refused") {
  for (Motion m : {Motion::constant, Motion::waypoints, Motion::shuttle})
    CHECK(parse_motion(motion_name(m)) == m);
  CHECK_THROWS_WITH(parse_motion("teleport"),
                    Catch::Contains("teleport") && Catch::Contains("shuttle"));
}

namespace {

// No static obstacle; the car's body centre at the origin heading +x; one 2 x 1 m box whose
// centre starts at (x0, 0) and drives towards -x at 1 m/s (a shuttle to (-10, 0)).
nlohmann::json head_on_scene(double x0, double car_v = 0.0, double mover_y = 0.0) {
  auto j = test::one_task_scene("[]", test::state_at_centre(0, 0, 0, car_v),
                                test::state_at_centre(30, 30));
  j["format_version"] = 2;
  j["splits"]["train"][0]["moving"] = nlohmann::json::array({{{"motion", "shuttle"},
                                                              {"x", x0},
                                                              {"y", mover_y},
                                                              {"v", 1.0},
                                                              {"to", {-10.0, mover_y}},
                                                              {"half_length", 1.0},
                                                              {"half_width", 0.5}}});
  return j;
}

struct Run {
  std::unique_ptr<Scenario> sc;
  EnvState st;
  std::vector<float> obs;
  explicit Run(const nlohmann::json& j, EnvConfig cfg = {})
      : sc(test::make_scenario(j, cfg)),
        st(make_env_state(*sc)),
        obs(static_cast<std::size_t>(sc->obs_dim())) {
    reset_env(*sc, st, Split::train, 0, obs.data());
  }
  StepResult step() { return step_env(*sc, st, Split::train, 0.0, 0.0, obs.data()); }
};

}  // namespace

TEST_CASE("the env: a box driving at the car collides on the hand-computed step") {
  // Gap between the car's front (x 1.9) and the box's back (x0 - 1) is 2.05 m, closing 0.1 m a
  // step: 0.05 m after step 20, -0.05 m after step 21.
  Run run(head_on_scene(4.95));
  CHECK_THAT(run.obs[0], WithinAbs(3.95, 1e-5));  // ray 0, straight ahead, sees the box
  CHECK(run.obs[19] == 10.0f);                    // the ray behind sees nothing
  StepResult r;
  for (int k = 1; k <= 20; ++k) {
    r = run.step();
    REQUIRE_FALSE(r.collision);
    if (k == 10) {
      CHECK_THAT(run.obs[0], WithinAbs(2.95, 1e-5));
      CHECK_THAT(r.min_clearance, WithinAbs(1.05, 1e-5));
      CHECK_THAT(r.moving_distance, WithinAbs(1.05, 1e-5));
    }
  }
  CHECK_THAT(r.moving_distance, WithinAbs(0.05, 1e-5));
  r = run.step();
  CHECK(r.collision);
  CHECK(r.moving_collision);
  CHECK(r.contact);
  CHECK(r.terminated);
  CHECK(r.outcome == Outcome::collision);
  CHECK(r.moving_distance == 0.0);
  CHECK(run.st.episode_min_moving_distance == 0.0);
}

TEST_CASE("the env: the safety cost and min_clearance count a moving box") {
  // The car drives at 0.5 m/s into the box: the gap closes 0.15 m a step, 2.05 - 0.15 k.
  // Inside the 0.5 m margin on steps 11-13 (0.40, 0.25, 0.10 m), the collision on step 14;
  // each of those four steps costs the car's speed.
  Run run(head_on_scene(4.95, 0.5));
  double cost = 0;
  StepResult r;
  for (int k = 1; k <= 14; ++k) {
    r = run.step();
    cost += r.cost;
    if (k == 10) CHECK(r.cost == 0.0);
    if (k == 11) {
      CHECK_THAT(r.min_clearance, WithinAbs(0.40, 1e-5));
      CHECK_THAT(r.cost, WithinAbs(0.5, 1e-12));
    }
    if (k < 14) REQUIRE_FALSE(r.collision);
  }
  CHECK(r.moving_collision);
  CHECK_THAT(cost, WithinAbs(2.0, 1e-12));
  CHECK_THAT(run.st.episode_cost, WithinAbs(2.0, 1e-12));
}

TEST_CASE("the env: a box passing beside the car is seen and not hit") {
  // Lane y = 2: its near side at y 1.5, the car's at y 1.0.
  Run run(head_on_scene(8.0, 0.0, 2.0));
  double closest = std::numeric_limits<double>::infinity();
  for (int k = 1; k <= 120; ++k) {
    const StepResult r = run.step();
    REQUIRE_FALSE(r.collision);
    closest = std::min(closest, r.moving_distance);
  }
  CHECK_THAT(closest, WithinAbs(0.5, 1e-5));
  CHECK_THAT(run.st.episode_min_moving_distance, WithinAbs(0.5, 1e-5));
}

TEST_CASE("observe_moving: the nearest boxes' relative position and velocity") {
  EnvConfig cfg;
  cfg.episode.observe_moving = 2;
  Run run(head_on_scene(4.95, 0.5), cfg);
  const int n = cfg.lidar.n_rays;
  REQUIRE(run.sc->frame_dim() == n + 10 + 2 * kMovingSlotDim);
  const float* slot = run.obs.data() + n + 10;
  // The rear axle is 1.25 m behind the body centre: dx = 4.95 + 1.25; the box moves at -1 m/s
  // and the car at +0.5, so the box closes at 1.5 m/s.
  CHECK(slot[0] == 1.0f);
  CHECK_THAT(slot[1], WithinAbs(6.2, 1e-5));
  CHECK_THAT(slot[2], WithinAbs(0.0, 1e-5));
  CHECK_THAT(slot[3], WithinAbs(-1.5, 1e-5));
  CHECK_THAT(slot[4], WithinAbs(0.0, 1e-5));
  for (int f = 0; f < kMovingSlotDim; ++f) CHECK(slot[kMovingSlotDim + f] == 0.0f);  // no second
  run.step();
  CHECK_THAT(slot[1], WithinAbs(6.2 - 0.15, 1e-5));

  SECTION("a box beyond range_max is not described") {
    Run far(head_on_scene(12.0), cfg);
    CHECK(far.obs[static_cast<std::size_t>(n + 10)] == 0.0f);
  }
}

TEST_CASE("moving obstacles in a dataset: format version 2, checked, and refused elsewhere") {
  const auto j = head_on_scene(4.95);
  SECTION("round trip, version 2 written") {
    const Dataset d = dataset_from_json(j, "inline");
    REQUIRE(d.train[0].moving.size() == 1);
    const std::string text = dataset_to_string(d);
    CHECK(text.find("\"format_version\": 2") != std::string::npos);
    const Dataset back = dataset_from_json(nlohmann::json::parse(text), "again");
    CHECK(dataset_to_string(back) == text);
  }
  SECTION("a version 1 file cannot carry them") {
    auto k = j;
    k["format_version"] = 1;
    CHECK_THROWS_WITH(dataset_from_json(k, "f.json"),
                      Catch::Contains("f.json") && Catch::Contains("splits.train[0].moving") &&
                          Catch::Contains("format_version 2"));
  }
  SECTION("a box on the start pose") {
    auto k = j;
    k["splits"]["train"][0]["moving"][0]["x"] = 1.0;
    CHECK_THROWS_WITH(
        dataset_from_json(k, "f.json"),
        Catch::Contains("splits.train[0].moving[0]") && Catch::Contains("overlaps the start"));
  }
  SECTION("keys of another motion, bad sizes, repeated points") {
    auto k = j;
    k["splits"]["train"][0]["moving"][0]["theta"] = 0.0;  // shuttle has no theta
    CHECK_THROWS_WITH(dataset_from_json(k, "f.json"), Catch::Contains("theta"));
    k = j;
    k["splits"]["train"][0]["moving"][0]["half_width"] = 0.0;
    CHECK_THROWS_WITH(dataset_from_json(k, "f.json"), Catch::Contains("half_width"));
    k = j;
    k["splits"]["train"][0]["moving"][0]["to"] = {4.95, 0.0};
    CHECK_THROWS_WITH(dataset_from_json(k, "f.json"), Catch::Contains("moving[0].to"));
    k = j;
    k["splits"]["train"][0]["moving"][0]["motion"] = "hover";
    CHECK_THROWS_WITH(dataset_from_json(k, "f.json"), Catch::Contains("moving[0].motion"));
  }
  SECTION("the reference's beams do not model them") {
    EnvConfig cfg = load_env_config(std::string(NAVENV_SOURCE_DIR) + "/env/configs/polamp.json");
    CHECK_THROWS_WITH(test::make_scenario(j, cfg), Catch::Contains("moving obstacles"));
  }
  SECTION("a static dataset is still written as version 1") {
    auto k = j;
    k["splits"]["train"][0].erase("moving");
    CHECK(dataset_to_string(dataset_from_json(k, "f")).find("\"format_version\": 1") !=
          std::string::npos);
  }
}
