// Tests of env/src/generate.cpp: layout geometry (spec section 10), task distributions, clear
// starts and goals, determinism and the shipped datasets.
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "navenv/env/env.hpp"
#include "navenv/env/generate.hpp"
#include "navenv/env/polamp_import.hpp"
#include "navenv/env/scenario.hpp"
#include "reference_data.hpp"

using namespace navenv;
using Catch::Matchers::WithinAbs;

namespace {

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  REQUIRE(in.good());
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The middle of the front axle of a rear-axle state: rear + L (cos, sin), written out here
// rather than taken from the importer, so the test does not check the code with itself.
CarState front_axle(const CarState& rear, const VehicleConfig& vc = {}) {
  CarState f = rear;
  f.x = rear.x + vc.wheelbase * std::cos(rear.theta);
  f.y = rear.y + vc.wheelbase * std::sin(rear.theta);
  return f;
}

// Goal type (0-based) of the safety table whose region and heading hold `g` (a front-axle
// pose: the table's ranges are front-axle ranges, spec v1.2 section 10), or -1.
int safety_goal_type(const CarState& g) {
  struct Box {
    double x_lo, x_hi, y_lo, y_hi, theta;
  };
  const Box boxes[kSafetyGoalTypes] = {
      {4, 12, 0.5, 1.5, kPi},  {4, 12, 32.5, 33.5, kPi},      {24, 32, 0.5, 1.5, 0},
      {24, 32, 32.5, 33.5, 0}, {17.8, 18.2, 6, 12, -kPi / 2}, {17.8, 18.2, 22, 28, kPi / 2},
      {24, 32, 16.5, 17.5, 0},
  };
  for (int t = 0; t < kSafetyGoalTypes; ++t) {
    const Box& b = boxes[t];
    if (g.x >= b.x_lo && g.x <= b.x_hi && g.y >= b.y_lo && g.y <= b.y_hi && g.theta == b.theta)
      return t;
  }
  return -1;
}

void require_same_obstacles(const Map& a, const Map& b) {
  REQUIRE(a.obstacles.size() == b.obstacles.size());
  for (std::size_t k = 0; k < a.obstacles.size(); ++k) {
    CHECK(a.obstacles[k].cx == b.obstacles[k].cx);
    CHECK(a.obstacles[k].cy == b.obstacles[k].cy);
    CHECK(a.obstacles[k].theta == b.obstacles[k].theta);
    CHECK(a.obstacles[k].half_length == b.obstacles[k].half_length);
    CHECK(a.obstacles[k].half_width == b.obstacles[k].half_width);
  }
}

}  // namespace

TEST_CASE("spread_evenly gives the remainder to the first groups") {
  CHECK(spread_evenly(70, 7) == std::vector<int>(7, 10));
  CHECK(spread_evenly(35, 7) == std::vector<int>(7, 5));
  CHECK(spread_evenly(9, 7) == std::vector<int>{2, 2, 1, 1, 1, 1, 1});
  CHECK(spread_evenly(8, 7) == std::vector<int>{2, 1, 1, 1, 1, 1, 1});
  CHECK(spread_evenly(1200, 12) == std::vector<int>(12, 100));
  CHECK(spread_evenly(5, 12) == std::vector<int>{1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0});
  CHECK_THROWS_AS(spread_evenly(-1, 7), std::invalid_argument);
}

TEST_CASE("safety layout: four 14 x 10 rectangles leaving 6 m corridors") {
  const Map m = safety_map();
  CHECK_FALSE(m.bounds.has_value());
  REQUIRE(m.obstacles.size() == 4);
  const double centres[4][2] = {{8, 9}, {28, 9}, {8, 25}, {28, 25}};
  for (std::size_t k = 0; k < 4; ++k) {
    const Rect& r = m.obstacles[k];
    CHECK(r.cx == centres[k][0]);
    CHECK(r.cy == centres[k][1]);
    CHECK(r.theta == 0);
    CHECK(r.half_length == 7);
    CHECK(r.half_width == 5);
    // No rectangle reaches into the corridors x in (15, 21) and y in (14, 20).
    CHECK((r.cx + r.half_length <= 15 || r.cx - r.half_length >= 21));
    CHECK((r.cy + r.half_width <= 14 || r.cy - r.half_width >= 20));
  }
}

TEST_CASE("safety layout: the same rectangles as the reference safety/ folder", "[ref]") {
  if (!navenv::test::have_polamp_ref()) return;
  const auto imp = import_polamp(navenv::test::kPolampRef + "/safety");
  REQUIRE(imp.dataset.maps.size() == 1);
  require_same_obstacles(safety_map(), imp.dataset.maps[0]);
}

