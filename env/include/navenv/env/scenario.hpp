#pragma once
/// @file scenario.hpp
/// The constant part of the environment (like MuJoCo's mjModel): the dataset, the config,
/// one Box2D world of static obstacles per map, the car's rectangle and its lidar body
/// distances. Built once; shared read-only by every env and thread.

#include <memory>
#include <span>
#include <vector>

#include "navenv/env/config.hpp"
#include "navenv/env/dataset.hpp"
#include "navenv/env/polamp_model.hpp"

namespace navenv {

/// A pose of the car body: centre of the rectangle and heading.
struct BodyPose {
  double cx = 0, cy = 0, theta = 0;
};

/// Body pose of a state: the rectangle centre is centre_offset() ahead of the rear axle.
BodyPose body_pose(const VehicleConfig& v, const CarState& s);

/// The lidar's origin for a state (LidarConfig::origin): the body centre or the front axle,
/// with the state's heading.
BodyPose lidar_pose(const EnvConfig& c, const CarState& s);

/// Slow-path check for tools (dataset generation and validation): does the car rectangle of
/// state `s` overlap an obstacle of `map` (or leave its bounds)? Uses the same Box2D overlap
/// test as Scenario::collides, without building a world.
bool car_collides(const VehicleConfig& v, const Map& map, const CarState& s);

/// Does the car rectangle of state `s` overlap the rectangle `r` (a moving obstacle's)?
bool car_overlaps(const VehicleConfig& v, const Rect& r, const CarState& s);

struct MapGeometry;  // Box2D world and flat obstacle table of one map (scenario.cpp)

class Scenario {
 public:
  /// Builds the worlds. Throws std::runtime_error if a task's start pose collides under this
  /// config's vehicle (naming the split and task), or the config is invalid, or the dataset
  /// has moving obstacles under the reference's lidar or collision test (which has none).
  Scenario(Dataset dataset, EnvConfig config);
  ~Scenario();
  Scenario(const Scenario&) = delete;
  Scenario& operator=(const Scenario&) = delete;

  const Dataset& dataset() const { return dataset_; }
  const EnvConfig& config() const { return config_; }
  int frame_dim() const { return config_.frame_dim(); }
  int obs_dim() const { return config_.obs_dim(); }
  /// Largest obstacle count over the maps: the size of a lidar candidate scratch buffer.
  int max_obstacles() const { return max_obstacles_; }
  /// Largest moving-obstacle count over the tasks: the size of EnvState's mover buffers.
  int max_moving() const { return max_moving_; }

  /// body_k: distance from the lidar origin to the car's own boundary along ray k.
  std::span<const double> body_k() const { return body_k_; }
  /// safe_k: distance from the lidar origin to the car's box inflated by r_safety on every
  /// side, along ray k (CostZone::polamp_box; the reference's safe_vehicle_array).
  std::span<const double> safe_k() const { return safe_k_; }

  /// Casts the lidar (Box2D) from `pose` (lidar_pose of the state) on map `map` and writes
  /// n_rays ranges. `scratch` holds at least max_obstacles() entries (caller-owned; no
  /// allocation here). `moving` are the rectangles of the task's moving obstacles now; the rays
  /// see them as they see the map's. Returns min over k of (range_k - body_k).
  double cast_lidar(int map, const BodyPose& pose, float* ranges, int* scratch,
                    std::span<const Rect> moving = {}) const;

  /// The reference's beams (LidarModel::polamp, polamp::cast_beams) from `pose`: writes n_rays
  /// ranges, and hit[i] = 1 for each obstacle a beam met within polamp::collision_reach.
  /// `work` holds 6 n_rays doubles, `hit` max_obstacles() ints. Returns the shortest range.
  double cast_polamp(int map, const BodyPose& pose, double* ranges, double* work, int* hit) const;

  /// True when the car rectangle at `pose` overlaps an obstacle of `map` (b2TestOverlap) or
  /// leaves the map's bounds.
  bool collides(int map, const BodyPose& pose, int* scratch) const;

  /// True when the car rectangle at `pose` overlaps one of `moving` (b2TestOverlap).
  bool collides_moving(const BodyPose& pose, std::span<const Rect> moving) const;

  /// The distance between the car rectangle at `pose` and the nearest of `moving` (Box2D's
  /// GJK, b2Distance; 0 when they overlap); infinity when there is none.
  double moving_distance(const BodyPose& pose, std::span<const Rect> moving) const;

  /// The reference's is_robot_in_collision (CollisionTest::polamp_beams): no collision while
  /// `min_range` exceeds polamp::collision_reach; otherwise the separating-axis test against
  /// the obstacles with hit[i] set (from cast_polamp). A map's bounds are tested exactly.
  bool collides_polamp(int map, const BodyPose& pose, double min_range, const int* hit) const;

 private:
  Dataset dataset_;
  EnvConfig config_;
  std::vector<std::unique_ptr<MapGeometry>> maps_;
  std::vector<double> body_k_, safe_k_;
  std::vector<std::vector<polamp::Box>> polamp_boxes_;      // per map, the reference's sides
  std::vector<std::vector<polamp::Segment>> polamp_walls_;  // per map, its bounds' edges
  std::vector<double> ray_cos_, ray_sin_;                   // ray directions in the car frame
  int max_obstacles_ = 0;
  int max_moving_ = 0;
};

}  // namespace navenv
