#pragma once
/// @file env.hpp
/// One environment instance: a small mutable EnvState (like MuJoCo's mjData) stepped against a
/// const Scenario. step() allocates nothing and writes the observation into a caller-owned row.

#include <cstdint>
#include <vector>

#include "navenv/env/dataset.hpp"
#include "navenv/env/outcome.hpp"
#include "navenv/env/scenario.hpp"
#include "navenv/env/step_fields.hpp"

namespace navenv {

const char* outcome_name(Outcome o);

/// Mutable state of one env. Construct with make_env_state (sizes the buffers once).
struct EnvState {
  CarState car;
  double a_prev = 0, omega_prev = 0;  ///< clipped action of the previous step
  int task = -1;                      ///< index into the split
  int map = 0;
  int elapsed = 0;  ///< steps since reset
  double episode_return = 0, episode_cost = 0, episode_min_clearance = 0;
  bool episode_contact = false;  ///< some step's car overlapped an obstacle exactly
  int n_moving = 0;              ///< the task's moving obstacles (the first n_moving entries)
  /// Smallest distance between the car and a moving obstacle over the episode's steps
  /// (Scenario::moving_distance); infinity on a task without them.
  double episode_min_moving_distance = 0;
  std::vector<MoverState> moving;  ///< their states now, max_moving() long
  std::vector<Rect> moving_rects;  ///< their rectangles now
  std::vector<float> history;      ///< previous (K-1) frames, oldest first (frame stack)
  std::vector<int> scratch;        ///< lidar/collision candidates, max_obstacles() long
  std::vector<double> beams;       ///< the reference's beams and their work (LidarModel::polamp)
};

EnvState make_env_state(const Scenario& sc);

/// What one step produced, besides the observation (the fields of NAVENV_STEP_RESULT_FIELDS,
/// zero by default, and two of its own).
struct StepResult {
#define NAVENV_X(name, type) type name = type{};
  NAVENV_STEP_RESULT_FIELDS(NAVENV_X)
#undef NAVENV_X
  bool nonfinite = false;  ///< the state became non-finite (truncated, never integrated on)
  /// The car overlaps an obstacle (the exact test), whichever test decides `collision`
  /// (EpisodeConfig::collision_test): the reference's beam test can miss a contact.
  bool contact = false;
  /// The car overlaps a moving obstacle (part of `collision`): where a collision came from.
  bool moving_collision = false;
  /// The distance from the car to the nearest moving obstacle; infinity without them.
  double moving_distance = 0;
  Outcome outcome = Outcome::none;
};

/// Integrates one step of the kinematic bicycle (spec section 1) from `s` with the raw
/// action; sets over_speed/over_steer. Pure.
CarState integrate(const VehicleConfig& v, const CarState& s, double a_raw, double omega_raw,
                   double* a_clipped, double* omega_clipped, bool* over_speed, bool* over_steer);

/// Places the car at `task` of `split`, clears the episode and writes the first observation
/// (obs_dim floats) to `obs`. Returns min_clearance at the start pose.
double reset_env(const Scenario& sc, EnvState& st, Split split, int task, float* obs);

/// One step with a finite raw action (checked by the caller). Writes obs_dim floats to `obs`
/// (the observation after the step) and returns the step's report. Allocates nothing.
StepResult step_env(const Scenario& sc, EnvState& st, Split split, double a_raw, double omega_raw,
                    float* obs);

}  // namespace navenv