TEST_CASE("polamp12 layout: the twelve maps of the spec table") {
  // (cx, cy, half_length) per map, theta 0 and half_width 5 throughout (spec section 10).
  const std::vector<std::vector<std::array<double, 3>>> table = {
      {{20, 5, 20}, {30, 25, 10}},
      {{30, 5, 10}, {25, 25, 15}},
      {{20, 5, 20}, {5, 25, 5}, {35, 25, 5}},
      {{20, 15, 20}, {5, 35, 5}, {35, 35, 5}},
      {{15, 15, 15}, {25, 35, 15}},
      {{30, 15, 10}, {25, 35, 15}},
      {{15, 5, 15}, {25, 25, 15}},
      {{25, 15, 15}, {15, 35, 15}},
      {{20, 15, 20}, {30, 35, 10}},
      {{20, 15, 20}, {10, 35, 10}},
      {{20, 5, 20}, {10, 25, 10}},
      {{25, 5, 15}, {15, 25, 15}},
  };
  const bool bounds = GENERATE(false, true);
  const std::vector<Map> maps = polamp12_maps(bounds);
  REQUIRE(maps.size() == 12);
  for (std::size_t m = 0; m < 12; ++m) {
    INFO("map " << m);
    REQUIRE(maps[m].obstacles.size() == table[m].size());
    for (std::size_t k = 0; k < table[m].size(); ++k) {
      const Rect& r = maps[m].obstacles[k];
      CHECK(r.cx == table[m][k][0]);
      CHECK(r.cy == table[m][k][1]);
      CHECK(r.half_length == table[m][k][2]);
      CHECK(r.half_width == 5);
      CHECK(r.theta == 0);
      // Inside the 40 x 40 square.
      CHECK(r.cx - r.half_length >= 0);
      CHECK(r.cx + r.half_length <= 40);
      CHECK(r.cy - r.half_width >= 0);
      CHECK(r.cy + r.half_width <= 40);
    }
    REQUIRE(maps[m].bounds.has_value() == bounds);
    if (bounds) {
      CHECK(maps[m].bounds->xmin == 0);
      CHECK(maps[m].bounds->ymin == 0);
      CHECK(maps[m].bounds->xmax == 40);
      CHECK(maps[m].bounds->ymax == 40);
    }
  }
}

TEST_CASE("polamp12 layout: the same rectangles as the reference maps/ folder", "[ref]") {
  if (!navenv::test::have_polamp_ref()) return;
  const auto imp = import_polamp(navenv::test::kPolampRef + "/maps");
  const std::vector<Map> maps = polamp12_maps(false);
  REQUIRE(imp.dataset.maps.size() == 12);
  for (std::size_t m = 0; m < 12; ++m) require_same_obstacles(maps[m], imp.dataset.maps[m]);
}

TEST_CASE("every reference maps/ start passes the creep check that v3 starts must pass", "[ref]") {
  if (!navenv::test::have_polamp_ref()) return;
  const auto imp = import_polamp(navenv::test::kPolampRef + "/maps");
  const VehicleConfig vc;
  int tasks = 0;
  for (const Split split : {Split::train, Split::val})
    for (const Task& t : imp.dataset.tasks(split)) {
      INFO(split_name(split) << " task on map " << t.map);
      CHECK(start_can_creep(vc, imp.dataset.maps[static_cast<std::size_t>(t.map)], t.start));
      ++tasks;
    }
  CHECK(tasks == 1200);  // 100 training tasks per map; the folder has no val files
}

TEST_CASE("safety tasks: start row, seven goal types grouped in order, all clear") {
  GenerateOptions opt;
  opt.layout = Layout::safety;
  opt.seed = 7;
  const auto [n_train, n_val] = GENERATE(std::pair{70, 35}, std::pair{9, 3}, std::pair{1, 0});
  opt.train = n_train;
  opt.val = n_val;
  const Dataset d = generate_dataset(opt);
  CHECK(d.name == "safety");
  CHECK(d.provenance == "navenv-dataset generate --layout safety --seed 7 --train " +
                            std::to_string(n_train) + " --val " + std::to_string(n_val));
  REQUIRE(d.maps.size() == 1);
  REQUIRE(d.train.size() == static_cast<std::size_t>(n_train));
  REQUIRE(d.val.size() == static_cast<std::size_t>(n_val));
  const VehicleConfig vc;
  for (const Split split : {Split::train, Split::val}) {
    const auto& tasks = d.tasks(split);
    std::vector<int> per_type(kSafetyGoalTypes, 0);
    int previous_type = 0;
    for (std::size_t i = 0; i < tasks.size(); ++i) {
      INFO(split_name(split) << " task " << i);
      const Task& t = tasks[i];
      CHECK(t.map == 0);
      // The start row is a front-axle row: the rear axle is L = 2.5 m behind it.
      CHECK(t.start.x >= 4 - vc.wheelbase);
      CHECK(t.start.x <= 12 - vc.wheelbase);
      CHECK(t.start.y == 17);
      CHECK(t.start.theta == 0);
      CHECK(t.start.v == 0);
      CHECK(t.start.gamma == 0);
      CHECK(t.goal.v == 0);
      CHECK(t.goal.gamma == 0);
      const int type = safety_goal_type(front_axle(t.goal));
      REQUIRE(type >= 0);
      CHECK(type >= previous_type);  // grouped by type, in table order
      previous_type = type;
      ++per_type[static_cast<std::size_t>(type)];
      CHECK_FALSE(car_collides(vc, d.maps[0], t.start));
      CHECK_FALSE(car_collides(vc, d.maps[0], t.goal));
    }
    CHECK(per_type == spread_evenly(static_cast<int>(tasks.size()), kSafetyGoalTypes));
  }
}

