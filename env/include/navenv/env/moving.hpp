#pragma once
/// @file moving.hpp
/// Moving obstacles (docs/env.md, "Moving obstacles"): a rectangle with a state and a motion
/// program. The program is part of the task (const); the state is part of an env's EnvState.
/// Every program is deterministic: the pose after step k depends only on the obstacle and k.

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace navenv {

/// How a moving obstacle moves. Steps are the env's: dt of the vehicle config.
enum class Motion : std::uint8_t {
  /// A kinematic bicycle at constant speed v and steering angle steer, with its box centre as
  /// the reference point: x += v cos(theta) dt, y += v sin(theta) dt, then
  /// theta += v / wheelbase * tan(steer) * dt (the car's order, spec section 1).
  constant,
  /// Along the polyline (x, y) -> path[0] -> ... at speed v, heading along the segment it is
  /// on; it stops at the last point (v 0, heading of the last segment).
  waypoints,
  /// Back and forth between (x, y) and `to` at speed v: heading fixed from (x, y) to `to`,
  /// v positive on the way out and negative on the way back (a car that reverses).
  shuttle,
};

/// "constant", "waypoints", "shuttle".
const char* motion_name(Motion m);
/// Parses a motion name; throws std::invalid_argument naming the accepted ones.
Motion parse_motion(const std::string& s);

struct Point2 {
  double x = 0, y = 0;
};

/// One moving obstacle of a task: its initial state, its size and its program.
struct MovingObstacle {
  Motion motion = Motion::constant;
  double x = 0, y = 0;     ///< initial box centre [m]
  double theta = 0;        ///< initial heading [rad] (constant only; the path's otherwise)
  double v = 0;            ///< speed [m/s]; constant: signed; waypoints and shuttle: >= 0
  double steer = 0;        ///< steering angle [rad] (constant only)
  double wheelbase = 2.5;  ///< [m] (constant only)
  double half_length = 2.1, half_width = 0.9;  ///< box half extents [m]
  std::vector<Point2> path;  ///< waypoints: the points after (x, y); shuttle: one point, `to`
};

/// The state of a moving obstacle after some steps: box centre, heading, signed speed along
/// the heading.
struct MoverState {
  double x = 0, y = 0, theta = 0, v = 0;
};

/// The state before the first step.
MoverState mover_start(const MovingObstacle& m);

/// The state after step k (k >= 1) from `prev`, the state after step k - 1. Path programs are
/// closed forms in k (travelled distance k v dt), so `prev` is read only by Motion::constant.
/// Allocates nothing.
MoverState mover_step(const MovingObstacle& m, const MoverState& prev, int k, double dt);

/// The states after steps 0..steps (steps + 1 entries): for tools (renderer, generator).
std::vector<MoverState> mover_trajectory(const MovingObstacle& m, int steps, double dt);

}  // namespace navenv
