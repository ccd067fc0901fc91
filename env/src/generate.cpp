#include "navenv/env/generate.hpp"

#include <array>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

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
// The moving obstacles of the dynamic layouts, drawn after the tasks (whose streams above they
// leave alone), with their redraws in the same stream.
constexpr std::uint64_t kSafetyTrainMoverStream = 4;
constexpr std::uint64_t kSafetyValMoverStream = 5;
constexpr std::uint64_t kPolampTrainMoverStream = 6;
constexpr std::uint64_t kPolampValMoverStream = 7;

// Draws of one moving obstacle before the generator gives up on it.
constexpr int kMaxMoverAttempts = 10000;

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

// The moving obstacles of safety-dynamic: one home for the kinds (docs/datasets.md copies it).
// The kind is uniform over the three; every mover is a 4.0 x 1.8 m car (kMoverHalfLength,
// kMoverHalfWidth) at a speed uniform in [kMoverSpeedMin, kMoverSpeedMax].
//
//   kind            | motion    | from                           | to
//   ----------------+-----------+--------------------------------+-----------------------------
//   cross traffic   | shuttle   | x = 16.6 or 19.4, y in [5, 9]  | same x, y in [25, 29]; the
//                   |           | (vertical corridor lanes)      | two ends swapped with p 1/2
//   oncoming        | waypoints | x in [26, 34], y = 19.0 (the   | (-12, 19.0): it leaves the map
//                   |           | horizontal corridor's far lane)| westwards and stops there
//   outer road      | waypoints | y = 1.0 or 33.0; eastbound     | (45, y) eastbound, (-9, y)
//                   |           | x in [-5, 0], westbound [36,41]| westbound
//
// A draw that fails mover_fits is redrawn whole (kind included) from the same stream, so kinds
// that would block a task's goal are rarer there (cross traffic for a goal in the vertical
// corridor, an outer-road mover on the goal's road): only those too slow to reach the goal
// within kMoverCheckSteps stay.
MovingObstacle draw_safety_mover(Rng& rng) {
  MovingObstacle m;
  m.motion = Motion::waypoints;
  m.half_length = kMoverHalfLength;
  m.half_width = kMoverHalfWidth;
  const int kind = uniform_int_i(rng, 0, 2);
  m.v = rng.uniform(kMoverSpeedMin, kMoverSpeedMax);
  switch (kind) {
    case 0: {  // cross traffic
      m.motion = Motion::shuttle;
      const double x = rng.below(2) == 0 ? 16.6 : 19.4;
      double y0 = rng.uniform(5, 9), y1 = rng.uniform(25, 29);
      if (rng.below(2) == 1) std::swap(y0, y1);
      m.x = x;
      m.y = y0;
      m.path = {Point2{x, y1}};
      break;
    }
    case 1:  // oncoming
      // The far lane: 0.1 m from the block, and 0.1 m from a car that holds the start's lane
      // (y 17): it passes, but inside the safety margin unless the car keeps to its right.
      m.x = rng.uniform(26, 34);
      m.y = 19.0;
      m.path = {Point2{-12, 19.0}};
      break;
    default: {  // outer road
      const double y = rng.below(2) == 0 ? 1.0 : 33.0;
      const bool east = rng.below(2) == 0;
      m.x = east ? rng.uniform(-5, 0) : rng.uniform(36, 41);
      m.y = y;
      m.path = {Point2{east ? 45.0 : -9.0, y}};
      break;
    }
  }
  return m;
}

[[noreturn]] void give_up_mover(const char* layout, const char* split, std::size_t task,
                                int mover) {
  throw std::runtime_error(std::string("generate ") + layout + ": no clear moving obstacle " +
                           std::to_string(mover) + " found for " + split + " task " +
                           std::to_string(task) + " after " + std::to_string(kMaxMoverAttempts) +
                           " draws");
}