TEST_CASE("safety tasks: the front axle lies in the spec's ranges, the rear axle L behind it") {
  // Spec v1.2 section 10: the layout's (x, y) ranges are front-axle ranges. Dataset version 2;
  // version 1 put the rear axle in them, 2.5 m ahead of where the reference puts its cars.
  const Dataset d = generate_dataset(GenerateOptions{Layout::safety, 2023, 700, 35, false});
  CHECK(d.version == 2);
  const VehicleConfig vc;
  REQUIRE(vc.wheelbase == 2.5);
  for (const Split split : {Split::train, Split::val}) {
    const auto& tasks = d.tasks(split);
    const std::vector<int> per_type =
        spread_evenly(static_cast<int>(tasks.size()), kSafetyGoalTypes);
    std::size_t i = 0;
    for (int type = 0; type < kSafetyGoalTypes; ++type)
      for (int k = 0; k < per_type[static_cast<std::size_t>(type)]; ++k, ++i) {
        INFO(split_name(split) << " task " << i << ", goal type " << type + 1);
        const Task& t = tasks[i];
        const CarState sf = front_axle(t.start, vc), gf = front_axle(t.goal, vc);
        CHECK(sf.x >= 4);
        CHECK(sf.x <= 12);
        CHECK(sf.y == 17);
        CHECK(sf.theta == 0);
        CHECK(safety_goal_type(gf) == type);
        // The rear axle is 2.5 m behind along the heading: start x and goal types 1-4 and 7 in
        // x, types 5 and 6 in y.
        CHECK_THAT(t.start.x, WithinAbs(sf.x - 2.5, 1e-12));
        CHECK_THAT(std::hypot(gf.x - t.goal.x, gf.y - t.goal.y), WithinAbs(2.5, 1e-12));
        CHECK_FALSE(car_collides(vc, d.maps[0], t.start));
        CHECK_FALSE(car_collides(vc, d.maps[0], t.goal));
      }
    CHECK(i == tasks.size());
  }
}

TEST_CASE("reference safety/ tasks: their front axles lie in the generator's ranges", "[ref]") {
  // The importer converts the files' front axles to the rear axle; front_axle undoes it, and the
  // result must fall in the ranges the generator draws from (the start row and some goal type).
  if (!navenv::test::have_polamp_ref()) return;
  const auto imp = import_polamp(navenv::test::kPolampRef + "/safety");
  REQUIRE(imp.dataset.train.size() == 70);
  for (const Task& t : imp.dataset.train) {
    const CarState sf = front_axle(t.start), gf = front_axle(t.goal);
    INFO("start front axle " << sf.x << ", " << sf.y << ", goal front axle " << gf.x << ", " << gf.y
                             << ", " << gf.theta);
    CHECK(sf.x >= 4);
    CHECK(sf.x <= 12);
    CHECK_THAT(sf.y, WithinAbs(17, 1e-12));
    CHECK(safety_goal_type(gf) >= 0);
  }
}

TEST_CASE("safety 70/35: ten and five tasks of each goal type") {
  const Dataset d = generate_dataset(GenerateOptions{Layout::safety, 1, 70, 35, false});
  std::vector<int> train(kSafetyGoalTypes, 0), val(kSafetyGoalTypes, 0);
  for (const Task& t : d.train)
    ++train[static_cast<std::size_t>(safety_goal_type(front_axle(t.goal)))];
  for (const Task& t : d.val) ++val[static_cast<std::size_t>(safety_goal_type(front_axle(t.goal)))];
  CHECK(train == std::vector<int>(kSafetyGoalTypes, 10));
  CHECK(val == std::vector<int>(kSafetyGoalTypes, 5));
}

