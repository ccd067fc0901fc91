#pragma once
/// @file generate.hpp
/// The dataset generator: the `safety` and `polamp12` layouts of spec section 10, and their
/// `-dynamic` variants with moving obstacles (docs/datasets.md, "Moving obstacles"), with tasks
/// drawn by navenv::Rng (same options, same bytes on every platform).

#include <cstdint>
#include <string>
#include <vector>

#include "navenv/env/config.hpp"
#include "navenv/env/dataset.hpp"

namespace navenv {

/// The built-in layouts. A `_dynamic` layout has the tasks of its static one (same seed, same
/// start and goal draws) plus moving obstacles drawn from streams of its own.
enum class Layout { safety, polamp12, safety_dynamic, polamp12_dynamic };
/// "safety", "polamp12", "safety-dynamic", "polamp12-dynamic".
const char* layout_name(Layout l);
/// Parses a layout name; throws std::invalid_argument naming the bad value and the choices.
Layout parse_layout(const std::string& s);

/// What to generate. Passed by value; the defaults reproduce the reference sizes of `safety`.
struct GenerateOptions {
  Layout layout = Layout::safety;
  std::uint64_t seed = 0;
  int train = 70;  ///< training tasks, spread evenly over goal types (safety) or maps
  int val = 35;    ///< validation tasks, spread the same way
  /// polamp12 and polamp12-dynamic only: give every map the bounds (0, 0, 40, 40)
  bool bounds = false;
  /// Dynamic layouts only: moving obstacles per task, uniform in [moving_min, moving_max],
  /// 0 <= moving_min <= moving_max <= kMaxMovingPerTask.
  int moving_min = 1, moving_max = 3;
};

/// Whether `l` is a layout with moving obstacles.
bool is_dynamic(Layout l);

/// Moving obstacles of the dynamic layouts: a 4.0 x 1.8 m car at a speed in [0.5, 1.5] m/s.
inline constexpr double kMoverHalfLength = 2.0, kMoverHalfWidth = 0.9;  ///< [m]
inline constexpr double kMoverSpeedMin = 0.5, kMoverSpeedMax = 1.5;     ///< [m/s]
/// The generator's checks of a mover run over its states after steps 0..kMoverCheckSteps (25 s
/// at dt 0.1): never on a static obstacle or outside the bounds, never on the goal car; and
/// over steps 0..kMoverStartSteps (3 s): off the start car and off the task's other movers.
inline constexpr int kMoverCheckSteps = 250;
inline constexpr int kMoverStartSteps = 30;

/// Whether mover `m` may join task `t` of `map` next to `others` (movers already in it), by the
/// rules of kMoverCheckSteps and kMoverStartSteps, with exact rectangle overlap (the Box2D test
/// of car_collides / car_overlaps) and `vehicle` for the start and goal cars.
bool mover_fits(const VehicleConfig& vehicle, const Map& map, const Task& t,
                const MovingObstacle& m, const std::vector<MovingObstacle>& others);

/// The obstacle map of the `safety` layout: four 14 x 10 rectangles, no bounds.
Map safety_map();
/// The twelve 40 x 40 m maps of the `polamp12` layout, optionally with bounds (0, 0, 40, 40).
std::vector<Map> polamp12_maps(bool bounds = false);

/// Number of goal types of the `safety` layout (spec section 10 table).
inline constexpr int kSafetyGoalTypes = 7;

/// Splits `n` items over `groups` groups as evenly as possible, earlier groups taking the
/// remainder: (70, 7) -> 10 each, (9, 7) -> 2,2,1,1,1,1,1.
std::vector<int> spread_evenly(int n, int groups);

/// Steps and speed of the creep that start_can_creep tries.
inline constexpr int kCreepSteps = 30;
inline constexpr double kCreepSpeed = 0.1;  ///< [m/s]

/// Whether the car can creep away from `start` (its speed taken as 0): true when at least one
/// of three manoeuvres drives kCreepSteps steps at kCreepSpeed (3 s, 30 cm) without touching
/// an obstacle or the bounds: wheels turning at +omega_max, at -omega_max, or held. The car
/// has no reverse, so a start where all three touch faces a wall it very likely cannot leave;
/// polamp12 tasks (version 3) must pass. Pure; the env's integrator and collision test.
bool start_can_creep(const VehicleConfig& vc, const Map& map, const CarState& start);

/// The command line that generate_dataset records in Dataset::provenance for `opt`.
std::string generate_command(const GenerateOptions& opt);

/// Generates a dataset: name = layout name, provenance = generate_command(opt). Both layouts
/// draw front-axle points (spec v1.2 section 10) and move them to the rear axle with
/// polamp_to_rear_axle, as the importer does. Start and goal car rectangles (default VehicleConfig)
/// are clear of obstacles by rejection sampling, and a polamp12 start passes start_can_creep
/// (safety's face along a 6 m corridor). Train and val tasks come from separate RNG streams of
/// `seed`, so changing one count does not change the other split. Throws std::invalid_argument on
/// train < 1 (a dataset needs training tasks), val < 0, train or val over kMaxTasksPerSplit, or
/// bounds with a safety layout, and moving_min / moving_max outside their range or set (to
/// other than the defaults) for a static layout, naming the flag.
Dataset generate_dataset(GenerateOptions opt);

}  // namespace navenv
