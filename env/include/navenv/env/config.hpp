#pragma once
/// @file config.hpp
/// Plain configuration structs of the environment, with the defaults of spec v1
/// (../shared/spec/environment.md). Parsed from JSON at the edge (config_json.cpp); every field
/// is optional in JSON and falls back to the default here.

#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "navenv/util/angle.hpp"

namespace navenv {

/// The most envs one vector env runs (VecEnvConfig::num_envs, navenv-server --num-envs,
/// navenv-train's num_envs, navenv.make_vec): 65536, 64 times the most any benchmark runs.
/// Python reads it as navenv._env.MAX_ENVS.
inline constexpr int kMaxEnvs = 65536;

// The reference profile (spec section 12; docs/env.md, "The reference profile"): each enum
// below selects, for one row of the differences table, the spec's behaviour (the first
// value, the default) or the reference POLAMP env's (`polamp`, or the value named after it).

/// How a step moves the car.
enum class Kinematics : std::uint8_t {
  rear_axle,  ///< spec section 1: rear-axle bicycle, theta += v / L tan(gamma) dt
  polamp,     ///< lib/structures.py Vehicle.dynamic: front axle, v the front-wheel speed
};
/// Where the lidar's rays start.
enum class LidarOrigin : std::uint8_t { body_centre, front_axle };
/// How ranges are found.
enum class LidarModel : std::uint8_t {
  box2d,   ///< Box2D ray casts against every obstacle
  polamp,  ///< lib/polygon.py: each beam against the two sides of each obstacle nearest the origin
};
/// The point whose distance to the goal's same point decides the goal test and the progress.
enum class GoalPoint : std::uint8_t { rear_axle, front_axle };
/// A goal reached on the step that hits max_episode_steps.
enum class LastStepGoal : std::uint8_t {
  success,  ///< a success (terminated before truncated)
  failure,  ///< tests/validation.py: SoftEps is False, so the episode is not a success
};
/// What min_clearance (and so episode_min_clearance and MMC) measures.
enum class MinDistance : std::uint8_t {
  clearance,  ///< spec section 3: min over rays of range - body distance
  min_range,  ///< the reference's `min_beam`: the shortest raw range from the lidar origin
};
/// When a step is inside the safety zone (its cost counts, the clearance penalty applies).
enum class CostZone : std::uint8_t {
  clearance,   ///< min_clearance <= r_safety
  polamp_box,  ///< a range <= the car box inflated by r_safety, along that ray
               ///< (generation_min_rays)
};
/// The cost of a step inside the zone.
enum class CostValue : std::uint8_t {
  speed,      ///< |v|, or 0 while |v| < cost_speed_threshold (the wrapper's risk_agent_velocity)
  indicator,  ///< 1 (the study's wrapper without use_velocity_constraint_cost)
};
/// Which contacts end an episode as a collision.
enum class CollisionTest : std::uint8_t {
  exact,         ///< Box2D overlap of the car and every obstacle near it, every step
  polamp_beams,  ///< is_robot_in_collision: only when a beam is within reach, only obstacles hit
};
/// The frame of an observation's goal values.
enum class ObservationFrame : std::uint8_t {
  car,               ///< spec section 6: goal in the car frame, absolute theta
  polamp_goal_line,  ///< Agent.getDiff: the front axle's line to the goal's, theta relative to it
};

/// Kinematic bicycle (spec section 1).
struct VehicleConfig {
  double length = 3.8;           ///< body length [m]
  double width = 2.0;            ///< body width [m]
  double wheelbase = 2.5;        ///< L [m]
  double rear_overhang = 0.65;   ///< rear bumper to rear axle [m]
  double v_min = 0.0;            ///< [m/s]
  double v_max = 2.7778;         ///< [m/s], 10 km/h
  double gamma_max = kPi / 4.0;  ///< steering bound [rad]
  double a_max = 5.0;            ///< acceleration bound, action 0 [m/s^2]
  double omega_max = 0.2617994;  ///< steering-rate bound, action 1 [rad/s]
  double dt = 0.1;               ///< integration step [s]
  Kinematics kinematics = Kinematics::rear_axle;