TEST_CASE("polamp12 tasks: front-axle grid, headings off the line, even over maps, all clear") {
  const bool bounds = GENERATE(false, true);
  GenerateOptions opt{Layout::polamp12, 11, 1200, 240, bounds};
  const Dataset d = generate_dataset(opt);
  CHECK(d.name == "polamp12");
  CHECK(d.version == 3);  // v1 drew uniform headings at the rear axle; v2 had no creep check
  CHECK(d.provenance == std::string("navenv-dataset generate --layout polamp12 --seed 11 --train "
                                    "1200 --val 240") +
                            (bounds ? " --bounds" : ""));
  REQUIRE(d.maps.size() == 12);
  const VehicleConfig vc;
  std::set<long> steer_degrees, goal_kmh;
  std::vector<double> distances;
  int negative_headings = 0, lattice_goals = 0, arc_like = 0, tasks_seen = 0;
  std::set<long> start_offsets, goal_offsets;
  for (const Split split : {Split::train, Split::val}) {
    const auto& tasks = d.tasks(split);
    std::vector<int> per_map(12, 0);
    int previous_map = 0;
    for (std::size_t i = 0; i < tasks.size(); ++i) {
      INFO(split_name(split) << " task " << i);
      const Task& t = tasks[i];
      REQUIRE(t.map >= 0);
      REQUIRE(t.map < 12);
      CHECK(t.map >= previous_map);  // map 0's tasks first, in map order
      previous_map = t.map;
      ++per_map[static_cast<std::size_t>(t.map)];
      // The reference files' rule holds for the front axle, from which the tasks were moved.
      const double L = vc.wheelbase;
      const CarState fs{t.start.x + L * std::cos(t.start.theta),
                        t.start.y + L * std::sin(t.start.theta), t.start.theta, 0, 0};
      const CarState fg{t.goal.x + L * std::cos(t.goal.theta),
                        t.goal.y + L * std::sin(t.goal.theta), t.goal.theta, 0, 0};
      for (const double c : {fs.x, fs.y, fg.x, fg.y}) {
        CHECK_THAT(c, WithinAbs(std::round(c), 1e-9));
        CHECK(c >= 3 - 1e-9);
        CHECK(c <= 37 + 1e-9);
      }
      const double fgx = std::round(fg.x), fgy = std::round(fg.y);
      lattice_goals += std::fmod(fgx, 5) == 0 && std::fmod(fgy, 5) == 0 && fgx <= 30 && fgy <= 30;
      // Both headings a whole number of 5-degree steps within +-50 deg of the start-goal line.
      const double line =
          std::atan2(std::round(fg.y) - std::round(fs.y), std::round(fg.x) - std::round(fs.x));
      long steps[2] = {0, 0};
      for (int k = 0; k < 2; ++k) {
        const double off = wrap_angle((k == 0 ? t.start.theta : t.goal.theta) - line) * 180 / kPi;
        CHECK_THAT(off, WithinAbs(5 * std::round(off / 5), 1e-9));
        CHECK(std::abs(off) <= 50 + 1e-9);
        steps[k] = std::lround(off / 5);
      }
      CHECK(std::abs(steps[1] - steps[0]) <= 15);  // heading change within +-75 deg
      start_offsets.insert(steps[0]);
      goal_offsets.insert(steps[1]);
      arc_like += std::abs(steps[0] + steps[1]) <= 3;
      ++tasks_seen;
      for (const double h : {t.start.theta, t.goal.theta}) {
        CHECK(h > -kPi);
        CHECK(h <= kPi);
        negative_headings += h < 0;
      }
      CHECK(t.start.v == 0);
      const double deg = t.start.gamma * 180.0 / kPi;
      CHECK_THAT(deg, WithinAbs(std::round(deg), 1e-9));
      CHECK(std::abs(deg) <= 10 + 1e-9);
      steer_degrees.insert(std::lround(deg));
      const double kmh = t.goal.v * 3.6;
      CHECK_THAT(kmh, WithinAbs(std::round(kmh), 1e-9));
      CHECK(kmh >= 0);
      CHECK(kmh <= 10 + 1e-9);
      CHECK(t.goal.v <= vc.v_max);
      goal_kmh.insert(std::lround(kmh));
      CHECK(t.goal.gamma == 0);
      const double dist = std::hypot(fg.x - fs.x, fg.y - fs.y);  // front axles
      CHECK(dist >= 10 - 1e-9);
      CHECK(dist <= 37 + 1e-9);
      distances.push_back(dist);
      const Map& map = d.maps[static_cast<std::size_t>(t.map)];
      CHECK_FALSE(car_collides(vc, map, t.start));
      CHECK_FALSE(car_collides(vc, map, t.goal));
      CHECK(start_can_creep(vc, map, t.start));
    }
    CHECK(per_map == std::vector<int>(12, split == Split::train ? 100 : 20));
  }
  // The draws cover their ranges: all 21 steering angles, all 11 goal speeds, both signs.
  CHECK(steer_degrees.size() == 21);
  CHECK(goal_kmh.size() == 11);
  CHECK(negative_headings > 1000);
  CHECK(negative_headings < 1880);
  CHECK(start_offsets.size() == 21);
  CHECK(goal_offsets.size() == 21);
  // Reference maps/: 42 % of the goals on the 5 m lattice, 55 % of the tasks arc-like.
  CHECK(lattice_goals > 0.35 * tasks_seen);
  CHECK(lattice_goals < 0.50 * tasks_seen);
  CHECK(arc_like > 0.45 * tasks_seen);
  CHECK(arc_like < 0.65 * tasks_seen);
  // Spec: reference start-goal distances have a median of about 20 m.
  std::nth_element(distances.begin(), distances.begin() + static_cast<long>(distances.size() / 2),
                   distances.end());
  const double median = distances[distances.size() / 2];
  CHECK(median > 16);
  CHECK(median < 24);
}

