#pragma once
/// @file angle.hpp
/// Pi and angle wrapping to (-pi, pi].

#include <cmath>

namespace navenv {

inline constexpr double kPi = 3.14159265358979323846;

/// Wraps any finite angle to (-pi, pi] (fmod: exact turns however large `a` is). Angles
/// already in range come back unchanged.
inline double wrap_angle(double a) {
  if (a > -kPi && a <= kPi) return a;
  double r = std::fmod(a + kPi, 2.0 * kPi);
  if (r <= 0.0) r += 2.0 * kPi;
  return r - kPi;
}

/// Wraps an angle a few turns from (-pi, pi] by subtracting or adding 2 pi: cheaper than
/// wrap_angle for the lidar's hot loop, but not the same bits (a - 2 pi rounds differently
/// from fmod(a + pi, 2 pi) - pi), so the two are not interchangeable.
inline double wrap_angle_near(double a) {
  while (a > kPi) a -= 2.0 * kPi;
  while (a <= -kPi) a += 2.0 * kPi;
  return a;
}

}  // namespace navenv
