// Lidar ranges, body_k and collision on scenes with known geometry (spec sections 2-4).
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "navenv/env/scenario.hpp"
#include "scenes.hpp"

using namespace navenv;
using Catch::Matchers::WithinAbs;

namespace {

EnvConfig rays(int n) {
  EnvConfig c;
  c.lidar.n_rays = n;
  return c;
}

const std::string kGoal = R"({"x": -20, "y": -20, "theta": 0, "v": 0, "gamma": 0})";
// A goal clear of the bounds of the bounded scenes (datasets refuse one that is not).
const std::string kGoalInside = R"({"x": 0, "y": 0, "theta": 0, "v": 0, "gamma": 0})";

}  // namespace

TEST_CASE("body_k is the distance from the body centre to the car's own boundary") {
  SECTION("four rays hit the half length and half width") {
    auto sc = test::make_scenario(test::one_task_scene("[]", test::state_at_centre(0, 0), kGoal),
                                  rays(4));
    const auto bk = sc->body_k();
    REQUIRE(bk.size() == 4);
    CHECK_THAT(bk[0], WithinAbs(1.9, 1e-12));
    CHECK_THAT(bk[1], WithinAbs(1.0, 1e-12));
    CHECK_THAT(bk[2], WithinAbs(1.9, 1e-12));
    CHECK_THAT(bk[3], WithinAbs(1.0, 1e-12));
  }
  SECTION("39 rays: a diagonal ray leaves through the side") {
    auto sc = test::make_scenario(test::one_task_scene("[]", test::state_at_centre(0, 0), kGoal));
    const auto bk = sc->body_k();
    REQUIRE(bk.size() == 39);
    const double a5 = 2 * kPi * 5 / 39;  // 46 deg: the side (half width 1) is met first
    CHECK_THAT(bk[5], WithinAbs(1.0 / std::sin(a5), 1e-12));
    const double a1 = 2 * kPi / 39;  // 9 deg: the front (half length 1.9)
    CHECK_THAT(bk[1], WithinAbs(1.9 / std::cos(a1), 1e-12));
  }
}

TEST_CASE("lidar ranges on known geometry") {
  std::vector<float> r(4);
  std::vector<int> scratch(8);

  SECTION("axis-aligned wall ahead, nothing behind or beside") {
    // Wall x in [9, 11]; car body centre at the origin facing +x.
    auto sc = test::make_scenario(
        test::one_task_scene(
            R"([{"cx": 10, "cy": 0, "theta": 0, "half_length": 1, "half_width": 5}])",
            test::state_at_centre(0, 0), kGoal),
        rays(4));
    const double mc = sc->cast_lidar(0, {0, 0, 0}, r.data(), scratch.data());
    CHECK_THAT(r[0], WithinAbs(9.0, 1e-5));
    CHECK_THAT(r[1], WithinAbs(10.0, 1e-6));  // a ray that misses reads range_max
    CHECK_THAT(r[2], WithinAbs(10.0, 1e-6));
    CHECK_THAT(r[3], WithinAbs(10.0, 1e-6));
    CHECK_THAT(mc, WithinAbs(9.0 - 1.9, 1e-5));
  }
  SECTION("rays rotate with the car") {
    auto sc = test::make_scenario(
        test::one_task_scene(
            R"([{"cx": 10, "cy": 0, "theta": 0, "half_length": 1, "half_width": 5}])",
            test::state_at_centre(0, 0), kGoal),
        rays(4));
    sc->cast_lidar(0, {0, 0, kPi / 2}, r.data(), scratch.data());
    CHECK_THAT(r[0], WithinAbs(10.0, 1e-6));
    CHECK_THAT(
        r[3],
        WithinAbs(9.0, 1e-5));  // ray 3 points at theta + 270 deg = -x... of the car: +x world
  }
  SECTION("rotated obstacle: a diamond's vertex") {
    // Square of half side 1 turned 45 deg at (0, 5): its lowest vertex is at y = 5 - sqrt(2).
    auto sc = test::make_scenario(
        test::one_task_scene(
            R"([{"cx": 0, "cy": 5, "theta": 0.7853981633974483, "half_length": 1, "half_width": 1}])",
            test::state_at_centre(0, 0), kGoal),
        rays(4));
    sc->cast_lidar(0, {0, 0, 0}, r.data(), scratch.data());
    CHECK_THAT(r[1], WithinAbs(5.0 - std::sqrt(2.0), 1e-5));
    CHECK_THAT(r[0], WithinAbs(10.0, 1e-6));
  }
  SECTION("obstacle beyond range_max is not seen") {
    auto sc = test::make_scenario(
        test::one_task_scene(
            R"([{"cx": 10.5, "cy": 0, "theta": 0, "half_length": 0.4, "half_width": 5}])",
            test::state_at_centre(0, 0), kGoal),
        rays(4));
    sc->cast_lidar(0, {0, 0, 0}, r.data(), scratch.data());
    CHECK_THAT(r[0], WithinAbs(10.0, 1e-6));
  }
  SECTION("nearest of two obstacles on one ray") {
    auto sc = test::make_scenario(
        test::one_task_scene(
            R"([{"cx": 8, "cy": 0, "theta": 0, "half_length": 0.5, "half_width": 1},
                                 {"cx": 5, "cy": 0, "theta": 0, "half_length": 0.5, "half_width": 1}])",
            test::state_at_centre(0, 0), kGoal),
        rays(4));
    sc->cast_lidar(0, {0, 0, 0}, r.data(), scratch.data());
    CHECK_THAT(r[0], WithinAbs(4.5, 1e-5));
  }
  SECTION("the car touching an obstacle: clearance 0 on that ray") {
    auto sc = test::make_scenario(
        test::one_task_scene(
            R"([{"cx": 2.9, "cy": 0, "theta": 0, "half_length": 1, "half_width": 1}])",
            test::state_at_centre(-5, 0), kGoal),
        rays(4));
    const double mc = sc->cast_lidar(0, {0, 0, 0}, r.data(), scratch.data());
    CHECK_THAT(r[0], WithinAbs(1.9, 1e-5));
    CHECK_THAT(mc, WithinAbs(0.0, 1e-5));
  }
  SECTION("map bounds are seen by the lidar") {
    auto sc = test::make_scenario(
        test::one_task_scene("[]", test::state_at_centre(0, 0), kGoalInside,
                             R"({"xmin": -5, "ymin": -3, "xmax": 6, "ymax": 20})"),
        rays(4));
    sc->cast_lidar(0, {0, 0, 0}, r.data(), scratch.data());
    CHECK_THAT(r[0], WithinAbs(6.0, 1e-5));
    CHECK_THAT(r[1], WithinAbs(10.0, 1e-6));
    CHECK_THAT(r[2], WithinAbs(5.0, 1e-5));
    CHECK_THAT(r[3], WithinAbs(3.0, 1e-5));
  }
}