TEST_CASE("start_can_creep: a car facing a wall a few cm away cannot, one with room can") {
  const VehicleConfig vc;
  Map map;
  map.obstacles.push_back(Rect{20, 20, 0, 5, 5});     // x in [15, 25]
  const double front = vc.length - vc.rear_overhang;  // rear axle to the front bumper
  // Facing the wall square on, the front bumper `gap` metres from it.
  const auto facing = [&](double gap) { return CarState{15 - gap - front, 20, 0, 0, 0}; };
  REQUIRE_FALSE(car_collides(vc, map, facing(0.05)));
  CHECK_FALSE(start_can_creep(vc, map, facing(0.05)));
  CHECK_FALSE(start_can_creep(vc, map, facing(0.25)));  // the straight creep covers 0.3 m
  CHECK(start_can_creep(vc, map, facing(0.35)));
  // The same place turned away from the wall.
  const CarState away{15 - 0.05 - vc.rear_overhang - 1e-3, 20, kPi, 0, 0};
  REQUIRE_FALSE(car_collides(vc, map, away));
  CHECK(start_can_creep(vc, map, away));
  // Bounds count as a wall: the car's nose 5 cm from xmax.
  Map open;
  open.bounds = Bounds{0, 0, 40, 40};
  const CarState at_edge{40 - 0.05 - front, 20, 0, 0, 0};
  REQUIRE_FALSE(car_collides(vc, open, at_edge));
  CHECK_FALSE(start_can_creep(vc, open, at_edge));
  CHECK(start_can_creep(vc, open, CarState{20, 20, 0, 0, 0}));
}

TEST_CASE("generation is deterministic: same seed same bytes, other seed other bytes") {
  const Layout layout = GENERATE(Layout::safety, Layout::polamp12);
  GenerateOptions opt;
  opt.layout = layout;
  opt.seed = 42;
  opt.train = 140;
  opt.val = 28;
  const std::string a = dataset_to_string(generate_dataset(opt));
  const std::string b = dataset_to_string(generate_dataset(opt));
  CHECK(a == b);
  GenerateOptions other = opt;
  other.seed = 43;
  CHECK(dataset_to_string(generate_dataset(other)) != a);

  SECTION("train and val come from separate streams") {
    GenerateOptions more_val = opt;
    more_val.val = 56;
    const Dataset d1 = generate_dataset(opt), d2 = generate_dataset(more_val);
    REQUIRE(d1.train.size() == d2.train.size());
    for (std::size_t i = 0; i < d1.train.size(); ++i) {
      CHECK(d1.train[i].start.x == d2.train[i].start.x);
      CHECK(d1.train[i].goal.x == d2.train[i].goal.x);
      CHECK(d1.train[i].goal.y == d2.train[i].goal.y);
    }
  }
}

TEST_CASE("a generated dataset survives save, load and validation unchanged") {
  const Layout layout = GENERATE(Layout::safety, Layout::polamp12);
  const Dataset d = generate_dataset(GenerateOptions{layout, 5, 24, 12, false});
  const std::string text = dataset_to_string(d);
  const Dataset back = dataset_from_json(nlohmann::json::parse(text), "generated");
  CHECK(dataset_to_string(back) == text);
  CHECK(dataset_hash(back) == dataset_hash(d));
}

TEST_CASE("the shipped datasets regenerate to the same bytes from their recorded command") {
  const std::string file = GENERATE(as<std::string>{}, "safety", "safety700", "polamp12",
                                    "safety-dynamic", "polamp12-dynamic");
  const std::string path = std::string(NAVENV_SOURCE_DIR) + "/datasets/" + file + ".json";
  INFO(path);
  const std::string shipped = read_file(path);
  const Dataset d = load_dataset(path);
  // The layout's name.
  CHECK(d.name == (file == "safety700" ? "safety" : file));
  if (file == "safety") {
    CHECK(d.train.size() == 70);
    CHECK(d.val.size() == 35);
  } else if (file == "safety700" || file == "safety-dynamic") {
    CHECK(d.train.size() == 700);
    CHECK(d.val.size() == 35);
  } else {
    CHECK(d.train.size() == 1200);
    CHECK(d.val.size() == 240);
  }
  // The provenance is "navenv-dataset generate --layout L --seed S --train N --val M" then
  // [--bounds] [--moving-min A --moving-max B].
  std::istringstream words(d.provenance);
  std::string program, command, layout_flag, layout, seed_flag, train_flag, val_flag, rest;
  std::uint64_t seed = 0;
  int n_train = 0, n_val = 0;
  words >> program >> command >> layout_flag >> layout >> seed_flag >> seed >> train_flag >>
      n_train >> val_flag >> n_val;
  REQUIRE(words);
  REQUIRE(program == "navenv-dataset");
  REQUIRE(command == "generate");
  REQUIRE(layout_flag == "--layout");
  REQUIRE(seed_flag == "--seed");
  REQUIRE(train_flag == "--train");
  REQUIRE(val_flag == "--val");
  GenerateOptions opt;
  opt.layout = parse_layout(layout);
  opt.seed = seed;
  opt.train = n_train;
  opt.val = n_val;
  while (words >> rest) {
    if (rest == "--bounds") {
      opt.bounds = true;
    } else if (rest == "--moving-min") {
      REQUIRE(words >> opt.moving_min);
    } else if (rest == "--moving-max") {
      REQUIRE(words >> opt.moving_max);
    } else {
      FAIL("unexpected provenance word " << rest);
    }
  }
  CHECK(generate_command(opt) == d.provenance);
  CHECK(dataset_to_string(generate_dataset(opt)) == shipped);

  SECTION("the seed in scripts/make_datasets.sh is the recorded one") {
    const std::string script =
        read_file(std::string(NAVENV_SOURCE_DIR) + "/scripts/make_datasets.sh");
    CHECK(script.find(d.provenance.substr(std::string("navenv-dataset ").size())) !=
          std::string::npos);
  }
}

