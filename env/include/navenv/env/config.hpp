#pragma once
/// @file config.hpp
/// Plain configuration structs of the environment, with the defaults of spec v1
/// (../shared/spec/environment.md). Parsed from JSON at the edge (config_json.cpp); every field
/// is optional in JSON and falls back to the default here.

#include <optional>
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "navenv/util/angle.hpp"

namespace navenv {

/// The most envs one vector env runs (VecEnvConfig::num_envs, navenv-server --num-envs,
/// navenv-train's num_envs, navenv.make_vec): 65536, 64 times the most any benchmark runs.
/// Python reads it as navenv._env.MAX_ENVS.
inline constexpr int kMaxEnvs = 65536;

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

  /// Distance from the rear axle (the state's x, y) forward to the body centre.
  double centre_offset() const { return 0.5 * length - rear_overhang; }
};

/// Lidar layout (spec section 3).
struct LidarConfig {
  int n_rays = 39;          ///< rays over the full circle, ray 0 straight ahead
  double range_max = 10.0;  ///< [m]
};

/// Reward weights (spec section 4).
struct RewardConfig {
  double w_collision = 20.0;
  double w_goal = 200.0;
  double w_time = 1.0;
  double w_progress = 5.0;
  double w_over_speed = 5.0;
  double w_over_steer = 5.0;
};

/// Episode rules: goal, safety cost, truncation, observation stacking (spec sections 4-6).
struct EpisodeConfig {
  double goal_tolerance = 1.5;                   ///< position tolerance [m]
  std::optional<double> goal_heading_tolerance;  ///< off by default [rad]
  std::optional<double> goal_speed_tolerance;    ///< off by default [m/s]
  double r_safety = 0.5;                         ///< cost margin on min_clearance [m]
  int max_episode_steps = 250;
  int frame_stack = 1;  ///< K frames per observation
};

/// Everything that configures one environment; constant for the life of a Scenario.
struct EnvConfig {
  VehicleConfig vehicle;
  LidarConfig lidar;
  RewardConfig reward;
  EpisodeConfig episode;

  int frame_dim() const { return lidar.n_rays + 10; }
  int obs_dim() const { return episode.frame_stack * frame_dim(); }
};

/// Parses an env config; unknown keys and bad values throw std::runtime_error naming
/// `source` and the field (e.g. "config.json: reward.w_goal: expected a finite number").
EnvConfig env_config_from_json(const nlohmann::json& j, const std::string& source);
/// Reads and parses a JSON config file.
EnvConfig load_env_config(const std::string& path);
/// The full config, every field written (the resolved config of a run).
nlohmann::json to_json(const EnvConfig& c);

}  // namespace navenv
