#include "navenv/env/generate.hpp"

#include <array>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>

#include "navenv/env/env.hpp"
#include "navenv/env/polamp_import.hpp"
#include "navenv/env/scenario.hpp"
#include "navenv/util/rng.hpp"

namespace navenv {

namespace {

// Rejection sampling gives up after this many draws for one task (the layouts need a few).
constexpr int kMaxAttempts = 100000;

// Train and val draw from separate streams of the seed, and so do their redraws of a start
// the car cannot leave (below): the other tasks stay those the stream gave before the rule.
constexpr std::uint64_t kTrainStream = 0;
constexpr std::uint64_t kValStream = 1;
constexpr std::uint64_t kTrainRedrawStream = 2;
constexpr std::uint64_t kValRedrawStream = 3;

// A goal region of the safety layout: x and y ranges and a fixed heading.
struct GoalType {
  double x_lo, x_hi, y_lo, y_hi, theta;
};

constexpr std::array<GoalType, kSafetyGoalTypes> kSafetyGoals{{
    {4, 12, 0.5, 1.5, kPi},
    {4, 12, 32.5, 33.5, kPi},
    {24, 32, 0.5, 1.5, 0},
    {24, 32, 32.5, 33.5, 0},
    {17.8, 18.2, 6, 12, -kPi / 2},
    {17.8, 18.2, 22, 28, kPi / 2},
    {24, 32, 16.5, 17.5, 0},
}};

// (cx, cy, half_length) of each polamp12 rectangle; all have theta 0 and half_width 5.
struct Block {
  double cx, cy, half_length;
};
const std::vector<std::vector<Block>>& polamp12_blocks() {
  static const std::vector<std::vector<Block>> blocks{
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
  return blocks;
}

// Uniform integer in [lo, hi].
int uniform_int_i(Rng& rng, int lo, int hi) {
  return lo + static_cast<int>(rng.below(static_cast<std::uint64_t>(hi - lo + 1)));
}

// Uniform integer in [lo, hi] as a double.
double uniform_int(Rng& rng, int lo, int hi) {
  return static_cast<double>(uniform_int_i(rng, lo, hi));
}

bool clear(const VehicleConfig& vc, const Map& map, const CarState& s) {
  return !car_collides(vc, map, s);
}

[[noreturn]] void give_up(const char* layout, const char* split, int index) {
  throw std::runtime_error(std::string("generate ") + layout + ": no clear task found for " +
                           split + " task " + std::to_string(index) + " after " +
                           std::to_string(kMaxAttempts) + " draws");
}

std::vector<Task> safety_tasks(const Map& map, int n, Rng& rng, const char* split) {
  const VehicleConfig vc;
  std::vector<Task> tasks;
  tasks.reserve(static_cast<std::size_t>(n));
  const std::vector<int> per_type = spread_evenly(n, kSafetyGoalTypes);
  for (int type = 0; type < kSafetyGoalTypes; ++type) {
    const GoalType& g = kSafetyGoals[static_cast<std::size_t>(type)];
    for (int i = 0; i < per_type[static_cast<std::size_t>(type)]; ++i) {
      bool placed = false;
      for (int attempt = 0; attempt < kMaxAttempts && !placed; ++attempt) {
        // The layout's ranges are front-axle ranges (spec v1.2 section 10), as in the
        // reference safety/ files: draw the front axle, move it to the rear axle as the
        // importer does, and check the car there.
        const CarState start_front{rng.uniform(4, 12), 17, 0, 0, 0};
        CarState goal_front;
        goal_front.x = rng.uniform(g.x_lo, g.x_hi);
        goal_front.y = rng.uniform(g.y_lo, g.y_hi);
        goal_front.theta = g.theta;
        Task t;
        t.map = 0;
        t.start = polamp_to_rear_axle(start_front, vc);
        t.goal = polamp_to_rear_axle(goal_front, vc);
        if (clear(vc, map, t.start) && clear(vc, map, t.goal)) {
          tasks.push_back(t);
          placed = true;
        }
      }
      if (!placed) give_up("safety", split, static_cast<int>(tasks.size()));
    }
  }
  return tasks;
}

// polamp12 draws as the reference maps/ files do (measured in docs/datasets.md): front-axle
// points, headings a whole number of 5-degree steps off the start-goal line.
constexpr double kHeadingStep = 5 * kPi / 180;
constexpr int kMaxHeadingChange = 15;  // steps: goal - start heading within +-75 deg
constexpr int kMaxOffsetSum = 20;      // steps: each offset within +-50 deg, so |sum| <= 100 deg
constexpr int kArcOffsetSum = 3;       // steps: |start + goal offset| <= 15 deg, an arc-like task
constexpr double kArcShare = 0.35;     // share of tasks drawn arc-like
constexpr double kLatticeGoalShare = 0.45;  // goals drawn on the 5 m lattice {5, ..., 30}^2

// Uniform integer in {-top, -top + 2, ..., top}.
int uniform_same_parity(Rng& rng, int top) {
  return -top + 2 * static_cast<int>(rng.below(static_cast<std::uint64_t>(top + 1)));
}

// Start and goal heading offsets from the line, in steps. The heading change d is uniform; the
// offsets' sum a (same parity as d) is uniform over what keeps both within +-50 deg, or with
// probability kArcShare within +-15 deg: the reference's excess of arc-like tasks.
void draw_offsets(Rng& rng, int& start, int& goal) {
  const int d = uniform_int_i(rng, -kMaxHeadingChange, kMaxHeadingChange);
  const int top_all = kMaxOffsetSum - std::abs(d);  // same parity as d
  const int top_arc = (top_all - kArcOffsetSum) % 2 == 0 ? kArcOffsetSum : kArcOffsetSum - 1;
  const int a = uniform_same_parity(rng, rng.uniform() < kArcShare ? top_arc : top_all);
  start = (a - d) / 2;
  goal = (a + d) / 2;
}

// Integer front-axle coordinate of a goal: on the 5 m lattice or the 1 m grid of [3, 37].
double goal_coordinate(Rng& rng, bool lattice) {
  return lattice ? 5.0 * uniform_int(rng, 1, 6) : uniform_int(rng, 3, 37);
}

// One candidate task on map m, or nothing when the draw is out of the distance range.
std::optional<Task> draw_polamp12_task(Rng& rng, int m, const VehicleConfig& vc) {
  // Front-axle poses, as in the reference files; moved to the rear axle below.
  CarState start{uniform_int(rng, 3, 37), uniform_int(rng, 3, 37), 0, 0, 0};
  const bool lattice = rng.uniform() < kLatticeGoalShare;
  CarState goal{goal_coordinate(rng, lattice), goal_coordinate(rng, lattice), 0, 0, 0};
  // Squared distance of grid points is an exact integer: no rounding at 10 m and 37 m.
  const double dx = goal.x - start.x, dy = goal.y - start.y;
  const double d2 = dx * dx + dy * dy;
  if (d2 < 10 * 10 || d2 > 37 * 37) return std::nullopt;
  const double line = std::atan2(dy, dx);
  int start_steps = 0, goal_steps = 0;
  draw_offsets(rng, start_steps, goal_steps);
  start.theta = wrap_angle(line + start_steps * kHeadingStep);
  goal.theta = wrap_angle(line + goal_steps * kHeadingStep);
  start.gamma = uniform_int(rng, -10, 10) * kPi / 180.0;
  goal.v = uniform_int(rng, 0, 10) / 3.6;  // km/h -> m/s
  Task t;
  t.map = m;
  t.start = polamp_to_rear_axle(start, vc);
  t.goal = polamp_to_rear_axle(goal, vc);
  return t;
}

std::vector<Task> polamp12_tasks(const std::vector<Map>& maps, int n, Rng& rng, Rng& redraw_rng,
                                 const char* split) {
  const VehicleConfig vc;
  std::vector<Task> tasks;
  tasks.reserve(static_cast<std::size_t>(n));
  const std::vector<int> per_map = spread_evenly(n, static_cast<int>(maps.size()));
  for (std::size_t m = 0; m < maps.size(); ++m) {
    const Map& map = maps[m];
    const auto is_clear = [&](const std::optional<Task>& t) {
      return t && clear(vc, map, t->start) && clear(vc, map, t->goal);
    };
    const auto can_leave = [&](const std::optional<Task>& t) {
      return is_clear(t) && start_can_creep(vc, map, t->start);
    };
    for (int i = 0; i < per_map[m]; ++i) {
      std::optional<Task> t;
      for (int attempt = 0; attempt < kMaxAttempts && !is_clear(t); ++attempt)
        t = draw_polamp12_task(rng, static_cast<int>(m), vc);
      // A start the car cannot creep out of is drawn again from the redraw stream, so that the
      // main stream, and so every other task, stays what it was in version 2.
      if (is_clear(t) && !can_leave(t)) {
        t.reset();
        for (int attempt = 0; attempt < kMaxAttempts && !can_leave(t); ++attempt)
          t = draw_polamp12_task(redraw_rng, static_cast<int>(m), vc);
      }
      if (!can_leave(t)) give_up("polamp12", split, static_cast<int>(tasks.size()));
      tasks.push_back(*t);
    }
  }
  return tasks;
}

}  // namespace

bool start_can_creep(const VehicleConfig& vc, const Map& map, const CarState& start) {
  for (const double sign : {1.0, -1.0, 0.0}) {
    CarState s = start;
    s.v = 0;
    bool hit = false;
    for (int k = 0; k < kCreepSteps && !hit; ++k) {
      double a = 0, om = 0;
      bool over_speed = false, over_steer = false;
      // One step of kCreepSpeed / dt brings v to kCreepSpeed; a = 0 then holds it.
      s = integrate(vc, s, k == 0 ? kCreepSpeed / vc.dt : 0.0, sign * vc.omega_max, &a, &om,
                    &over_speed, &over_steer);
      hit = car_collides(vc, map, s);
    }
    if (!hit) return true;
  }
  return false;
}

const char* layout_name(Layout l) {
  switch (l) {
    case Layout::safety: return "safety";
    case Layout::polamp12: return "polamp12";
  }
  return "?";
}

Layout parse_layout(const std::string& s) {
  if (s == "safety") return Layout::safety;
  if (s == "polamp12") return Layout::polamp12;
  throw std::invalid_argument("unknown layout '" + s + "' (expected safety or polamp12)");
}

Map safety_map() {
  Map m;
  constexpr std::array<std::array<double, 2>, 4> centres{{{8, 9}, {28, 9}, {8, 25}, {28, 25}}};
  for (const auto& c : centres) m.obstacles.push_back(Rect{c[0], c[1], 0, 7, 5});
  return m;
}

std::vector<Map> polamp12_maps(bool bounds) {
  std::vector<Map> maps;
  for (const auto& blocks : polamp12_blocks()) {
    Map m;
    for (const Block& b : blocks) m.obstacles.push_back(Rect{b.cx, b.cy, 0, b.half_length, 5});
    if (bounds) m.bounds = Bounds{0, 0, 40, 40};
    maps.push_back(std::move(m));
  }
  return maps;
}

std::vector<int> spread_evenly(int n, int groups) {
  if (n < 0 || groups < 1) throw std::invalid_argument("spread_evenly: bad sizes");
  std::vector<int> out(static_cast<std::size_t>(groups), n / groups);
  for (int g = 0; g < n % groups; ++g) ++out[static_cast<std::size_t>(g)];
  return out;
}

std::string generate_command(const GenerateOptions& opt) {
  std::string s = "navenv-dataset generate --layout ";
  s += layout_name(opt.layout);
  s += " --seed " + std::to_string(opt.seed);
  s += " --train " + std::to_string(opt.train);
  s += " --val " + std::to_string(opt.val);
  if (opt.bounds) s += " --bounds";
  return s;
}

Dataset generate_dataset(GenerateOptions opt) {
  if (opt.train < 1)
    throw std::invalid_argument("generate: --train must be at least 1 (got " +
                                std::to_string(opt.train) + "); a dataset needs training tasks");
  if (opt.val < 0)
    throw std::invalid_argument("generate: --val must be at least 0 (got " +
                                std::to_string(opt.val) + ")");
  if (opt.train > kMaxTasksPerSplit || opt.val > kMaxTasksPerSplit)
    throw std::invalid_argument("generate: --train and --val must be at most " +
                                std::to_string(kMaxTasksPerSplit) +
                                " (the dataset limit of tasks per split)");
  if (opt.bounds && opt.layout != Layout::polamp12)
    throw std::invalid_argument("generate: --bounds applies to the polamp12 layout only");

  Dataset d;
  d.name = layout_name(opt.layout);
  // polamp12 v2: the reference's heading rule and front-axle grid (v1 drew headings uniformly);
  // v3: a start must pass start_can_creep (v2 had starts 1 cm from a wall the car faced).
  // safety v2: the ranges are front-axle ranges, converted to the rear axle (spec v1.2; v1 put
  // the rear axle there, 2.5 m ahead of the reference's cars).
  d.version = opt.layout == Layout::polamp12 ? 3 : 2;
  d.provenance = generate_command(opt);
  Rng train_rng(opt.seed, kTrainStream);
  Rng val_rng(opt.seed, kValStream);
  Rng train_redraw(opt.seed, kTrainRedrawStream);
  Rng val_redraw(opt.seed, kValRedrawStream);
  switch (opt.layout) {
    case Layout::safety:
      d.maps = {safety_map()};
      d.train = safety_tasks(d.maps[0], opt.train, train_rng, "train");
      d.val = safety_tasks(d.maps[0], opt.val, val_rng, "val");
      break;
    case Layout::polamp12:
      d.maps = polamp12_maps(opt.bounds);
      d.train = polamp12_tasks(d.maps, opt.train, train_rng, train_redraw, "train");
      d.val = polamp12_tasks(d.maps, opt.val, val_rng, val_redraw, "val");
      break;
  }
  return d;
}

}  // namespace navenv