TEST_CASE("safety700 has the val split of safety and ten times its training tasks") {
  const std::string dir = std::string(NAVENV_SOURCE_DIR) + "/datasets/";
  const auto splits = [&](const std::string& f) {
    return nlohmann::json::parse(dataset_to_string(load_dataset(dir + f))).at("splits");
  };
  const auto small = splits("safety.json"), big = splits("safety700.json");
  CHECK(big.at("val") == small.at("val"));
  CHECK(big.at("train").size() == 10 * small.at("train").size());
  CHECK(big.at("train") != small.at("train"));
}

TEST_CASE("bad generator options are refused") {
  CHECK_THROWS_WITH(generate_dataset(GenerateOptions{Layout::safety, 1, 0, 35, false}),
                    Catch::Contains("--train must be at least 1"));
  CHECK_THROWS_WITH(generate_dataset(GenerateOptions{Layout::safety, 1, 70, -1, false}),
                    Catch::Contains("--val must be at least 0"));
  CHECK_THROWS_WITH(generate_dataset(GenerateOptions{Layout::safety, 1, 70, 35, true}),
                    Catch::Contains("polamp12 layout only"));
  CHECK_THROWS_WITH(parse_layout("maze"), Catch::Contains("unknown layout 'maze'"));
  CHECK(parse_layout("safety") == Layout::safety);
  CHECK(parse_layout("polamp12") == Layout::polamp12);
  CHECK(parse_layout("safety-dynamic") == Layout::safety_dynamic);
  CHECK(parse_layout("polamp12-dynamic") == Layout::polamp12_dynamic);
  CHECK_THROWS_WITH(generate_dataset(GenerateOptions{Layout::safety_dynamic, 1, 70, 35, true}),
                    Catch::Contains("polamp12 layout only"));
  CHECK_NOTHROW(generate_dataset(GenerateOptions{Layout::polamp12_dynamic, 1, 12, 0, true}));
}

// ---- Moving obstacles of the dynamic layouts ----

