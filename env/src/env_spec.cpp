#include "navenv/env/env_spec.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "navenv/env/env.hpp"
#include "navenv/util/angle.hpp"

namespace navenv {

std::vector<std::string> obs_field_names(const EnvConfig& c) {
  std::vector<std::string> frame;
  for (int k = 0; k < c.lidar.n_rays; ++k) frame.push_back("range_" + std::to_string(k));
  for (const char* f :
       {"dx", "dy", "dtheta", "dv", "dgamma", "theta", "v", "gamma", "a_prev", "omega_prev"})
    frame.emplace_back(f);
  for (int m = 0; m < c.episode.observe_moving; ++m)
    for (const char* f : {"present", "dx", "dy", "dvx", "dvy"})
      frame.push_back("moving" + std::to_string(m) + "." + f);
  const int K = c.episode.frame_stack;
  if (K == 1) return frame;
  std::vector<std::string> all;  // oldest frame first
  for (int k = 0; k < K; ++k)
    for (const auto& f : frame) all.push_back("frame" + std::to_string(k) + "." + f);
  return all;
}

ObsBounds obs_bounds(const Scenario& sc) {
  const EnvConfig& cfg = sc.config();
  const VehicleConfig& vc = cfg.vehicle;
  constexpr double inf = std::numeric_limits<double>::infinity();
  // The car's state stays within the vehicle's limits once stepped, and within the tasks'
  // start states before; goals are the dataset's.
  double v_lo = vc.v_min, v_hi = vc.v_max, g_lo = -vc.gamma_max, g_hi = vc.gamma_max;
  double th_lo = -kPi, th_hi = kPi;
  double gv_lo = inf, gv_hi = -inf, gg_lo = inf, gg_hi = -inf, reach = 0, mover_v = 0;
  for (Split split : {Split::train, Split::val})
    for (const Task& t : sc.dataset().tasks(split)) {
      for (const MovingObstacle& m : t.moving) mover_v = std::max(mover_v, std::abs(m.v));
      reach = std::max(reach, std::hypot(t.goal.x - t.start.x, t.goal.y - t.start.y));
      v_lo = std::min(v_lo, t.start.v);
      v_hi = std::max(v_hi, t.start.v);
      g_lo = std::min(g_lo, t.start.gamma);
      g_hi = std::max(g_hi, t.start.gamma);
      th_lo = std::min(th_lo, t.start.theta);
      th_hi = std::max(th_hi, t.start.theta);
      gv_lo = std::min(gv_lo, t.goal.v);
      gv_hi = std::max(gv_hi, t.goal.v);
      gg_lo = std::min(gg_lo, t.goal.gamma);
      gg_hi = std::max(gg_hi, t.goal.gamma);
    }
  if (gv_lo > gv_hi) gv_lo = gv_hi = gg_lo = gg_hi = 0;  // no task: nothing to bound
  // (dx, dy) is the goal in the car's frame: no farther than the start-goal distance plus the
  // longest drive of an episode, with a centimetre for rounding.
  reach += std::max(std::abs(v_lo), std::abs(v_hi)) * vc.dt * cfg.episode.max_episode_steps + 0.01;
  // Each value is computed in double from terms within these ranges and then rounded to
  // float32; both operations are monotonic, so the rounded bounds hold the rounded values.
  const double lo[10] = {-reach, -reach, -kPi, gv_lo - v_hi, gg_lo - g_hi,
                         th_lo,  v_lo,   g_lo, -vc.a_max,    -vc.omega_max};
  const double hi[10] = {reach, reach, kPi,  gv_hi - v_lo, gg_hi - g_lo,
                         th_hi, v_hi,  g_hi, vc.a_max,     vc.omega_max};
  ObsBounds b;
  for (int k = 0; k < cfg.episode.frame_stack; ++k) {
    for (int r = 0; r < cfg.lidar.n_rays; ++r) {
      b.low.push_back(0.0f);
      b.high.push_back(static_cast<float>(cfg.lidar.range_max));
    }
    for (int f = 0; f < 10; ++f) {
      b.low.push_back(static_cast<float>(lo[f]));
      b.high.push_back(static_cast<float>(hi[f]));
    }
    // A described mover's centre is within range_max of the car's; its speed is the task's,
    // the car's within its limits.
    const double rel_v = mover_v + std::max(std::abs(vc.v_min), std::abs(vc.v_max)) + 0.01;
    const double rel_p = cfg.lidar.range_max + 0.01;
    for (int m = 0; m < cfg.episode.observe_moving; ++m) {
      const double mlo[kMovingSlotDim] = {0.0, -rel_p, -rel_p, -rel_v, -rel_v};
      const double mhi[kMovingSlotDim] = {1.0, rel_p, rel_p, rel_v, rel_v};
      for (int f = 0; f < kMovingSlotDim; ++f) {
        b.low.push_back(static_cast<float>(mlo[f]));
        b.high.push_back(static_cast<float>(mhi[f]));
      }
    }
  }
  return b;
}

nlohmann::json env_spec_json(const Scenario& sc) {
  const EnvConfig& cfg = sc.config();
  nlohmann::json outcomes = nlohmann::json::array();
  for (int o = 0; o <= static_cast<int>(Outcome::timeout); ++o)
    outcomes.push_back(outcome_name(static_cast<Outcome>(o)));
  const ObsBounds ob = obs_bounds(sc);
  auto bound_list = [](const std::vector<float>& v) {
    nlohmann::json a = nlohmann::json::array();
    for (float x : v) a.push_back(std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr));
    return a;
  };
  return {
      {"env", "navenv"},
      {"env_spec_version", kEnvSpecVersion},
      {"frame_dim", sc.frame_dim()},
      {"frame_stack", cfg.episode.frame_stack},
      {"n_rays", cfg.lidar.n_rays},
      {"obs_fields", obs_field_names(cfg)},
      {"obs_low", bound_list(ob.low)},
      {"obs_high", bound_list(ob.high)},
      {"action_fields", {"a", "omega"}},
      {"action_low", {-cfg.vehicle.a_max, -cfg.vehicle.omega_max}},
      {"action_high", {cfg.vehicle.a_max, cfg.vehicle.omega_max}},
      {"outcomes", outcomes},
      {"max_episode_steps", cfg.episode.max_episode_steps},
      {"env_config", to_json(cfg)},
  };
}

