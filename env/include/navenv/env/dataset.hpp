#pragma once
/// @file dataset.hpp
/// Navigation datasets: maps of rectangular obstacles and train/val splits of tasks.
/// The JSON format is documented in docs/datasets.md.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "navenv/env/config.hpp"
#include "navenv/env/moving.hpp"

namespace navenv {

/// An obstacle rectangle: centre, heading, half extents along its own x and y axes.
struct Rect {
  double cx = 0, cy = 0, theta = 0, half_length = 0, half_width = 0;
};

/// Optional map bounds; leaving them is a collision and the lidar sees them.
struct Bounds {
  double xmin = 0, ymin = 0, xmax = 0, ymax = 0;
};

struct Map {
  std::vector<Rect> obstacles;
  std::optional<Bounds> bounds;
};

/// Vehicle state; (x, y) is the middle of the rear axle.
struct CarState {
  double x = 0, y = 0, theta = 0, v = 0, gamma = 0;
};

struct Task {
  int map = 0;
  CarState start;
  CarState goal;
  std::vector<MovingObstacle> moving;  ///< moving obstacles (format version 2), often none
};

/// The rectangle of moving obstacle `m` in state `s`.
inline Rect mover_rect(const MovingObstacle& m, const MoverState& s) {
  return Rect{s.x, s.y, s.theta, m.half_length, m.half_width};
}

enum class Split { train, val };
/// "train" or "val".
const char* split_name(Split s);
/// Parses "train" / "val"; throws std::invalid_argument otherwise.
Split parse_split(const std::string& s);

struct Dataset {
  std::string name;
  int version = 1;  ///< the dataset's own version (not the format's)
  std::vector<Map> maps;
  std::vector<Task> train;
  std::vector<Task> val;
  std::string provenance;  ///< free text: how it was made (generator command, seed)

  const std::vector<Task>& tasks(Split s) const { return s == Split::train ? train : val; }
};

/// The newest format version, written when a task has moving obstacles; a dataset without them
/// is written as version 1, byte for byte as before. Both versions are read.
inline constexpr int kDatasetFormatVersion = 2;
/// Every number of a dataset (coordinates and extents in m, angles in rad, speeds, steering)
/// has |value| <= kDatasetBound: beyond it float32 observations overflow or lose their metres.
inline constexpr double kDatasetBound = 1e6;

/// Size limits, far above any real dataset (the shipped ones and the POLAMP maps have at most 12
/// maps, 4 obstacles per map and 1200 tasks per split), that bound the time validation takes
/// (each task's start and goal are tested against every obstacle of its map).
inline constexpr int kMaxMaps = 10'000;
inline constexpr int kMaxObstaclesPerMap = 256;
inline constexpr int kMaxTasksPerSplit = 100'000;
/// Moving obstacles of one task, and waypoints of one of them.
inline constexpr int kMaxMovingPerTask = 16;
inline constexpr int kMaxWaypoints = 64;

/// Parses and validates (spec section 8): types, finiteness, |value| <= kDatasetBound, positive
/// extents, map indices, non-empty splits, start and goal poses clear of obstacles for `vehicle`,
/// counts within kMaxMaps, kMaxObstaclesPerMap and kMaxTasksPerSplit; moving obstacles (format
/// version 2): their numbers bounded, positive sizes, distinct path points, a start pose clear of
/// each at step 0, within kMaxMovingPerTask and kMaxWaypoints.
/// Throws std::runtime_error naming `source`, the split and task (or map) index and the field.
/// Nothing is half-loaded.
Dataset dataset_from_json(const nlohmann::json& j, const std::string& source,
                          const VehicleConfig& vehicle = {});
/// Reads a file and calls dataset_from_json with the path as source.
Dataset load_dataset(const std::string& path, const VehicleConfig& vehicle = {});
/// The canonical text of a dataset: deterministic bytes, one task per line.
std::string dataset_to_string(const Dataset& d);
/// Writes dataset_to_string with write_file_atomic (navenv/util/atomic_file.hpp).
void save_dataset(const Dataset& d, const std::string& path);
/// FNV-1a 64 of dataset_to_string, as 16 hex digits (identifies a dataset in the protocol).
std::string dataset_hash(const Dataset& d);

}  // namespace navenv