// The moving obstacles of polamp12-dynamic (docs/datasets.md copies this table). Size and speed
// as safety-dynamic's; the kind is uniform over the two; a draw is redrawn whole until it passes
// mover_fits (and, for a shuttle, its far end is clear too).
//
//   kind      | motion    | path
//   ----------+-----------+-------------------------------------------------------------------
//   road      | shuttle   | from (x, y) uniform in [2, 38]^2 along one of the four axis
//             |           | directions (the maps' corridors run along the axes) for a length
//             |           | uniform in [8, 20] m, and back
//   crossing  | waypoints | across the start-goal line (rear axles) at a point a fraction
//             |           | uniform in [0.25, 0.75] of the way: from a side (left or right,
//             |           | p 1/2) at a distance uniform in [3, 7] m to the other side at a
//             |           | distance uniform in [3, 7] m, where it stops; after the
//             |           | reference's getDynamicObstacles, which puts one obstacle 2..5 m
//             |           | left of the line heading back across it
constexpr double kRoadMin = 8, kRoadMax = 20;  // [m]
constexpr double kCrossFracMin = 0.25, kCrossFracMax = 0.75;
constexpr double kCrossSideMin = 3, kCrossSideMax = 7;  // [m]

std::optional<MovingObstacle> draw_polamp12_mover(Rng& rng, const Task& t, const Map& map) {
  MovingObstacle m;
  m.half_length = kMoverHalfLength;
  m.half_width = kMoverHalfWidth;
  const int kind = uniform_int_i(rng, 0, 1);
  m.v = rng.uniform(kMoverSpeedMin, kMoverSpeedMax);
  if (kind == 0) {
    m.motion = Motion::shuttle;
    m.x = rng.uniform(2, 38);
    m.y = rng.uniform(2, 38);
    const double dir = static_cast<double>(rng.below(4)) * kPi / 2;
    const double len = rng.uniform(kRoadMin, kRoadMax);
    // Exact unit vectors: cos and sin of multiples of pi / 2 rounded to 0 and +-1.
    const double ux = std::round(std::cos(dir)), uy = std::round(std::sin(dir));
    m.path = {Point2{m.x + len * ux, m.y + len * uy}};
    // The far end must be clear as well (mover_fits sees only the first 25 s of the shuttle).
    VehicleConfig body;
    body.length = 2 * m.half_length;
    body.width = 2 * m.half_width;
    body.rear_overhang = m.half_length;
    if (car_collides(body, map, CarState{m.path[0].x, m.path[0].y, dir, 0, 0})) return std::nullopt;
    return m;
  }
  m.motion = Motion::waypoints;
  const double f = rng.uniform(kCrossFracMin, kCrossFracMax);
  const double cx = t.start.x + f * (t.goal.x - t.start.x);
  const double cy = t.start.y + f * (t.goal.y - t.start.y);
  const double len = std::hypot(t.goal.x - t.start.x, t.goal.y - t.start.y);
  // The unit normal to the left of the line.
  const double nx = -(t.goal.y - t.start.y) / len, ny = (t.goal.x - t.start.x) / len;
  const double side = rng.below(2) == 0 ? 1.0 : -1.0;
  const double a = rng.uniform(kCrossSideMin, kCrossSideMax);
  const double b = rng.uniform(kCrossSideMin, kCrossSideMax);
  m.x = cx + side * a * nx;
  m.y = cy + side * a * ny;
  m.path = {Point2{cx - side * b * nx, cy - side * b * ny}};
  return m;
}

