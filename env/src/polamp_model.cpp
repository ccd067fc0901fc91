#include "navenv/env/polamp_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "navenv/util/angle.hpp"

namespace navenv::polamp {
namespace {

// The reference's 2 pi and pi (math.pi); the same doubles as kPi.
constexpr double kTwoPi = 2.0 * kPi;

// utils_operations.py orientation: 0 collinear, 1 clockwise, 2 counter-clockwise.
int orientation(Point p, Point q, Point r) {
  const double val = (q.y - p.y) * (r.x - q.x) - (q.x - p.x) * (r.y - q.y);
  if (val > 0) return 1;
  if (val < 0) return 2;
  return 0;
}

bool on_segment(Point p, Point q, Point r) {
  return q.x <= std::max(p.x, r.x) && q.x >= std::min(p.x, r.x) && q.y <= std::max(p.y, r.y) &&
         q.y >= std::min(p.y, r.y);
}

// utils_operations.py doIntersect.
bool do_intersect(Point p1, Point q1, Point p2, Point q2) {
  const int o1 = orientation(p1, q1, p2), o2 = orientation(p1, q1, q2);
  const int o3 = orientation(p2, q2, p1), o4 = orientation(p2, q2, q1);
  if (o1 != o2 && o3 != o4) return true;
  if (o1 == 0 && on_segment(p1, p2, q1)) return true;
  if (o2 == 0 && on_segment(p1, q2, q1)) return true;
  if (o3 == 0 && on_segment(p2, p1, q2)) return true;
  if (o4 == 0 && on_segment(p2, q1, q2)) return true;
  return false;
}

// utils_operations.py Line: a x + b y + c = 0, with the reference's choice of a and b.
struct Line {
  double a, b, c;
  Point start;
};
Line make_line(Point s, Point e) {
  const double dx = e.x - s.x, dy = e.y - s.y;
  double a, b;
  if (dx == 0) {
    b = 0;
    a = 1;
  } else if (dy == 0) {
    a = 0;
    b = 1;
  } else {
    b = 1;
    a = -dy / dx;
  }
  return Line{a, b, -a * s.x - b * s.y, s};
}

// Line.isIntersect: parallel lines give the other line's start.
Point intersect(const Line& l, const Line& o) {
  const double det = l.a * o.b - l.b * o.a;
  if (det == 0) return o.start;
  const double det1 = -l.c * o.b + l.b * o.c;
  const double det2 = -l.a * o.c + l.c * o.a;
  return Point{det1 / det, det2 / det};
}

// utils_operations.py angleIntersection: is `angle` within the span [a1, a2] of atan2 angles
// (a span over pi with ends of opposite signs is the one through +-pi).
bool angle_within(double a1, double a2, double angle) {
  if (a1 == angle || a2 == angle) return true;
  if (a1 * a2 > 0) return !(angle <= a1 || angle >= a2);
  if (a2 - a1 > kPi) {
    if (angle < 0 && angle >= a1) return false;
    if (angle > 0 && angle <= a2) return false;
    return true;
  }
  return !(angle <= a1 || angle >= a2);
}

// The distance from the beam's start to where it meets `s` (whose line is `sl`), or a negative
// value if it does not.
double beam_hit(Point p1, Point q1, const Line& beam, const Segment& s, const Line& sl) {
  if (!do_intersect(p1, q1, s.p, s.q)) return -1.0;
  const Point i = intersect(beam, sl);
  const double dx = p1.x - i.x, dy = p1.y - i.y;
  return std::sqrt(dx * dx + dy * dy);
}
double beam_hit(Point p1, Point q1, const Line& beam, const Segment& s) {
  return beam_hit(p1, q1, beam, s, make_line(s.p, s.q));
}

// A kept side, its line and its angular span from the origin (get_relevant_segment with_angles).
struct Kept {
  double lo, hi;
  const Segment* side;
  Line line;
};

double dist2(Point a, Point b) { return (a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y); }

}  // namespace

double normalize_angle(double a) {
  double r = a + kPi;
  // For r in [0, 4 pi) fmod(r, 2 pi) is r or r - 2 pi, and r - 2 pi is exact there (Sterbenz):
  // the same bits without the division.
  if (r >= 0 && r < 2 * kTwoPi) {
    if (r >= kTwoPi) r -= kTwoPi;
    return r - kPi;
  }
  r = std::fmod(r, kTwoPi);
  if (r < 0) r += kTwoPi;
  return r - kPi;
}

Point front_axle(const VehicleConfig& v, const CarState& s) {
  return Point{s.x + v.wheelbase * std::cos(s.theta), s.y + v.wheelbase * std::sin(s.theta)};
}

CarState integrate(const VehicleConfig& v, const CarState& s, double a_raw, double omega_raw,
                   double* a_clipped, double* omega_clipped, bool* over_speed, bool* over_steer) {
  const double a = std::clamp(a_raw, -v.a_max, v.a_max);
  const double om = std::clamp(omega_raw, -v.omega_max, v.omega_max);
  *a_clipped = a;
  *omega_clipped = om;
  *over_speed = std::abs(a_raw) > v.a_max;
  *over_steer = std::abs(omega_raw) > v.omega_max;
  const Point f = front_axle(v, s);
  CarState n;
  n.v = std::clamp(s.v + v.dt * a, v.v_min, v.v_max);
  n.gamma = std::clamp(normalize_angle(s.gamma + om * v.dt), -v.gamma_max, v.gamma_max);
  const double fx = f.x + n.v * std::cos(s.theta + n.gamma) * v.dt;
  const double fy = f.y + n.v * std::sin(s.theta + n.gamma) * v.dt;
  n.theta = normalize_angle(s.theta + n.v / v.wheelbase * std::sin(n.gamma) * v.dt);
  n.x = fx - v.wheelbase * std::cos(n.theta);
  n.y = fy - v.wheelbase * std::sin(n.theta);
  return n;
}

Box box_sides(double cx, double cy, double theta, double hl, double hw) {
  const double c = std::cos(theta), s = std::sin(theta);
  const double lx[4] = {-hl, hl, hl, -hl}, ly[4] = {-hw, -hw, hw, hw};
  Point v[4];
  for (int i = 0; i < 4; ++i) v[i] = Point{c * lx[i] - s * ly[i] + cx, s * lx[i] + c * ly[i] + cy};
  return Box{{{v[0], v[1]}, {v[1], v[2]}, {v[2], v[3]}, {v[3], v[0]}}};
}

double beam_to_sides(Point o, double angle, std::span<const Segment> sides, double range_max) {
  const Point q{o.x + range_max * std::cos(angle), o.y + range_max * std::sin(angle)};
  const Line beam = make_line(o, q);
  double d = range_max;
  for (const Segment& s : sides)
    if (const double h = beam_hit(o, q, beam, s); h >= 0) d = std::min(d, h);
  return d;
}

double cast_beams(std::span<const Box> obstacles, std::span<const Segment> walls, Point o,
                  double theta, int n_rays, double range_max, double reach, double* ranges,
                  double* work, int* hit) {
  // Each beam's angle, far end and line, once (work: 6 n_rays doubles).
  double* angles = work;
  double* qx = work + n_rays;
  double* qy = work + 2 * n_rays;
  double* la = work + 3 * n_rays;
  double* lb = work + 4 * n_rays;
  double* lc = work + 5 * n_rays;
  const double step = kTwoPi / n_rays;
  for (int k = 0; k < n_rays; ++k) {
    angles[k] = normalize_angle(theta + k * step);
    double sn, cs;
    ::sincos(angles[k], &sn, &cs);  // glibc's, the same values as its sin and cos
    qx[k] = o.x + range_max * cs;
    qy[k] = o.y + range_max * sn;
    const Line l = make_line(o, {qx[k], qy[k]});
    la[k] = l.a;
    lb[k] = l.b;
    lc[k] = l.c;
    ranges[k] = range_max;
  }
  auto beam_line = [&](int k) { return Line{la[k], lb[k], lc[k], o}; };
  // Obstacle-major: a beam's range is the minimum over the sides it meets, whatever the order.
  for (std::size_t i = 0; i < obstacles.size(); ++i) {
    hit[i] = 0;
    const Box& box = obstacles[i];
    // A box wholly beyond range_max meets no beam (its bounding box is already that far).
    double xlo = box[0].p.x, xhi = xlo, ylo = box[0].p.y, yhi = ylo;
    for (const Segment& s : box) {
      xlo = std::min(xlo, s.p.x), xhi = std::max(xhi, s.p.x);
      ylo = std::min(ylo, s.p.y), yhi = std::max(yhi, s.p.y);
    }
    const double ex = std::max({xlo - o.x, 0.0, o.x - xhi}),
                 ey = std::max({ylo - o.y, 0.0, o.y - yhi});
    if (ex * ex + ey * ey > range_max * range_max * (1 + 1e-9)) continue;
    // get_relevant_segment: the two sides with the nearest end (ties kept in the sides'
    // order), or the one whose angular span holds the other's.
    double key[4];
    int order[4] = {0, 1, 2, 3};
    for (int k = 0; k < 4; ++k) key[k] = std::min(dist2(o, box[k].p), dist2(o, box[k].q));
    // Insertion sort: stable, and unlike std::stable_sort it never allocates a buffer.
    for (int k = 1; k < 4; ++k)
      for (int j = k; j > 0 && key[order[j]] < key[order[j - 1]]; --j)
        std::swap(order[j], order[j - 1]);
    Kept two[2];
    for (int k = 0; k < 2; ++k) {
      const Segment& s = box[static_cast<std::size_t>(order[k])];
      const double a1 = std::atan2(s.p.y - o.y, s.p.x - o.x);
      const double a2 = std::atan2(s.q.y - o.y, s.q.x - o.x);
      two[k] = Kept{std::min(a1, a2), std::max(a1, a2), &s, make_line(s.p, s.q)};
    }
    int first = 0, count = 2;
    if (angle_within(two[0].lo, two[0].hi, two[1].lo) &&
        angle_within(two[0].lo, two[0].hi, two[1].hi))
      count = 1;
    else if (angle_within(two[1].lo, two[1].hi, two[0].lo) &&
             angle_within(two[1].lo, two[1].hi, two[0].hi))
      first = 1, count = 1;
    for (int j = first; j < first + count; ++j) {
      // Only the rays near the side's span can pass angle_within (and only those that pass can
      // meet the side): a ray of margin on each side of it, then the reference's own tests.
      const Kept& kept = two[j];
      const bool through_pi = !(kept.lo * kept.hi > 0) && kept.hi - kept.lo > kPi;
      const double from = through_pi ? kept.hi : kept.lo;
      const double width = through_pi ? kept.lo + kTwoPi - kept.hi : kept.hi - kept.lo;
      double rel = std::fmod(from - theta, kTwoPi);
      if (rel < 0) rel += kTwoPi;
      const int k_first = static_cast<int>(std::floor(rel / step)) - 1;
      const int span = std::min(n_rays, static_cast<int>(std::ceil(width / step)) + 3);
      for (int m = 0; m < span; ++m) {
        const int k = ((k_first + m) % n_rays + n_rays) % n_rays;
        if (!angle_within(kept.lo, kept.hi, angles[k])) continue;
        const double h = beam_hit(o, {qx[k], qy[k]}, beam_line(k), *kept.side, kept.line);
        if (h < 0) continue;
        ranges[k] = std::min(ranges[k], h);
        if (h < reach) hit[i] = 1;
      }
    }
  }
  for (int k = 0; k < n_rays && !walls.empty(); ++k)
    for (const Segment& w : walls)
      if (const double h = beam_hit(o, {qx[k], qy[k]}, beam_line(k), w); h >= 0)
        ranges[k] = std::min(ranges[k], h);
  double min_range = std::numeric_limits<double>::infinity();
  for (int k = 0; k < n_rays; ++k) min_range = std::min(min_range, ranges[k]);
  return min_range;
}

bool boxes_intersect(const Box& a, const Box& b) {
  double axes[8][2];
  auto add_axes = [&](const Box& box, int first) {
    for (int i = 0; i < 4; ++i) {
      const Point cur = box[i].p, next = box[(i + 1) % 4].p;
      const double ex = next.x - cur.x, ey = next.y - cur.y;
      const double norm = std::sqrt(ex * ex + ey * ey) + 1e-6;
      axes[first + i][0] = -(ey / norm);
      axes[first + i][1] = ex / norm;
    }
  };
  add_axes(a, 0);
  add_axes(b, 4);
  auto project = [](const Box& box, const double* axis, double& lo, double& hi) {
    lo = std::numeric_limits<double>::infinity();
    hi = -std::numeric_limits<double>::infinity();
    for (const Segment& s : box) {
      const double p = axis[0] * s.p.x + axis[1] * s.p.y;
      lo = std::min(lo, p);
      hi = std::max(hi, p);
    }
  };
  for (const auto& axis : axes) {
    double alo, ahi, blo, bhi;
    project(a, axis, alo, ahi);
    project(b, axis, blo, bhi);
    if (alo > bhi || blo > ahi) return false;
  }
  return true;
}

double collision_reach(const VehicleConfig& v) {
  return std::hypot(v.wheelbase / 2.0 + v.length / 2.0, v.width / 2.0);
}

void frame_tail(const VehicleConfig& v, const CarState& s, const CarState& goal, double a_prev,
                double omega_prev, float* tail) {
  // Transformation.rotate(current, goal): the line from the front axle to the goal's.
  const Point f = front_axle(v, s), g = front_axle(v, goal);
  const double line = std::atan2(g.y - f.y, g.x - f.x);
  const double gx = g.x - f.x, gy = g.y - f.y;
  const double c = std::cos(line), sn = std::sin(line);
  const double ts = normalize_angle(s.theta - line), tg = normalize_angle(goal.theta - line);
  tail[0] = static_cast<float>(c * gx + sn * gy);
  tail[1] = static_cast<float>(-sn * gx + c * gy);
  tail[2] = static_cast<float>(normalize_angle(ts - tg));
  tail[3] = static_cast<float>(goal.v - s.v);
  tail[4] = static_cast<float>(goal.gamma - s.gamma);
  tail[5] = static_cast<float>(ts);
  tail[6] = static_cast<float>(s.v);
  tail[7] = static_cast<float>(s.gamma);
  tail[8] = static_cast<float>(a_prev);
  tail[9] = static_cast<float>(omega_prev);
}

}  // namespace navenv::polamp
