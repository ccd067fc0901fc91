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

// Fills the newest frame of `obs` (lidar and tail) and returns min_clearance.
double observe(const Scenario& sc, EnvState& st, const CarState& goal, float* obs) {
  const int fd = sc.frame_dim();
  const int k = sc.config().episode.frame_stack;
  float* frame = obs + static_cast<std::ptrdiff_t>(k - 1) * fd;
  const double mc =
      sc.cast_lidar(st.map, body_pose(sc.config().vehicle, st.car), frame, st.scratch.data());
  write_frame_tail(st, goal, frame + sc.config().lidar.n_rays);
  return mc;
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
  const double mc = observe(sc, st, t.goal, obs);
  st.episode_return = st.episode_cost = 0.0;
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
    r.min_clearance = observe(sc, st, task.goal, obs);
    stack_frames(sc, st, obs);
    return r;
  }
  const double d0 = goal_distance(st.car, task.goal);
  st.car = next;
  st.a_prev = a;
  st.omega_prev = om;
  const double d1 = goal_distance(st.car, task.goal);

  r.collision = sc.collides(st.map, body_pose(cfg.vehicle, st.car), st.scratch.data());
  r.min_clearance = observe(sc, st, task.goal, obs);
  stack_frames(sc, st, obs);

  const auto& ep = cfg.episode;
  bool goal = d1 < ep.goal_tolerance;
  if (ep.goal_heading_tolerance)
    goal =
        goal && std::abs(wrap_angle(task.goal.theta - st.car.theta)) <= *ep.goal_heading_tolerance;
  if (ep.goal_speed_tolerance)
    goal = goal && std::abs(task.goal.v - st.car.v) <= *ep.goal_speed_tolerance;
  r.goal_reached = goal && !r.collision;  // both at once count as a collision

  r.cost = r.min_clearance <= ep.r_safety ? std::abs(st.car.v) : 0.0;
  const auto& w = cfg.reward;
  r.reward = -w.w_collision * r.collision + w.w_goal * r.goal_reached - w.w_time +
             w.w_progress * (d0 - d1) - w.w_over_speed * r.over_speed -
             w.w_over_steer * r.over_steer;

  r.terminated = r.collision || r.goal_reached;
  r.truncated = !r.terminated && st.elapsed >= ep.max_episode_steps;
  if (r.collision)
    r.outcome = Outcome::collision;
  else if (r.goal_reached)
    r.outcome = Outcome::success;
  else if (r.truncated)
    r.outcome = Outcome::timeout;

  st.episode_return += r.reward;
  st.episode_cost += r.cost;
  st.episode_min_clearance = std::min(st.episode_min_clearance, r.min_clearance);
  return r;
}

}  // namespace navenv