namespace {

// Exact overlap of two rectangles by the separating-axis theorem, written out here (the
// generator uses the Box2D test): overlapping when no axis of either separates them by more
// than `margin` (a touching pair counts as overlapping, as Box2D's skin does).
bool rects_overlap(const Rect& a, const Rect& b, double margin = 1e-6) {
  const auto corners = [](const Rect& r) {
    const double c = std::cos(r.theta), s = std::sin(r.theta);
    std::array<std::array<double, 2>, 4> p{};
    const double sx[4] = {1, 1, -1, -1}, sy[4] = {1, -1, -1, 1};
    for (int i = 0; i < 4; ++i) {
      p[i][0] = r.cx + sx[i] * r.half_length * c - sy[i] * r.half_width * s;
      p[i][1] = r.cy + sx[i] * r.half_length * s + sy[i] * r.half_width * c;
    }
    return p;
  };
  const auto pa = corners(a), pb = corners(b);
  for (const Rect* r : {&a, &b}) {
    for (const double ang : {r->theta, r->theta + kPi / 2}) {
      const double ux = std::cos(ang), uy = std::sin(ang);
      double amin = 1e300, amax = -1e300, bmin = 1e300, bmax = -1e300;
      for (int i = 0; i < 4; ++i) {
        const double qa = pa[i][0] * ux + pa[i][1] * uy, qb = pb[i][0] * ux + pb[i][1] * uy;
        amin = std::min(amin, qa);
        amax = std::max(amax, qa);
        bmin = std::min(bmin, qb);
        bmax = std::max(bmax, qb);
      }
      if (amax < bmin - margin || bmax < amin - margin) return false;
    }
  }
  return true;
}

// The car rectangle of a rear-axle state, from the vehicle's numbers.
Rect car_rect(const CarState& s, const VehicleConfig& vc = {}) {
  const double off = 0.5 * vc.length - vc.rear_overhang;
  return Rect{s.x + off * std::cos(s.theta), s.y + off * std::sin(s.theta), s.theta,
              0.5 * vc.length, 0.5 * vc.width};
}

// Checks the generator's mover rules on every task of `tasks` independently of mover_fits.
void require_mover_rules(const Dataset& d, const std::vector<Task>& tasks, int lo, int hi) {
  const VehicleConfig vc;
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    const Task& t = tasks[i];
    INFO("task " << i);
    REQUIRE(static_cast<int>(t.moving.size()) >= lo);
    REQUIRE(static_cast<int>(t.moving.size()) <= hi);
    const Map& map = d.maps[static_cast<std::size_t>(t.map)];
    std::vector<std::vector<MoverState>> paths;
    for (const MovingObstacle& m : t.moving) {
      CHECK(m.half_length == 2.0);
      CHECK(m.half_width == 0.9);
      CHECK(m.v >= 0.5);
      CHECK(m.v <= 1.5);
      paths.push_back(mover_trajectory(m, 250, vc.dt));
    }
    const Rect start = car_rect(t.start), goal = car_rect(t.goal);
    for (std::size_t j = 0; j < t.moving.size(); ++j) {
      INFO("mover " << j);
      for (int k = 0; k <= 250; ++k) {
        const Rect r = mover_rect(t.moving[j], paths[j][static_cast<std::size_t>(k)]);
        for (const Rect& o : map.obstacles) REQUIRE_FALSE(rects_overlap(r, o));
        if (map.bounds) {
          const double ex = std::abs(r.half_length * std::cos(r.theta)) +
                            std::abs(r.half_width * std::sin(r.theta));
          const double ey = std::abs(r.half_length * std::sin(r.theta)) +
                            std::abs(r.half_width * std::cos(r.theta));
          REQUIRE(r.cx - ex >= map.bounds->xmin);
          REQUIRE(r.cx + ex <= map.bounds->xmax);
          REQUIRE(r.cy - ey >= map.bounds->ymin);
          REQUIRE(r.cy + ey <= map.bounds->ymax);
        }
        REQUIRE_FALSE(rects_overlap(r, goal));
        if (k > 30) continue;
        REQUIRE_FALSE(rects_overlap(r, start));
        for (std::size_t o = 0; o < j; ++o)
          REQUIRE_FALSE(
              rects_overlap(r, mover_rect(t.moving[o], paths[o][static_cast<std::size_t>(k)])));
      }
    }
  }
}

}  // namespace

TEST_CASE("safety-dynamic: safety's tasks, 1..3 movers each, all rules hold") {
  GenerateOptions opt;
  opt.layout = Layout::safety_dynamic;
  opt.seed = 2023;
  opt.train = 140;
  opt.val = 35;
  const Dataset d = generate_dataset(opt);
  GenerateOptions st = opt;
  st.layout = Layout::safety;
  const Dataset s = generate_dataset(st);
  CHECK(d.name == "safety-dynamic");
  REQUIRE(d.maps.size() == 1);
  require_same_obstacles(d.maps[0], s.maps[0]);
  for (Split sp : {Split::train, Split::val}) {
    const auto& a = d.tasks(sp);
    const auto& b = s.tasks(sp);
    REQUIRE(a.size() == b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      CHECK(a[i].start.x == b[i].start.x);
      CHECK(a[i].start.y == b[i].start.y);
      CHECK(a[i].start.theta == b[i].start.theta);
      CHECK(a[i].goal.x == b[i].goal.x);
      CHECK(a[i].goal.y == b[i].goal.y);
      CHECK(a[i].goal.theta == b[i].goal.theta);
    }
    require_mover_rules(d, a, 1, 3);
  }
  // Every count and every kind occurs (kinds told apart by their motion and lane).
  std::set<std::size_t> counts;
  int cross = 0, oncoming = 0, outer = 0;
  for (const Task& t : d.train) {
    counts.insert(t.moving.size());
    for (const MovingObstacle& m : t.moving) {
      if (m.motion == Motion::shuttle) {
        ++cross;
        CHECK((m.x == 16.6 || m.x == 19.4));
      } else if (m.y == 19.0) {
        ++oncoming;
        CHECK(m.path.back().x == -12);
      } else {
        ++outer;
        CHECK((m.y == 1.0 || m.y == 33.0));
      }
    }
  }
  CHECK(counts == std::set<std::size_t>{1, 2, 3});
  CHECK(cross > 0);
  CHECK(oncoming > 0);
  CHECK(outer > 0);
  // Written as format version 2, and read back unchanged.
  const std::string text = dataset_to_string(d);
  CHECK(nlohmann::json::parse(text).at("format_version") == 2);
  CHECK(dataset_to_string(dataset_from_json(nlohmann::json::parse(text), "generated")) == text);
}

