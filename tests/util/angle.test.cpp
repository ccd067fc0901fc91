// Angle wrapping to (-pi, pi]: the boundaries, many turns, and the two variants' contracts.
#include <catch2/catch.hpp>

#include "navenv/util/angle.hpp"

using namespace navenv;
using Catch::Matchers::WithinAbs;

TEST_CASE("wrap_angle") {
  CHECK(wrap_angle(kPi) == kPi);
  CHECK(wrap_angle(-kPi) == kPi);
  CHECK(wrap_angle(0.25) == 0.25);  // in range: unchanged, bit for bit
  CHECK(wrap_angle(-3.0) == -3.0);
  CHECK_THAT(wrap_angle(3 * kPi + 0.5), WithinAbs(-kPi + 0.5, 1e-12));
  CHECK_THAT(wrap_angle(-0.5 - 4 * kPi), WithinAbs(-0.5, 1e-12));
  CHECK_THAT(wrap_angle(1e6), WithinAbs(1e6 - 159155 * 2 * kPi, 1e-8));
  for (double a = -50.0; a < 50.0; a += 0.37) {
    const double w = wrap_angle(a);
    CHECK((w > -kPi && w <= kPi));
  }
}

TEST_CASE("wrap_angle_near subtracts whole turns") {
  CHECK(wrap_angle_near(kPi) == kPi);
  CHECK(wrap_angle_near(-kPi) == kPi);
  CHECK(wrap_angle_near(0.25) == 0.25);
  CHECK(wrap_angle_near(3.5) == 3.5 - 2.0 * kPi);  // exactly one subtraction
  CHECK(wrap_angle_near(-3.5) == -3.5 + 2.0 * kPi);
  for (double a = -20.0; a < 20.0; a += 0.37) {
    const double w = wrap_angle_near(a);
    CHECK((w > -kPi && w <= kPi));
    CHECK_THAT(w, WithinAbs(wrap_angle(a), 1e-12));
  }
}
