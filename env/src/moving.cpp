#include "navenv/env/moving.hpp"

#include <cmath>
#include <stdexcept>

#include "navenv/util/angle.hpp"

namespace navenv {

const char* motion_name(Motion m) {
  switch (m) {
    case Motion::constant: return "constant";
    case Motion::waypoints: return "waypoints";
    case Motion::shuttle: return "shuttle";
  }
  return "constant";
}

Motion parse_motion(const std::string& s) {
  if (s == "constant") return Motion::constant;
  if (s == "waypoints") return Motion::waypoints;
  if (s == "shuttle") return Motion::shuttle;
  throw std::invalid_argument("unknown motion '" + s +
                              "' (expected constant, waypoints or shuttle)");
}

namespace {

// The pose `s` metres along the polyline (x, y) -> path[0] -> ...; past its end, the last
// point with v 0.
MoverState along_path(const MovingObstacle& m, double s) {
  double px = m.x, py = m.y;
  MoverState st{m.x, m.y, 0.0, m.v};
  for (const Point2& q : m.path) {
    const double dx = q.x - px, dy = q.y - py, len = std::hypot(dx, dy);
    st.theta = std::atan2(dy, dx);
    if (s < len) {
      st.x = px + dx * (s / len);
      st.y = py + dy * (s / len);
      return st;
    }
    s -= len;
    px = q.x;
    py = q.y;
  }
  st.x = px;
  st.y = py;
  st.v = 0.0;
  return st;
}

MoverState shuttle_at(const MovingObstacle& m, double s) {
  const Point2& to = m.path.front();
  const double dx = to.x - m.x, dy = to.y - m.y, len = std::hypot(dx, dy);
  const double u = std::fmod(s, 2.0 * len);
  const bool out = u < len;
  const double d = out ? u : 2.0 * len - u;
  return MoverState{m.x + dx * (d / len), m.y + dy * (d / len), std::atan2(dy, dx),
                    out ? m.v : -m.v};
}

}  // namespace

MoverState mover_start(const MovingObstacle& m) {
  switch (m.motion) {
    case Motion::constant: return MoverState{m.x, m.y, wrap_angle(m.theta), m.v};
    case Motion::waypoints: return along_path(m, 0.0);
    case Motion::shuttle: return shuttle_at(m, 0.0);
  }
  return {};
}

MoverState mover_step(const MovingObstacle& m, const MoverState& prev, int k, double dt) {
  const double s = static_cast<double>(k) * m.v * dt;  // a closed form: no drift over steps
  switch (m.motion) {
    case Motion::constant: {
      MoverState n = prev;
      n.x = prev.x + prev.v * std::cos(prev.theta) * dt;
      n.y = prev.y + prev.v * std::sin(prev.theta) * dt;
      n.theta = wrap_angle(prev.theta + prev.v / m.wheelbase * std::tan(m.steer) * dt);
      return n;
    }
    case Motion::waypoints: return along_path(m, s);
    case Motion::shuttle: return shuttle_at(m, s);
  }
  return prev;
}

std::vector<MoverState> mover_trajectory(const MovingObstacle& m, int steps, double dt) {
  std::vector<MoverState> out;
  out.reserve(static_cast<std::size_t>(steps) + 1);
  out.push_back(mover_start(m));
  for (int k = 1; k <= steps; ++k) out.push_back(mover_step(m, out.back(), k, dt));
  return out;
}

}  // namespace navenv
