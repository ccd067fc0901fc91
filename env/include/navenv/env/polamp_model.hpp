#pragma once
/// @file polamp_model.hpp
/// The reference POLAMP env's own algorithms, as its Python code computes them, for the rows of
/// the reference profile (spec section 12; docs/env.md, "The reference profile"): its bicycle
/// update, its beams, its collision test and its observation values. Each function names the
/// reference function it follows (Gricha1/SPEIS polamp_env/lib at 51446a0, the copy of the
/// study's). States here are this project's: (x, y) is the rear axle; the functions convert to
/// the reference's front axle where it computes with it.

#include <array>
#include <cstdint>
#include <span>

#include "navenv/env/config.hpp"
#include "navenv/env/dataset.hpp"

namespace navenv::polamp {

/// utils_operations.py normalizeAngle: fmod(a + pi, 2 pi) shifted into [-pi, pi). Unlike
/// wrap_angle it rounds every angle, even one already in range, as the reference does.
double normalize_angle(double a);

/// The front-axle point of a rear-axle state: wheelbase ahead along the heading (the
/// importer's inverse, spec section 11).
struct Point {
  double x = 0, y = 0;
};
Point front_axle(const VehicleConfig& v, const CarState& s);

/// structures.py Vehicle.dynamic on a rear-axle state: clip a and omega (the over flags from the
/// raw action), v' = clip(v + a dt), steer' = clip(normalize(steer + omega dt)), then the front
/// axle moves v' dt along theta + steer', theta' = normalize(theta + v' / L sin(steer') dt).
/// Returns the new rear-axle state (the new front axle moved back by L along theta').
CarState integrate(const VehicleConfig& v, const CarState& s, double a_raw, double omega_raw,
                   double* a_clipped, double* omega_clipped, bool* over_speed, bool* over_steer);

/// A side of a rectangle, from p to q.
struct Segment {
  Point p, q;
};
/// base.py getBB: the four sides of the rectangle centred at (cx, cy) with heading theta, in
/// the reference's order (from the corner at (-hl, -hw) counter-clockwise).
using Box = std::array<Segment, 4>;
Box box_sides(double cx, double cy, double theta, double half_length, double half_width);

/// polygon.py get_current_beam with every side tested (the form generation_min_rays uses):
/// the distance from `o` along `angle` to the nearest side met within `range_max`.
double beam_to_sides(Point o, double angle, std::span<const Segment> sides, double range_max);

/// polygon.py get_observation: n_rays beams from `o`, ray k at normalize(theta + k (2 pi / n))
/// (numpy's linspace), each tested only against the sides get_relevant_segment keeps: of each
/// obstacle, the two sides with the nearest end to `o` (a stable sort), or the one of them whose
/// angular span holds the other's. `walls` (a map's bounds, which the reference has not) are
/// tested on every beam. Writes the n_rays ranges, and sets hit[i] to 1 for each obstacle i
/// that some beam met nearer than `reach` (the collision test's candidates; hit holds
/// obstacles.size() entries). `work` holds 6 n_rays doubles (caller-owned: no allocation).
/// Returns the shortest range (the reference's min_beam).
double cast_beams(std::span<const Box> obstacles, std::span<const Segment> walls, Point o,
                  double theta, int n_rays, double range_max, double reach, double* ranges,
                  double* work, int* hit);

/// utils_operations.py intersectPolygons: the separating-axis test of two rectangles (touching
/// counts as intersecting).
bool boxes_intersect(const Box& a, const Box& b);

/// structures.py Vehicle.min_dist_to_check_collision: hypot(L / 2 + length / 2, width / 2).
double collision_reach(const VehicleConfig& v);

/// structures.py Agent.getDiff: the 10 values after the beams, in the frame of the line from
/// the car's front axle to the goal's (so dy is 0 up to rounding), theta relative to that line,
/// dtheta = normalize(theta - theta_goal) in it. Writes tail[0..9].
void frame_tail(const VehicleConfig& v, const CarState& s, const CarState& goal, double a_prev,
                double omega_prev, float* tail);

}  // namespace navenv::polamp
