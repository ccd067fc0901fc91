#include "navenv/env/scenario.hpp"

#include <box2d/b2_distance.h>
#include <box2d/box2d.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "navenv/util/angle.hpp"

namespace navenv {

struct Obstacle {
  b2PolygonShape shape;  // box in body coordinates, radius 0 (exact geometry)
  b2Transform xf;
  b2AABB aabb;    // exact, not Box2D's fattened tree box
  double cx, cy;  // centre and corners in world coordinates, for the lidar's sector cull
  double corner_x[4], corner_y[4];
};

struct MapGeometry {
  std::unique_ptr<b2World> world;
  std::vector<Obstacle> obstacles;  // fixture user data = index here
  std::vector<b2EdgeShape> edges;   // the four bounds, when the map has them
  std::optional<Bounds> bounds;
};

namespace {

// Above this many obstacles the broadphase tree culls candidates; below, a linear AABB scan
// of the flat table is cheaper than the tree walk with its virtual callback.
constexpr std::size_t kTreeThreshold = 16;

b2PolygonShape make_box(double half_length, double half_width) {
  b2PolygonShape s;
  s.SetAsBox(static_cast<float>(half_length), static_cast<float>(half_width));
  s.m_radius = 0.0f;  // Box2D's default skin (2 * linearSlop) would make contact 2 cm early
  return s;
}

b2Transform make_xf(double x, double y, double theta) {
  return b2Transform(b2Vec2(static_cast<float>(x), static_cast<float>(y)),
                     b2Rot(static_cast<float>(theta)));
}

b2AABB rect_aabb(double cx, double cy, double theta, double hl, double hw) {
  const double c = std::abs(std::cos(theta)), s = std::abs(std::sin(theta));
  const double ex = hl * c + hw * s, ey = hl * s + hw * c;
  b2AABB a;
  a.lowerBound.Set(static_cast<float>(cx - ex), static_cast<float>(cy - ey));
  a.upperBound.Set(static_cast<float>(cx + ex), static_cast<float>(cy + ey));
  return a;
}

Obstacle make_obstacle(const Rect& r) {
  Obstacle o{make_box(r.half_length, r.half_width),
             make_xf(r.cx, r.cy, r.theta),
             rect_aabb(r.cx, r.cy, r.theta, r.half_length, r.half_width),
             r.cx,
             r.cy,
             {},
             {}};
  const double c = std::cos(r.theta), s = std::sin(r.theta);
  const double lx[4] = {r.half_length, -r.half_length, -r.half_length, r.half_length};
  const double ly[4] = {r.half_width, r.half_width, -r.half_width, -r.half_width};
  for (int i = 0; i < 4; ++i) {
    o.corner_x[i] = r.cx + c * lx[i] - s * ly[i];
    o.corner_y[i] = r.cy + s * lx[i] + c * ly[i];
  }
  return o;
}

// atan2 within about 2e-4 rad (minimax polynomial): only for the lidar's sector cull, where a
// whole ray of margin (2 pi / n_rays) absorbs the error. Exact angles never come from it.
double cull_atan2(double y, double x) {
  const double ax = std::abs(x), ay = std::abs(y);
  const double mx = std::max(ax, ay), mn = std::min(ax, ay);
  if (mx == 0.0) return 0.0;
  const double a = mn / mx, s = a * a;
  double r = ((-0.0464964749 * s + 0.15931422) * s - 0.327622764) * s * a + a;
  if (ay > ax) r = 0.5 * kPi - r;
  if (x < 0.0) r = kPi - r;
  return y < 0.0 ? -r : r;
}

bool outside_bounds(const Bounds& b, const b2AABB& car) {
  return car.lowerBound.x < b.xmin || car.lowerBound.y < b.ymin || car.upperBound.x > b.xmax ||
         car.upperBound.y > b.ymax;
}

struct CarGeom {
  b2PolygonShape shape;
  b2Transform xf;
  b2AABB aabb;
};

CarGeom car_geom(const VehicleConfig& v, const BodyPose& p) {
  return CarGeom{make_box(0.5 * v.length, 0.5 * v.width), make_xf(p.cx, p.cy, p.theta),
                 rect_aabb(p.cx, p.cy, p.theta, 0.5 * v.length, 0.5 * v.width)};
}

bool overlaps(const CarGeom& car, const Obstacle& o) {
  return b2TestOverlap(car.aabb, o.aabb) && b2TestOverlap(&car.shape, 0, &o.shape, 0, car.xf, o.xf);
}

// Collects into `out` the obstacles whose box meets `box`; returns how many.
int candidates(const MapGeometry& g, const b2AABB& box, int* out) {
  int n = 0;
  if (g.obstacles.size() <= kTreeThreshold) {
    for (std::size_t i = 0; i < g.obstacles.size(); ++i)
      if (b2TestOverlap(box, g.obstacles[i].aabb)) out[n++] = static_cast<int>(i);
    return n;
  }
  struct Query final : b2QueryCallback {
    const MapGeometry* g;
    const b2AABB* box;
    int* out;
    int n = 0;
    bool ReportFixture(b2Fixture* f) override {
      const auto i = static_cast<int>(f->GetUserData().pointer);
      if (b2TestOverlap(*box, g->obstacles[static_cast<std::size_t>(i)].aabb)) out[n++] = i;
      return true;
    }
  } q;
  q.g = &g;
  q.box = &box;
  q.out = out;
  g.world->QueryAABB(&q, box);
  std::sort(out, out + q.n);  // the tree's order is not ours to rely on
  return q.n;
}

}  // namespace

BodyPose body_pose(const VehicleConfig& v, const CarState& s) {
  const double off = v.centre_offset();
  return BodyPose{s.x + off * std::cos(s.theta), s.y + off * std::sin(s.theta), s.theta};
}

BodyPose lidar_pose(const EnvConfig& c, const CarState& s) {
  if (c.lidar.origin == LidarOrigin::body_centre) return body_pose(c.vehicle, s);
  const polamp::Point f = polamp::front_axle(c.vehicle, s);
  return BodyPose{f.x, f.y, s.theta};
}

bool car_collides(const VehicleConfig& v, const Map& map, const CarState& s) {
  const CarGeom car = car_geom(v, body_pose(v, s));
  if (map.bounds && outside_bounds(*map.bounds, car.aabb)) return true;
  for (const Rect& r : map.obstacles)
    if (overlaps(car, make_obstacle(r))) return true;
  return false;
}

bool car_overlaps(const VehicleConfig& v, const Rect& r, const CarState& s) {
  return overlaps(car_geom(v, body_pose(v, s)), make_obstacle(r));
}

Scenario::Scenario(Dataset dataset, EnvConfig config)
    : dataset_(std::move(dataset)), config_(std::move(config)) {
  const int n = config_.lidar.n_rays;
  const VehicleConfig& vc = config_.vehicle;
  const double hl = 0.5 * vc.length, hw = 0.5 * vc.width;
  // The lidar origin ahead of the body centre, along the car's axis.
  const double ox =
      config_.lidar.origin == LidarOrigin::body_centre ? 0.0 : vc.wheelbase - vc.centre_offset();
  body_k_.resize(n);
  safe_k_.resize(n);
  ray_cos_.resize(n);
  ray_sin_.resize(n);
  const double eps = config_.episode.r_safety;
  const polamp::Box inflated = polamp::box_sides(-ox, 0.0, 0.0, hl + eps, hw + eps);
  for (int k = 0; k < n; ++k) {
    const double a = 2.0 * kPi * k / n;
    ray_cos_[k] = std::cos(a);
    ray_sin_[k] = std::sin(a);
    const double c = ray_cos_[k], s = std::abs(ray_sin_[k]);
    const double tx = c > 1e-12    ? (hl - ox) / c
                      : c < -1e-12 ? (-hl - ox) / c
                                   : std::numeric_limits<double>::infinity();
    const double ty = s > 1e-12 ? hw / s : std::numeric_limits<double>::infinity();
    body_k_[k] = std::min(tx, ty);
    // generation_min_rays: a beam of the reference's own angles against every inflated side.
    safe_k_[k] = polamp::beam_to_sides({0.0, 0.0}, polamp::normalize_angle(k * (2.0 * kPi / n)),
                                       inflated, config_.lidar.range_max);
  }

  for (const Map& m : dataset_.maps) {
    auto g = std::make_unique<MapGeometry>();
    g->world = std::make_unique<b2World>(b2Vec2(0.0f, 0.0f));
    g->bounds = m.bounds;
    for (std::size_t i = 0; i < m.obstacles.size(); ++i) {
      const Rect& r = m.obstacles[i];
      Obstacle o = make_obstacle(r);
      b2BodyDef bd;  // static by default
      bd.position = o.xf.p;
      bd.angle = static_cast<float>(r.theta);
      b2Body* body = g->world->CreateBody(&bd);
      b2FixtureDef fd;
      fd.shape = &o.shape;
      fd.userData.pointer = i;
      body->CreateFixture(&fd);
      g->obstacles.push_back(o);
    }
    if (m.bounds) {
      const auto& b = *m.bounds;
      const b2Vec2 c[4] = {{static_cast<float>(b.xmin), static_cast<float>(b.ymin)},
                           {static_cast<float>(b.xmax), static_cast<float>(b.ymin)},
                           {static_cast<float>(b.xmax), static_cast<float>(b.ymax)},
                           {static_cast<float>(b.xmin), static_cast<float>(b.ymax)}};
      b2BodyDef bd;
      b2Body* body = g->world->CreateBody(&bd);
      for (int e = 0; e < 4; ++e) {
        b2EdgeShape edge;
        edge.SetTwoSided(c[e], c[(e + 1) % 4]);
        edge.m_radius = 0.0f;
        b2FixtureDef fd;
        fd.shape = &edge;
        fd.isSensor = true;  // bounds are seen by the lidar; leaving them is tested exactly
        fd.userData.pointer = static_cast<uintptr_t>(-1);
        body->CreateFixture(&fd);
        g->edges.push_back(edge);
      }
    }
    max_obstacles_ = std::max(max_obstacles_, static_cast<int>(m.obstacles.size()));
    maps_.push_back(std::move(g));
    auto& boxes = polamp_boxes_.emplace_back();
    for (const Rect& r : m.obstacles)
      boxes.push_back(polamp::box_sides(r.cx, r.cy, r.theta, r.half_length, r.half_width));
    auto& walls = polamp_walls_.emplace_back();
    if (m.bounds) {
      const auto& b = *m.bounds;
      const polamp::Point c[4] = {
          {b.xmin, b.ymin}, {b.xmax, b.ymin}, {b.xmax, b.ymax}, {b.xmin, b.ymax}};
      for (int e = 0; e < 4; ++e) walls.push_back({c[e], c[(e + 1) % 4]});
    }
  }

  // A config may change the vehicle after the dataset was validated: re-check the starts.
  for (Split s : {Split::train, Split::val}) {
    const auto& tasks = dataset_.tasks(s);
    for (std::size_t i = 0; i < tasks.size(); ++i) {
      const Task& t = tasks[i];
      const std::string where = "dataset '" + dataset_.name + "': splits." + split_name(s) + "[" +
                                std::to_string(i) + "]";
      if (car_collides(config_.vehicle, dataset_.maps[t.map], t.start))
        throw std::runtime_error(where + ".start collides with map " + std::to_string(t.map) +
                                 " under this env config's vehicle");
      for (std::size_t k = 0; k < t.moving.size(); ++k)
        if (car_overlaps(config_.vehicle, mover_rect(t.moving[k], mover_start(t.moving[k])),
                         t.start))
          throw std::runtime_error(where + ".moving[" + std::to_string(k) +
                                   "] overlaps the start under this env config's vehicle");
      max_moving_ = std::max(max_moving_, static_cast<int>(t.moving.size()));
    }
  }
  // The reference's beams and collision test know static boxes only (its moving-obstacle
  // hooks are dead code: docs/notes/2026-12-dynamic-obstacles-in-the-reference.md).
  if (max_moving_ > 0 && (config_.lidar.model != LidarModel::box2d ||
                          config_.episode.collision_test != CollisionTest::exact))
    throw std::runtime_error("dataset '" + dataset_.name +
                             "' has moving obstacles, which lidar.model \"polamp\" and "
                             "episode.collision_test \"polamp_beams\" do not model");
}

Scenario::~Scenario() = default;

double Scenario::cast_lidar(int map, const BodyPose& pose, float* ranges, int* scratch,
                            std::span<const Rect> moving) const {
  const MapGeometry& g = *maps_[static_cast<std::size_t>(map)];
  const int n = config_.lidar.n_rays;
  const double rmax = config_.lidar.range_max;
  b2AABB disc;
  disc.lowerBound.Set(static_cast<float>(pose.cx - rmax), static_cast<float>(pose.cy - rmax));
  disc.upperBound.Set(static_cast<float>(pose.cx + rmax), static_cast<float>(pose.cy + rmax));
  const int nc = candidates(g, disc, scratch);

  const double c = std::cos(pose.theta), s = std::sin(pose.theta);
  const double ray_step = 2.0 * kPi / n;
  b2RayCastInput in;
  in.p1.Set(static_cast<float>(pose.cx), static_cast<float>(pose.cy));
  auto cast = [&](int k, const b2Shape& shape, const b2Transform& xf) {
    const double dx = rmax * (c * ray_cos_[k] - s * ray_sin_[k]);
    const double dy = rmax * (s * ray_cos_[k] + c * ray_sin_[k]);
    in.p2.Set(static_cast<float>(pose.cx + dx), static_cast<float>(pose.cy + dy));
    in.maxFraction = ranges[k];
    b2RayCastOutput out;
    if (shape.RayCast(&out, in, xf, 0)) ranges[k] = std::min(ranges[k], out.fraction);
  };
  for (int k = 0; k < n; ++k) ranges[k] = 1.0f;  // fractions of range_max until the end

  // Obstacle-major: each obstacle is cast only on the rays of the angular sector it spans
  // from the origin (one ray of margin each side). The nearest hit per ray does not depend on
  // the order, so this equals casting every ray against every obstacle.
  // Inlined: as a call it made the static step 3 % slower (navenv-env-bench, same-run ratio).
  auto cast_obstacle = [&](const Obstacle& o) __attribute__((always_inline)) {
    int k_first = 0, count = n;
    const bool inside_box = pose.cx >= o.aabb.lowerBound.x && pose.cx <= o.aabb.upperBound.x &&
                            pose.cy >= o.aabb.lowerBound.y && pose.cy <= o.aabb.upperBound.y;
    if (!inside_box) {  // a convex body outside its box spans less than pi from the origin
      const double base = cull_atan2(o.cy - pose.cy, o.cx - pose.cx);
      double lo = 0.0, hi = 0.0;
      for (int q = 0; q < 4; ++q) {
        const double rel =
            wrap_angle_near(cull_atan2(o.corner_y[q] - pose.cy, o.corner_x[q] - pose.cx) - base);
        lo = std::min(lo, rel);
        hi = std::max(hi, rel);
      }
      const double a0 = wrap_angle_near(base - pose.theta) + lo,
                   a1 = wrap_angle_near(base - pose.theta) + hi;
      k_first = static_cast<int>(std::floor(a0 / ray_step)) - 1;
      count = std::min(n, static_cast<int>(std::ceil(a1 / ray_step)) + 1 - k_first + 1);
    }
    for (int j = 0; j < count; ++j) {
      const int k = ((k_first + j) % n + n) % n;
      cast(k, o.shape, o.xf);
    }
  };
  for (int i = 0; i < nc; ++i) cast_obstacle(g.obstacles[static_cast<std::size_t>(scratch[i])]);
  // Moving boxes: built here from their pose (a value, no allocation), culled by the disc.
  for (const Rect& r : moving) {
    const Obstacle o = make_obstacle(r);
    if (b2TestOverlap(disc, o.aabb)) cast_obstacle(o);
  }
  const b2Transform identity(b2Vec2_zero, b2Rot(0.0f));
  for (const b2EdgeShape& e : g.edges)
    for (int k = 0; k < n; ++k) cast(k, e, identity);

  double min_clear = std::numeric_limits<double>::infinity();
  for (int k = 0; k < n; ++k) {
    const double range = static_cast<double>(ranges[k]) * rmax;
    ranges[k] = static_cast<float>(range);
    min_clear = std::min(min_clear, range - body_k_[static_cast<std::size_t>(k)]);
  }
  return min_clear;
}

double Scenario::cast_polamp(int map, const BodyPose& pose, double* ranges, double* work,
                             int* hit) const {
  const auto m = static_cast<std::size_t>(map);
  return polamp::cast_beams(polamp_boxes_[m], polamp_walls_[m], {pose.cx, pose.cy}, pose.theta,
                            config_.lidar.n_rays, config_.lidar.range_max,
                            polamp::collision_reach(config_.vehicle), ranges, work, hit);
}

bool Scenario::collides_polamp(int map, const BodyPose& pose, double min_range,
                               const int* hit) const {
  const MapGeometry& g = *maps_[static_cast<std::size_t>(map)];
  const VehicleConfig& v = config_.vehicle;
  if (g.bounds && outside_bounds(*g.bounds, car_geom(v, pose).aabb)) return true;
  if (polamp::collision_reach(v) < min_range) return false;
  const polamp::Box car =
      polamp::box_sides(pose.cx, pose.cy, pose.theta, 0.5 * v.length, 0.5 * v.width);
  const auto& boxes = polamp_boxes_[static_cast<std::size_t>(map)];
  for (std::size_t i = 0; i < boxes.size(); ++i)
    if (hit[i] && polamp::boxes_intersect(boxes[i], car)) return true;
  return false;
}

bool Scenario::collides(int map, const BodyPose& pose, int* scratch) const {
  const MapGeometry& g = *maps_[static_cast<std::size_t>(map)];
  const CarGeom car = car_geom(config_.vehicle, pose);
  if (g.bounds && outside_bounds(*g.bounds, car.aabb)) return true;
  const int nc = candidates(g, car.aabb, scratch);
  for (int i = 0; i < nc; ++i)
    if (b2TestOverlap(&car.shape, 0, &g.obstacles[static_cast<std::size_t>(scratch[i])].shape, 0,
                      car.xf, g.obstacles[static_cast<std::size_t>(scratch[i])].xf))
      return true;
  return false;
}

bool Scenario::collides_moving(const BodyPose& pose, std::span<const Rect> moving) const {
  if (moving.empty()) return false;
  const CarGeom car = car_geom(config_.vehicle, pose);
  for (const Rect& r : moving)
    if (overlaps(car, make_obstacle(r))) return true;
  return false;
}

double Scenario::moving_distance(const BodyPose& pose, std::span<const Rect> moving) const {
  double best = std::numeric_limits<double>::infinity();
  if (moving.empty()) return best;
  const CarGeom car = car_geom(config_.vehicle, pose);
  for (const Rect& r : moving) {
    const Obstacle o = make_obstacle(r);
    b2DistanceInput in;
    in.proxyA.Set(&car.shape, 0);
    in.proxyB.Set(&o.shape, 0);
    in.transformA = car.xf;
    in.transformB = o.xf;
    in.useRadii = false;
    b2SimplexCache cache;
    cache.count = 0;
    b2DistanceOutput out;
    b2Distance(&out, &cache, &in);
    best = std::min(best, static_cast<double>(out.distance));
  }
  return best;
}

}  // namespace navenv