nlohmann::json vec_env_spec_json(const VecEnv& env, const std::string& dataset_path,
                                 std::optional<int> server_threads) {
  const Scenario& sc = env.scenario();
  const VecEnvConfig& c = env.config();
  const Dataset& ds = sc.dataset();
  nlohmann::json j = env_spec_json(sc);
  j["dataset"] = {{"name", ds.name},
                  {"version", ds.version},
                  {"hash", dataset_hash(ds)},
                  {"path", dataset_path},
                  {"num_tasks", ds.tasks(c.split).size()}};
  j["split"] = split_name(c.split);
  j["order"] = c.order == TaskOrder::random ? "random" : "ordered";
  j["seed"] = c.seed;
  j["autoreset"] = autoreset_name(c.autoreset);
  j["num_envs"] = c.num_envs;
  j["obs_dim"] = sc.obs_dim();
  j["action_dim"] = VecEnv::action_dim;
  if (server_threads) j["threads"] = *server_threads;
  return j;
}

ActionBounds action_bounds(const nlohmann::json& spec, const std::string& where) {
  ActionBounds b;
  try {
    b.low = spec.at("action_low").get<std::vector<float>>();
    b.high = spec.at("action_high").get<std::vector<float>>();
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(where + ": action_low/action_high: " + e.what());
  }
  if (b.low.empty() || b.low.size() != b.high.size())
    throw std::runtime_error(where + ": action_low and action_high differ in length or are empty");
  for (std::size_t k = 0; k < b.low.size(); ++k)
    if (!std::isfinite(b.low[k]) || !std::isfinite(b.high[k]) || !(b.low[k] < b.high[k]))
      throw std::runtime_error(where + ": action " + std::to_string(k) + " has bounds [" +
                               std::to_string(b.low[k]) + ", " + std::to_string(b.high[k]) + "]");
  return b;
}

}  // namespace navenv