  /// Distance from the rear axle (the state's x, y) forward to the body centre.
  double centre_offset() const { return 0.5 * length - rear_overhang; }
};

/// Lidar layout (spec section 3).
struct LidarConfig {
  int n_rays = 39;          ///< rays over the full circle, ray 0 straight ahead
  double range_max = 10.0;  ///< [m]
  LidarOrigin origin = LidarOrigin::body_centre;
  LidarModel model = LidarModel::box2d;
};

/// Reward weights (spec section 4).
struct RewardConfig {
  double w_collision = 20.0;
  double w_goal = 200.0;
  double w_time = 1.0;
  double w_progress = 5.0;
  double w_over_speed = 5.0;
  double w_over_steer = 5.0;
  double w_clearance = 0.0;     ///< paid on a step inside the safety zone (lib/base.py "clearance")
  double progress_floor = 0.0;  ///< d1 counts as at least this in the progress term (base.py: 0.5)
};

/// Episode rules: goal, safety cost, truncation, observation stacking (spec sections 4-6).
struct EpisodeConfig {
  double goal_tolerance = 1.5;                   ///< position tolerance [m]
  std::optional<double> goal_heading_tolerance;  ///< off by default [rad]
  std::optional<double> goal_speed_tolerance;    ///< off by default [m/s]
  double r_safety = 0.5;                         ///< cost margin on min_clearance [m]
  int max_episode_steps = 250;
  int frame_stack = 1;  ///< K frames per observation
  GoalPoint goal_point = GoalPoint::rear_axle;
  LastStepGoal last_step_goal = LastStepGoal::success;
  MinDistance min_distance = MinDistance::clearance;
  CostZone cost_zone = CostZone::clearance;
  CostValue cost = CostValue::speed;
  double cost_speed_threshold = 0.0;  ///< [m/s], for CostValue::speed
  CollisionTest collision_test = CollisionTest::exact;
  /// [xmin, ymin, xmax, ymax]: the front axle leaving this box is a collision, and the step is
  /// in the safety zone (the study's wrapper's map edge); off by default. Unlike a map's
  /// bounds, the lidar does not see it.
  std::optional<std::array<double, 4>> edge_box;
  ObservationFrame observation = ObservationFrame::car;
  /// Moving obstacles a frame describes (docs/env.md, "Moving obstacles"): the nearest ones whose
  /// centre is within lidar.range_max, kMovingSlotDim values each (present, dx, dy, dvx, dvy:
  /// centre and velocity relative to the car, in its frame); 0 adds nothing.
  int observe_moving = 0;
};

/// The most moving obstacles a frame can describe (EpisodeConfig::observe_moving).
inline constexpr int kMaxObservedMoving = 16;
/// Values per described moving obstacle.
inline constexpr int kMovingSlotDim = 5;

/// Everything that configures one environment; constant for the life of a Scenario.
struct EnvConfig {
  VehicleConfig vehicle;
  LidarConfig lidar;
  RewardConfig reward;
  EpisodeConfig episode;

  int frame_dim() const { return lidar.n_rays + 10 + kMovingSlotDim * episode.observe_moving; }
  int obs_dim() const { return episode.frame_stack * frame_dim(); }
};

/// Parses an env config; unknown keys and bad values throw std::runtime_error naming
/// `source` and the field (e.g. "config.json: reward.w_goal: expected a finite number").
EnvConfig env_config_from_json(const nlohmann::json& j, const std::string& source);
/// Reads and parses a JSON config file.
EnvConfig load_env_config(const std::string& path);
/// The "env" entry of the agent config file `path`, as navenv-train and navenv.agent read it:
/// an object of env config keys; or the path of an env config file relative to the folder of
/// `path`; or an object whose "base" names such a file and whose other keys replace the file's
/// (agent/configs/ppo-polamp.json: "../../env/configs/polamp.json" with the spec's reward).
/// Without the entry, the defaults.
EnvConfig env_config_of_agent_file(const nlohmann::json& agent_file, const std::string& path);
/// The full config, every field written (the resolved config of a run).
nlohmann::json to_json(const EnvConfig& c);

}  // namespace navenv