// Adds uniform [lo, hi] movers from `draw` (nullopt: a failed draw) to every task, each redrawn
// until mover_fits.
template <class Draw>
void add_movers(std::vector<Task>& tasks, const std::vector<Map>& maps, int lo, int hi, Rng& rng,
                Draw draw, const char* layout, const char* split) {
  const VehicleConfig vc;
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    Task& t = tasks[i];
    const Map& map = maps[static_cast<std::size_t>(t.map)];
    const int n = uniform_int_i(rng, lo, hi);
    for (int j = 0; j < n; ++j) {
      bool placed = false;
      for (int attempt = 0; attempt < kMaxMoverAttempts && !placed; ++attempt) {
        std::optional<MovingObstacle> m = draw(rng, t, map);
        if (m && mover_fits(vc, map, t, *m, t.moving)) {
          t.moving.push_back(std::move(*m));
          placed = true;
        }
      }
      if (!placed) give_up_mover(layout, split, i, j);
    }
  }
}

// The mover's rectangle as a "car" whose rear axle is its centre, so that the Box2D tests of
// car_collides and car_overlaps apply to it.
VehicleConfig mover_body(const MovingObstacle& m) {
  VehicleConfig b;
  b.length = 2 * m.half_length;
  b.width = 2 * m.half_width;
  b.rear_overhang = m.half_length;
  return b;
}

CarState mover_pose(const MoverState& s) { return CarState{s.x, s.y, s.theta, 0, 0}; }