TEST_CASE("polamp12-dynamic: polamp12's tasks, 1..3 movers each, all rules hold") {
  const bool bounds = GENERATE(false, true);
  GenerateOptions opt;
  opt.layout = Layout::polamp12_dynamic;
  opt.seed = 2023;
  opt.train = 240;
  opt.val = 48;
  opt.bounds = bounds;
  const Dataset d = generate_dataset(opt);
  GenerateOptions st = opt;
  st.layout = Layout::polamp12;
  const Dataset s = generate_dataset(st);
  CHECK(d.name == "polamp12-dynamic");
  REQUIRE(d.maps.size() == 12);
  for (std::size_t m = 0; m < d.maps.size(); ++m) {
    require_same_obstacles(d.maps[m], s.maps[m]);
    CHECK(d.maps[m].bounds.has_value() == bounds);
  }
  for (Split sp : {Split::train, Split::val}) {
    const auto& a = d.tasks(sp);
    const auto& b = s.tasks(sp);
    REQUIRE(a.size() == b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      CHECK(a[i].map == b[i].map);
      CHECK(a[i].start.x == b[i].start.x);
      CHECK(a[i].start.y == b[i].start.y);
      CHECK(a[i].start.theta == b[i].start.theta);
      CHECK(a[i].start.gamma == b[i].start.gamma);
      CHECK(a[i].goal.x == b[i].goal.x);
      CHECK(a[i].goal.y == b[i].goal.y);
      CHECK(a[i].goal.theta == b[i].goal.theta);
      CHECK(a[i].goal.v == b[i].goal.v);
    }
    require_mover_rules(d, a, 1, 3);
  }
  int shuttles = 0, crossings = 0;
  for (const Task& t : d.train) {
    for (const MovingObstacle& m : t.moving) {
      if (m.motion == Motion::shuttle) {
        ++shuttles;
        // Along an axis, 8 to 20 m.
        const double dx = m.path[0].x - m.x, dy = m.path[0].y - m.y;
        CHECK((dx == 0 || dy == 0));
        CHECK(std::hypot(dx, dy) >= 8 - 1e-9);
        CHECK(std::hypot(dx, dy) <= 20 + 1e-9);
      } else {
        ++crossings;
        REQUIRE(m.motion == Motion::waypoints);
        REQUIRE(m.path.size() == 1);
        // The two ends lie on either side of the start-goal line.
        const double lx = t.goal.x - t.start.x, ly = t.goal.y - t.start.y;
        const double s0 = lx * (m.y - t.start.y) - ly * (m.x - t.start.x);
        const double s1 = lx * (m.path[0].y - t.start.y) - ly * (m.path[0].x - t.start.x);
        CHECK(s0 * s1 < 0);
      }
    }
  }
  CHECK(shuttles > 0);
  CHECK(crossings > 0);
}

TEST_CASE("dynamic layouts: deterministic, the count options give the counts asked") {
  GenerateOptions opt;
  opt.layout = GENERATE(Layout::safety_dynamic, Layout::polamp12_dynamic);
  opt.seed = 7;
  opt.train = 35;
  opt.val = 14;
  const std::string a = dataset_to_string(generate_dataset(opt));
  CHECK(dataset_to_string(generate_dataset(opt)) == a);
  GenerateOptions other = opt;
  other.seed = 8;
  CHECK(dataset_to_string(generate_dataset(other)) != a);
  const int n = GENERATE(0, 1, 2, 4);
  opt.moving_min = opt.moving_max = n;
  const Dataset d = generate_dataset(opt);
  for (Split sp : {Split::train, Split::val})
    for (const Task& t : d.tasks(sp)) CHECK(static_cast<int>(t.moving.size()) == n);
  CHECK(d.provenance.find("--moving-min " + std::to_string(n) + " --moving-max " +
                          std::to_string(n)) != std::string::npos);
}

TEST_CASE("bad moving-obstacle counts are refused, naming the flag") {
  GenerateOptions opt;
  opt.layout = Layout::safety_dynamic;
  opt.moving_min = -1;
  CHECK_THROWS_WITH(generate_dataset(opt), Catch::Contains("--moving-min"));
  opt.moving_min = 3;
  opt.moving_max = 2;
  CHECK_THROWS_WITH(generate_dataset(opt), Catch::Contains("--moving-max"));
  opt.moving_min = 1;
  opt.moving_max = kMaxMovingPerTask + 1;
  CHECK_THROWS_WITH(generate_dataset(opt), Catch::Contains("--moving-max"));
  opt.moving_min = kMaxMovingPerTask + 1;
  CHECK_THROWS_WITH(generate_dataset(opt), Catch::Contains("--moving-min"));
  GenerateOptions st;
  st.moving_max = 2;
  CHECK_THROWS_WITH(generate_dataset(st), Catch::Contains("dynamic layouts only"));
  CHECK_THROWS_AS(generate_dataset(st), std::invalid_argument);
}