TEST_CASE("39-ray lidar in the safety corridor") {
  auto sc = test::make_scenario(nlohmann::json::parse(test::kSafetyScene));
  std::vector<float> r(39);
  std::vector<int> scratch(4);
  // Body centre at (10, 17) facing +x: walls at y = 14 and y = 20, 3 m away; corridor ends x=15.
  const double mc = sc->cast_lidar(0, {10, 17, 0}, r.data(), scratch.data());
  CHECK_THAT(r[0], WithinAbs(10.0, 1e-6));  // straight down the corridor
  for (int k = 0; k < 39; ++k) {
    const double a = 2 * kPi * k / 39, s = std::sin(a), c = std::cos(a);
    // Expected: the first of the horizontal walls y = 17 +- 3 (left block ends at x = 15).
    double expect = 10.0;
    if (std::abs(s) > 1e-9) {
      const double t = 3.0 / std::abs(s);
      if (10 + t * c <= 15.0 && t < expect) expect = t;
    }
    INFO("ray " << k);
    CHECK_THAT(r[k], WithinAbs(expect, 2e-5));
  }
  CHECK_THAT(
      mc,
      WithinAbs(2.0, 2e-3));  // the side walls, 3 m minus half width 1 (rays not exactly 90 deg)
}

TEST_CASE("collision by Box2D overlap, just before and just after contact") {
  std::vector<int> scratch(4);
  const std::string wall =
      R"([{"cx": 2.9, "cy": 0, "theta": 0, "half_length": 1, "half_width": 1}])";
  auto sc = test::make_scenario(test::one_task_scene(wall, test::state_at_centre(-5, 0), kGoal));
  // The wall's face is at x = 1.9; the car's front at cx + 1.9.
  CHECK_FALSE(sc->collides(0, {-0.001, 0, 0}, scratch.data()));
  CHECK(sc->collides(0, {0.001, 0, 0}, scratch.data()));
  CHECK_FALSE(sc->collides(0, {-5, 0, 0}, scratch.data()));

  SECTION("rotated car corner") {
    // Car turned 90 deg: its half width 1 now faces the wall.
    CHECK_FALSE(sc->collides(0, {0.899, 0, kPi / 2}, scratch.data()));
    CHECK(sc->collides(0, {0.901, 0, kPi / 2}, scratch.data()));
  }
  SECTION("rotated obstacle vertex against the car's front") {
    // Diamond (square half side 1, 45 deg) whose left vertex is at x = 3 - sqrt(2).
    auto d = test::make_scenario(test::one_task_scene(
        R"([{"cx": 3, "cy": 0, "theta": 0.7853981633974483, "half_length": 1, "half_width": 1}])",
        test::state_at_centre(-5, 0), kGoal));
    const double face = 3 - std::sqrt(2.0);
    CHECK_FALSE(d->collides(0, {face - 1.9 - 0.001, 0, 0}, scratch.data()));
    CHECK(d->collides(0, {face - 1.9 + 0.001, 0, 0}, scratch.data()));
  }
  SECTION("leaving the map bounds is a collision") {
    auto b = test::make_scenario(
        test::one_task_scene("[]", test::state_at_centre(0, 0), kGoalInside,
                             R"({"xmin": -5, "ymin": -5, "xmax": 5, "ymax": 5})"));
    CHECK_FALSE(b->collides(0, {3.09, 0, 0}, scratch.data()));
    CHECK(b->collides(0, {3.11, 0, 0}, scratch.data()));
    CHECK(b->collides(0, {0, 4.1, 0}, scratch.data()));
  }
}

TEST_CASE("car_collides agrees with the scenario's collision test") {
  const Map m{{Rect{2.9, 0, 0, 1, 1}}, std::nullopt};
  const VehicleConfig v;
  CarState s;
  s.x = -0.001 - v.centre_offset();
  CHECK_FALSE(car_collides(v, m, s));
  s.x = 0.001 - v.centre_offset();
  CHECK(car_collides(v, m, s));
}

TEST_CASE("a start pose in collision is refused when the scenario is built") {
  EnvConfig big;
  big.vehicle.length = 20;  // the dataset's start is clear for the default car, not for this one
  const auto j = test::one_task_scene(
      R"([{"cx": 10, "cy": 0, "theta": 0, "half_length": 1, "half_width": 1}])",
      test::state_at_centre(0, 0), kGoal);
  const Dataset d = dataset_from_json(j, "inline");
  CHECK_THROWS_WITH(Scenario(d, big), Catch::Contains("splits.train[0].start collides"));
}