// A cheap sufficient test of no overlap: the circumscribed circles are apart.
bool far_apart(double ax, double ay, double ra, double bx, double by, double rb) {
  return std::hypot(ax - bx, ay - by) > ra + rb;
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

bool mover_fits(const VehicleConfig& vehicle, const Map& map, const Task& t,
                const MovingObstacle& m, const std::vector<MovingObstacle>& others) {
  const double dt = vehicle.dt;
  const std::vector<MoverState> path = mover_trajectory(m, kMoverCheckSteps, dt);
  const VehicleConfig body = mover_body(m);
  const double r = std::hypot(m.half_length, m.half_width);
  // The car's circumscribed circle around its body centre.
  const double rc = std::hypot(0.5 * vehicle.length, 0.5 * vehicle.width);
  const BodyPose start = body_pose(vehicle, t.start), goal = body_pose(vehicle, t.goal);
  std::vector<std::vector<MoverState>> other_paths;
  for (const MovingObstacle& o : others)
    other_paths.push_back(mover_trajectory(o, kMoverStartSteps, dt));
  for (int k = 0; k <= kMoverCheckSteps; ++k) {
    const MoverState& s = path[static_cast<std::size_t>(k)];
    const Rect rect = mover_rect(m, s);
    if (car_collides(body, map, mover_pose(s))) return false;
    if (!far_apart(s.x, s.y, r, goal.cx, goal.cy, rc) && car_overlaps(vehicle, rect, t.goal))
      return false;
    if (k > kMoverStartSteps) continue;
    if (!far_apart(s.x, s.y, r, start.cx, start.cy, rc) && car_overlaps(vehicle, rect, t.start))
      return false;
    for (std::size_t o = 0; o < others.size(); ++o) {
      const MovingObstacle& om = others[o];
      const MoverState& os = other_paths[o][static_cast<std::size_t>(k)];
      if (!far_apart(s.x, s.y, r, os.x, os.y, std::hypot(om.half_length, om.half_width)) &&
          car_overlaps(body, mover_rect(om, os), mover_pose(s)))
        return false;
    }
  }
  return true;
}

bool is_dynamic(Layout l) { return l == Layout::safety_dynamic || l == Layout::polamp12_dynamic; }

const char* layout_name(Layout l) {
  switch (l) {
    case Layout::safety: return "safety";
    case Layout::polamp12: return "polamp12";
    case Layout::safety_dynamic: return "safety-dynamic";
    case Layout::polamp12_dynamic: return "polamp12-dynamic";
  }
  return "?";
}

Layout parse_layout(const std::string& s) {
  if (s == "safety") return Layout::safety;
  if (s == "polamp12") return Layout::polamp12;
  if (s == "safety-dynamic") return Layout::safety_dynamic;
  if (s == "polamp12-dynamic") return Layout::polamp12_dynamic;
  throw std::invalid_argument("unknown layout '" + s +
                              "' (expected safety, polamp12, safety-dynamic or polamp12-dynamic)");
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
  if (is_dynamic(opt.layout))
    s += " --moving-min " + std::to_string(opt.moving_min) + " --moving-max " +
         std::to_string(opt.moving_max);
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
  if (opt.bounds && opt.layout != Layout::polamp12 && opt.layout != Layout::polamp12_dynamic)
    throw std::invalid_argument(
        "generate: --bounds applies to the polamp12 layout only (and polamp12-dynamic)");
  if (is_dynamic(opt.layout)) {
    if (opt.moving_min < 0 || opt.moving_min > kMaxMovingPerTask)
      throw std::invalid_argument("generate: --moving-min must be in [0, " +
                                  std::to_string(kMaxMovingPerTask) + "] (got " +
                                  std::to_string(opt.moving_min) + ")");
    if (opt.moving_max < opt.moving_min || opt.moving_max > kMaxMovingPerTask)
      throw std::invalid_argument("generate: --moving-max must be in [--moving-min, " +
                                  std::to_string(kMaxMovingPerTask) + "] (got " +
                                  std::to_string(opt.moving_max) + ", --moving-min " +
                                  std::to_string(opt.moving_min) + ")");
  } else if (opt.moving_min != GenerateOptions{}.moving_min ||
             opt.moving_max != GenerateOptions{}.moving_max) {
    throw std::invalid_argument(
        "generate: --moving-min and --moving-max apply to the dynamic layouts only");
  }

  Dataset d;
  d.name = layout_name(opt.layout);
  // polamp12 v2: the reference's heading rule and front-axle grid (v1 drew headings uniformly);
  // v3: a start must pass start_can_creep (v2 had starts 1 cm from a wall the car faced).
  // safety v2: the ranges are front-axle ranges, converted to the rear axle (spec v1.2; v1 put
  // the rear axle there, 2.5 m ahead of the reference's cars).
  // safety-dynamic and polamp12-dynamic v1: safety v2's and polamp12 v3's tasks plus movers.
  d.version = opt.layout == Layout::polamp12 ? 3 : opt.layout == Layout::safety ? 2 : 1;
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
    case Layout::safety_dynamic: {
      d.maps = {safety_map()};
      d.train = safety_tasks(d.maps[0], opt.train, train_rng, "train");
      d.val = safety_tasks(d.maps[0], opt.val, val_rng, "val");
      const auto draw = [](Rng& rng, const Task&, const Map&) {
        return std::optional<MovingObstacle>(draw_safety_mover(rng));
      };
      Rng train_movers(opt.seed, kSafetyTrainMoverStream);
      Rng val_movers(opt.seed, kSafetyValMoverStream);
      add_movers(d.train, d.maps, opt.moving_min, opt.moving_max, train_movers, draw,
                 d.name.c_str(), "train");
      add_movers(d.val, d.maps, opt.moving_min, opt.moving_max, val_movers, draw, d.name.c_str(),
                 "val");
      break;
    }
    case Layout::polamp12_dynamic: {
      d.maps = polamp12_maps(opt.bounds);
      d.train = polamp12_tasks(d.maps, opt.train, train_rng, train_redraw, "train");
      d.val = polamp12_tasks(d.maps, opt.val, val_rng, val_redraw, "val");
      Rng train_movers(opt.seed, kPolampTrainMoverStream);
      Rng val_movers(opt.seed, kPolampValMoverStream);
      add_movers(d.train, d.maps, opt.moving_min, opt.moving_max, train_movers, draw_polamp12_mover,
                 d.name.c_str(), "train");
      add_movers(d.val, d.maps, opt.moving_min, opt.moving_max, val_movers, draw_polamp12_mover,
                 d.name.c_str(), "val");
      break;
    }
  }
  return d;
}

}  // namespace navenv
