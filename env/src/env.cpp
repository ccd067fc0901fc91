#include "navenv/env/env.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstring>
#include <limits>

#include "navenv/util/angle.hpp"

namespace navenv {
namespace {

bool finite(const CarState& s) {
  return std::isfinite(s.x) && std::isfinite(s.y) && std::isfinite(s.theta) && std::isfinite(s.v) &&
         std::isfinite(s.gamma);
}

double goal_distance(const CarState& s, const CarState& g) {
  return std::hypot(g.x - s.x, g.y - s.y);
}

// Writes the non-lidar tail of a frame (spec section 6) after the n_rays ranges.
void write_frame_tail(const EnvState& st, const CarState& goal, float* tail) {
  const CarState& s = st.car;
  const double c = std::cos(s.theta), sn = std::sin(s.theta);
  const double gx = goal.x - s.x, gy = goal.y - s.y;
  tail[0] = static_cast<float>(c * gx + sn * gy);
  tail[1] = static_cast<float>(-sn * gx + c * gy);
  tail[2] = static_cast<float>(wrap_angle(goal.theta - s.theta));
  tail[3] = static_cast<float>(goal.v - s.v);
  tail[4] = static_cast<float>(goal.gamma - s.gamma);
  tail[5] = static_cast<float>(s.theta);
  tail[6] = static_cast<float>(s.v);
  tail[7] = static_cast<float>(s.gamma);
  tail[8] = static_cast<float>(st.a_prev);
  tail[9] = static_cast<float>(st.omega_prev);
}

// The moving-obstacle slots of a frame (EpisodeConfig::observe_moving): the nearest movers
// within range_max, nearest first, relative to the car in its frame; empty slots are zeros.
void write_moving_slots(const EnvConfig& c, const EnvState& st, float* slots) {
  const int k_max = c.episode.observe_moving;
  std::fill(slots, slots + kMovingSlotDim * k_max, 0.0f);
  if (k_max == 0 || st.n_moving == 0) return;
  const CarState& car = st.car;
  const double r2max = c.lidar.range_max * c.lidar.range_max;
  int order[kMaxMovingPerTask];
  double d2[kMaxMovingPerTask];
  int n = 0;
  for (int i = 0; i < st.n_moving; ++i) {
    const MoverState& m = st.moving[static_cast<std::size_t>(i)];
    const double d = (m.x - car.x) * (m.x - car.x) + (m.y - car.y) * (m.y - car.y);
    if (!(d <= r2max)) continue;
    int j = n++;  // insertion by distance; ties keep the task's order
    for (; j > 0 && d2[j - 1] > d; --j) {
      d2[j] = d2[j - 1];
      order[j] = order[j - 1];
    }
    d2[j] = d;
    order[j] = i;
  }
  const double c0 = std::cos(car.theta), s0 = std::sin(car.theta);
  const double cvx = car.v * c0, cvy = car.v * s0;
  for (int j = 0; j < std::min(n, k_max); ++j) {
    const MoverState& m = st.moving[static_cast<std::size_t>(order[j])];
    const double px = m.x - car.x, py = m.y - car.y;
    const double vx = m.v * std::cos(m.theta) - cvx, vy = m.v * std::sin(m.theta) - cvy;
    float* q = slots + kMovingSlotDim * j;
    q[0] = 1.0f;
    q[1] = static_cast<float>(c0 * px + s0 * py);
    q[2] = static_cast<float>(-s0 * px + c0 * py);
    q[3] = static_cast<float>(c0 * vx + s0 * vy);
    q[4] = static_cast<float>(-s0 * vx + c0 * vy);
  }
}

std::span<const Rect> moving_rects(const EnvState& st) {
  return {st.moving_rects.data(), static_cast<std::size_t>(st.n_moving)};
}

// What the lidar of a step says besides its ranges.
struct Reading {
  double min_clearance = 0;  // as reported: EpisodeConfig::min_distance's measure
  double min_range = 0;      // the shortest range (LidarModel::polamp only)
  bool in_zone = false;      // inside the safety zone (EpisodeConfig::cost_zone)
};

// Fills the newest frame of `obs` (lidar and tail). With the reference's beams, st.scratch
// holds their collision candidates afterwards (Scenario::cast_polamp).
Reading observe(const Scenario& sc, EnvState& st, const CarState& goal, float* obs) {
  const EnvConfig& c = sc.config();
  const int fd = sc.frame_dim();
  const int n = c.lidar.n_rays;
  const int k = c.episode.frame_stack;
  float* frame = obs + static_cast<std::ptrdiff_t>(k - 1) * fd;
  const BodyPose pose = lidar_pose(c, st.car);
  Reading r;
  double clearance = 0;
  const auto body = sc.body_k();
  if (c.lidar.model == LidarModel::box2d) {
    clearance = st.n_moving > 0
                    ? sc.cast_lidar(st.map, pose, frame, st.scratch.data(), moving_rects(st))
                    : sc.cast_lidar(st.map, pose, frame, st.scratch.data());
    if (c.episode.min_distance == MinDistance::min_range)
      r.min_range = *std::min_element(frame, frame + n);
  } else {
    double* ranges = st.beams.data();
    r.min_range = sc.cast_polamp(st.map, pose, ranges, ranges + n, st.scratch.data());
    clearance = std::numeric_limits<double>::infinity();
    for (int i = 0; i < n; ++i) {
      frame[i] = static_cast<float>(ranges[i]);
      clearance = std::min(clearance, ranges[i] - body[static_cast<std::size_t>(i)]);
    }
  }
  if (c.episode.cost_zone == CostZone::clearance) {
    r.in_zone = clearance <= c.episode.r_safety;
  } else {  // generation_min_rays: in the zone unless every range clears the inflated box
    const auto safe = sc.safe_k();
    for (int i = 0; i < n && !r.in_zone; ++i) {
      const double range = c.lidar.model == LidarModel::box2d
                               ? static_cast<double>(frame[i])
                               : st.beams[static_cast<std::size_t>(i)];
      r.in_zone = !(range > safe[static_cast<std::size_t>(i)]);
    }
  }
  r.min_clearance = c.episode.min_distance == MinDistance::clearance ? clearance : r.min_range;
  if (c.episode.observation == ObservationFrame::car)
    write_frame_tail(st, goal, frame + n);
  else
    polamp::frame_tail(c.vehicle, st.car, goal, st.a_prev, st.omega_prev, frame + n);
  write_moving_slots(c, st, frame + n + 10);
  return r;
}

// The distance the goal test and the progress term use (EpisodeConfig::goal_point).
double goal_distance(const EnvConfig& c, const CarState& s, const CarState& g) {
  if (c.episode.goal_point == GoalPoint::rear_axle) return goal_distance(s, g);
  const polamp::Point a = polamp::front_axle(c.vehicle, s), b = polamp::front_axle(c.vehicle, g);
  return std::hypot(b.x - a.x, b.y - a.y);
}

// The wrapper's map edge: the front axle outside EpisodeConfig::edge_box.
bool off_edge(const EnvConfig& c, const CarState& s) {
  if (!c.episode.edge_box) return false;
  const auto& b = *c.episode.edge_box;
  const polamp::Point f = polamp::front_axle(c.vehicle, s);
  return f.x < b[0] || f.y < b[1] || f.x > b[2] || f.y > b[3];
}

// Frame stack: obs = [history, newest]; then history drops its oldest frame.
void stack_frames(const Scenario& sc, EnvState& st, float* obs) {
  const int k = sc.config().episode.frame_stack;
  if (k == 1) return;
  const auto fd = static_cast<std::size_t>(sc.frame_dim());
  const float* newest = obs + (k - 1) * fd;
  std::memcpy(obs, st.history.data(), (k - 1) * fd * sizeof(float));
  std::memmove(st.history.data(), st.history.data() + fd, (k - 2) * fd * sizeof(float));
  std::memcpy(st.history.data() + (k - 2) * fd, newest, fd * sizeof(float));
}

}  // namespace

const char* outcome_name(Outcome o) {
  switch (o) {
    case Outcome::success: return "success";
    case Outcome::collision: return "collision";
    case Outcome::timeout: return "timeout";
    case Outcome::none: break;
  }
  return "none";
}

CarState integrate(const VehicleConfig& v, const CarState& s, double a_raw, double omega_raw,
                   double* a_clipped, double* omega_clipped, bool* over_speed, bool* over_steer) {
  if (v.kinematics == Kinematics::polamp)
    return polamp::integrate(v, s, a_raw, omega_raw, a_clipped, omega_clipped, over_speed,
                             over_steer);
  const double a = std::clamp(a_raw, -v.a_max, v.a_max);
  const double om = std::clamp(omega_raw, -v.omega_max, v.omega_max);
  *a_clipped = a;
  *omega_clipped = om;
  *over_speed = std::abs(a_raw) > v.a_max;
  *over_steer = std::abs(omega_raw) > v.omega_max;
  CarState n;
  n.v = std::clamp(s.v + a * v.dt, v.v_min, v.v_max);
  n.gamma = std::clamp(s.gamma + om * v.dt, -v.gamma_max, v.gamma_max);
  n.x = s.x + n.v * std::cos(s.theta) * v.dt;
  n.y = s.y + n.v * std::sin(s.theta) * v.dt;
  n.theta = wrap_angle(s.theta + n.v / v.wheelbase * std::tan(n.gamma) * v.dt);
  return n;
}

EnvState make_env_state(const Scenario& sc) {
  EnvState st;
  const int k = sc.config().episode.frame_stack;
  st.history.assign(static_cast<std::size_t>((k - 1) * sc.frame_dim()), 0.0f);
  st.scratch.assign(static_cast<std::size_t>(std::max(1, sc.max_obstacles())), 0);
  if (sc.config().lidar.model == LidarModel::polamp)
    st.beams.assign(7 * static_cast<std::size_t>(sc.config().lidar.n_rays), 0.0);
  st.moving.assign(static_cast<std::size_t>(sc.max_moving()), MoverState{});
  st.moving_rects.assign(static_cast<std::size_t>(sc.max_moving()), Rect{});
  return st;
}

double reset_env(const Scenario& sc, EnvState& st, Split split, int task, float* obs) {
  const auto& tasks = sc.dataset().tasks(split);
  assert(task >= 0 && task < static_cast<int>(tasks.size()));
  const Task& t = tasks[static_cast<std::size_t>(task)];
  st.task = task;
  st.map = t.map;
  st.car = t.start;
  st.car.theta = wrap_angle(st.car.theta);
  st.a_prev = st.omega_prev = 0.0;
  st.elapsed = 0;
  st.n_moving = static_cast<int>(t.moving.size());
  for (int i = 0; i < st.n_moving; ++i) {
    const auto u = static_cast<std::size_t>(i);
    st.moving[u] = mover_start(t.moving[u]);
    st.moving_rects[u] = mover_rect(t.moving[u], st.moving[u]);
  }
  const double mc = observe(sc, st, t.goal, obs).min_clearance;
  st.episode_return = st.episode_cost = 0.0;
  st.episode_contact = false;
  st.episode_min_moving_distance = std::numeric_limits<double>::infinity();
  st.episode_min_clearance = std::numeric_limits<double>::infinity();  // over the steps
  const int k = sc.config().episode.frame_stack;
  const auto fd = static_cast<std::size_t>(sc.frame_dim());
  const float* first = obs + (k - 1) * fd;
  for (int i = 0; i + 1 < k; ++i) {
    std::memcpy(obs + i * fd, first, fd * sizeof(float));
    std::memcpy(st.history.data() + i * fd, first, fd * sizeof(float));
  }
  return mc;
}

StepResult step_env(const Scenario& sc, EnvState& st, Split split, double a_raw, double omega_raw,
                    float* obs) {
  const EnvConfig& cfg = sc.config();
  const Task& task = sc.dataset().tasks(split)[static_cast<std::size_t>(st.task)];
  StepResult r;
  double a = 0, om = 0;
  const CarState next =
      integrate(cfg.vehicle, st.car, a_raw, omega_raw, &a, &om, &r.over_speed, &r.over_steer);
  ++st.elapsed;
  if (!finite(next)) {
    // Never integrate on from a non-finite state: keep the last finite one and truncate.
    r.nonfinite = r.truncated = true;
    r.outcome = Outcome::timeout;
    r.min_clearance = observe(sc, st, task.goal, obs).min_clearance;
    stack_frames(sc, st, obs);
    return r;
  }
  const double d0 = goal_distance(cfg, st.car, task.goal);
  st.car = next;
  st.a_prev = a;
  st.omega_prev = om;
  const double d1 = goal_distance(cfg, st.car, task.goal);
  // The obstacles move after the car and before any test, so that the collision test, the
  // lidar and the cost all see one instant (the reference's order too).
  for (int i = 0; i < st.n_moving; ++i) {
    const auto u = static_cast<std::size_t>(i);
    st.moving[u] = mover_step(task.moving[u], st.moving[u], st.elapsed, cfg.vehicle.dt);
    st.moving_rects[u] = mover_rect(task.moving[u], st.moving[u]);
  }

  const BodyPose body = body_pose(cfg.vehicle, st.car);
  Reading seen;
  if (cfg.episode.collision_test == CollisionTest::exact) {
    r.moving_collision = st.n_moving > 0 && sc.collides_moving(body, moving_rects(st));
    r.collision = r.contact = r.moving_collision || sc.collides(st.map, body, st.scratch.data());
    seen = observe(sc, st, task.goal, obs);
  } else {  // the reference's test reads the beams' candidates; the exact one is kept apart
    seen = observe(sc, st, task.goal, obs);
    r.collision = sc.collides_polamp(st.map, body, seen.min_range, st.scratch.data());
    r.contact = sc.collides(st.map, body, st.scratch.data());
  }
  st.episode_contact = st.episode_contact || r.contact;
  // Static tasks skip the calls: their step stays as cheap as before moving obstacles.
  if (st.n_moving > 0) {
    r.moving_distance = sc.moving_distance(body, moving_rects(st));
    st.episode_min_moving_distance = std::min(st.episode_min_moving_distance, r.moving_distance);
  } else {
    r.moving_distance = std::numeric_limits<double>::infinity();
  }
  if (off_edge(cfg, st.car)) r.collision = seen.in_zone = true;
  r.min_clearance = seen.min_clearance;
  stack_frames(sc, st, obs);

  const auto& ep = cfg.episode;
  bool goal = d1 < ep.goal_tolerance;
  if (ep.goal_heading_tolerance)
    goal =
        goal && std::abs(wrap_angle(task.goal.theta - st.car.theta)) <= *ep.goal_heading_tolerance;
  if (ep.goal_speed_tolerance)
    goal = goal && std::abs(task.goal.v - st.car.v) <= *ep.goal_speed_tolerance;
  r.goal_reached = goal && !r.collision;  // both at once count as a collision

  if (seen.in_zone) {
    const double speed = std::abs(st.car.v);
    r.cost = ep.cost == CostValue::indicator ? 1.0 : speed >= ep.cost_speed_threshold ? speed : 0.0;
  }
  const auto& w = cfg.reward;
  // progress_floor: base.py counts a distance under 0.5 m as 0.5 (0 by default: d1 itself).
  r.reward = -w.w_collision * r.collision + w.w_goal * r.goal_reached - w.w_time +
             w.w_progress * (d0 - std::max(d1, w.progress_floor)) - w.w_over_speed * r.over_speed -
             w.w_over_steer * r.over_steer - w.w_clearance * seen.in_zone;

  r.terminated = r.collision || r.goal_reached;
  r.truncated = !r.terminated && st.elapsed >= ep.max_episode_steps;
  if (r.collision)
    r.outcome = Outcome::collision;
  else if (r.goal_reached)
    // tests/validation.py: a goal on the last step has SoftEps False, not a success.
    r.outcome = ep.last_step_goal == LastStepGoal::failure && st.elapsed >= ep.max_episode_steps
                    ? Outcome::timeout
                    : Outcome::success;
  else if (r.truncated)
    r.outcome = Outcome::timeout;

  st.episode_return += r.reward;
  st.episode_cost += r.cost;
  st.episode_min_clearance = std::min(st.episode_min_clearance, r.min_clearance);
  return r;
}

}  // namespace navenv
