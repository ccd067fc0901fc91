#include "navenv/env/scenario.hpp"

#include <box2d/box2d.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace navenv {

struct Obstacle {
  b2PolygonShape shape;  // box in body coordinates, radius 0 (exact geometry)
  b2Transform xf;
  b2AABB aabb;           // exact, not Box2D's fattened tree box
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
  return Obstacle{make_box(r.half_length, r.half_width), make_xf(r.cx, r.cy, r.theta),
                  rect_aabb(r.cx, r.cy, r.theta, r.half_length, r.half_width)};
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

// Slab test: can segment p + t d, t in [0, tmax], reach box? Cheap rejection before the
// exact Box2D ray cast.
inline bool segment_hits_box(float px, float py, float dx, float dy, float tmax, const b2AABB& b) {
  float t0 = 0.0f, t1 = tmax;
  if (dx != 0.0f) {
    const float inv = 1.0f / dx;
    float ta = (b.lowerBound.x - px) * inv, tb = (b.upperBound.x - px) * inv;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  } else if (px < b.lowerBound.x || px > b.upperBound.x) {
    return false;
  }
  if (dy != 0.0f) {
    const float inv = 1.0f / dy;
    float ta = (b.lowerBound.y - py) * inv, tb = (b.upperBound.y - py) * inv;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  } else if (py < b.lowerBound.y || py > b.upperBound.y) {
    return false;
  }
  return t0 <= t1;
}

}  // namespace

BodyPose body_pose(const VehicleConfig& v, const CarState& s) {
  const double off = v.centre_offset();
  return BodyPose{s.x + off * std::cos(s.theta), s.y + off * std::sin(s.theta), s.theta};
}

bool car_collides(const VehicleConfig& v, const Map& map, const CarState& s) {
  const CarGeom car = car_geom(v, body_pose(v, s));
  if (map.bounds && outside_bounds(*map.bounds, car.aabb)) return true;
  for (const Rect& r : map.obstacles)
    if (overlaps(car, make_obstacle(r))) return true;
  return false;
}

Scenario::Scenario(Dataset dataset, EnvConfig config)
    : dataset_(std::move(dataset)), config_(std::move(config)) {
  const int n = config_.lidar.n_rays;
  const double hl = 0.5 * config_.vehicle.length, hw = 0.5 * config_.vehicle.width;
  body_k_.resize(n);
  ray_cos_.resize(n);
  ray_sin_.resize(n);
  for (int k = 0; k < n; ++k) {
    const double a = 2.0 * kPi * k / n;
    ray_cos_[k] = std::cos(a);
    ray_sin_[k] = std::sin(a);
    const double c = std::abs(ray_cos_[k]), s = std::abs(ray_sin_[k]);
    const double tx = c > 1e-12 ? hl / c : std::numeric_limits<double>::infinity();
    const double ty = s > 1e-12 ? hw / s : std::numeric_limits<double>::infinity();
    body_k_[k] = std::min(tx, ty);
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
  }

  // A config may change the vehicle after the dataset was validated: re-check the starts.
  for (Split s : {Split::train, Split::val}) {
    const auto& tasks = dataset_.tasks(s);
    for (std::size_t i = 0; i < tasks.size(); ++i)
      if (car_collides(config_.vehicle, dataset_.maps[tasks[i].map], tasks[i].start))
        throw std::runtime_error("dataset '" + dataset_.name + "': splits." + split_name(s) + "[" +
                                 std::to_string(i) + "].start collides with map " +
                                 std::to_string(tasks[i].map) + " under this env config's vehicle");
  }
}

Scenario::~Scenario() = default;

const b2World& Scenario::world(int map) const { return *maps_.at(map)->world; }

double Scenario::cast_lidar(int map, const BodyPose& pose, float* ranges, int* scratch) const {
  const MapGeometry& g = *maps_[static_cast<std::size_t>(map)];
  const int n = config_.lidar.n_rays;
  const double rmax = config_.lidar.range_max;
  b2AABB disc;
  disc.lowerBound.Set(static_cast<float>(pose.cx - rmax), static_cast<float>(pose.cy - rmax));
  disc.upperBound.Set(static_cast<float>(pose.cx + rmax), static_cast<float>(pose.cy + rmax));
  const int nc = candidates(g, disc, scratch);

  const double c = std::cos(pose.theta), s = std::sin(pose.theta);
  b2RayCastInput in;
  in.p1.Set(static_cast<float>(pose.cx), static_cast<float>(pose.cy));
  in.maxFraction = 1.0f;
  double min_clear = std::numeric_limits<double>::infinity();
  for (int k = 0; k < n; ++k) {
    const double dx = rmax * (c * ray_cos_[k] - s * ray_sin_[k]);
    const double dy = rmax * (s * ray_cos_[k] + c * ray_sin_[k]);
    in.p2.Set(static_cast<float>(pose.cx + dx), static_cast<float>(pose.cy + dy));
    const float fdx = in.p2.x - in.p1.x, fdy = in.p2.y - in.p1.y;
    float best = 1.0f;
    for (int i = 0; i < nc; ++i) {
      const Obstacle& o = g.obstacles[static_cast<std::size_t>(scratch[i])];
      if (!segment_hits_box(in.p1.x, in.p1.y, fdx, fdy, best, o.aabb)) continue;
      b2RayCastOutput out;
      in.maxFraction = best;
      if (o.shape.b2PolygonShape::RayCast(&out, in, o.xf, 0)) best = std::min(best, out.fraction);
    }
    for (const b2EdgeShape& e : g.edges) {
      b2RayCastOutput out;
      in.maxFraction = best;
      if (e.b2EdgeShape::RayCast(&out, in, b2Transform(b2Vec2_zero, b2Rot(0.0f)), 0))
        best = std::min(best, out.fraction);
    }
    const double range = static_cast<double>(best) * rmax;
    ranges[k] = static_cast<float>(range);
    min_clear = std::min(min_clear, range - body_k_[static_cast<std::size_t>(k)]);
  }
  return min_clear;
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

}  // namespace navenv
