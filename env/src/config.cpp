#include "navenv/env/config.hpp"

#include <cmath>

#include <nlohmann/json.hpp>

#include "navenv/util/json_file.hpp"

namespace navenv {
namespace {

using nlohmann::json;

// Overrides `field` with obj[key] when present.
void read_opt(const json& obj, const char* key, double& field, const std::string& src,
              const std::string& path) {
  if (auto it = obj.find(key); it != obj.end()) field = as_number(*it, src, path + "." + key);
}
void read_opt(const json& obj, const char* key, int& field, const std::string& src,
              const std::string& path) {
  if (auto it = obj.find(key); it != obj.end()) field = as_int(*it, src, path + "." + key);
}
void read_opt(const json& obj, const char* key, std::optional<double>& field,
              const std::string& src, const std::string& path) {
  if (auto it = obj.find(key); it != obj.end()) {
    if (it->is_null())
      field.reset();
    else
      field = as_number(*it, src, path + "." + key);
  }
}

// Lengths, times, rates: > 0, and at most 1e6 (past it the car or a tolerance is a typo, and
// Box2D and float32 observations lose the geometry).
void positive(double v, const std::string& src, const char* path) {
  if (!(v > 0)) json_fail(src, path, "must be > 0");
  if (!(v <= 1e6)) json_fail(src, path, "must be <= 1e6");
}

void validate(const EnvConfig& c, const std::string& src) {
  const auto& v = c.vehicle;
  positive(v.length, src, "vehicle.length");
  positive(v.width, src, "vehicle.width");
  positive(v.wheelbase, src, "vehicle.wheelbase");
  if (v.rear_overhang < 0 || v.rear_overhang > v.length)
    json_fail(src, "vehicle.rear_overhang", "must be in [0, length]");
  if (!(v.v_max >= v.v_min)) json_fail(src, "vehicle.v_max", "must be >= v_min");
  if (!(std::abs(v.v_min) <= 1e6)) json_fail(src, "vehicle.v_min", "must be in [-1e6, 1e6]");
  if (!(std::abs(v.v_max) <= 1e6)) json_fail(src, "vehicle.v_max", "must be in [-1e6, 1e6]");
  positive(v.gamma_max, src, "vehicle.gamma_max");
  if (!(v.gamma_max < kPi / 2)) json_fail(src, "vehicle.gamma_max", "must be < pi/2");
  positive(v.a_max, src, "vehicle.a_max");
  positive(v.omega_max, src, "vehicle.omega_max");
  positive(v.dt, src, "vehicle.dt");
  if (c.lidar.n_rays < 1 || c.lidar.n_rays > 4096)
    json_fail(src, "lidar.n_rays", "must be in [1, 4096]");
  positive(c.lidar.range_max, src, "lidar.range_max");
  positive(c.episode.goal_tolerance, src, "episode.goal_tolerance");
  if (c.episode.goal_heading_tolerance)
    positive(*c.episode.goal_heading_tolerance, src, "episode.goal_heading_tolerance");
  if (c.episode.goal_speed_tolerance)
    positive(*c.episode.goal_speed_tolerance, src, "episode.goal_speed_tolerance");
  if (!(c.episode.r_safety >= 0 && c.episode.r_safety <= 1e6))
    json_fail(src, "episode.r_safety", "must be in [0, 1e6]");
  if (c.episode.max_episode_steps < 1) json_fail(src, "episode.max_episode_steps", "must be >= 1");
  if (c.episode.frame_stack < 1 || c.episode.frame_stack > 64)
    json_fail(src, "episode.frame_stack", "must be in [1, 64]");
}

}  // namespace

EnvConfig env_config_from_json(const json& j, const std::string& src) {
  EnvConfig c;
  check_keys(j, {"vehicle", "lidar", "reward", "episode"}, src, "");
  if (auto it = j.find("vehicle"); it != j.end()) {
    const std::string p = "vehicle";
    check_keys(*it,
               {"length", "width", "wheelbase", "rear_overhang", "v_min", "v_max", "gamma_max",
                "a_max", "omega_max", "dt"},
               src, p);
    auto& v = c.vehicle;
    read_opt(*it, "length", v.length, src, p);
    read_opt(*it, "width", v.width, src, p);
    read_opt(*it, "wheelbase", v.wheelbase, src, p);
    read_opt(*it, "rear_overhang", v.rear_overhang, src, p);
    read_opt(*it, "v_min", v.v_min, src, p);
    read_opt(*it, "v_max", v.v_max, src, p);
    read_opt(*it, "gamma_max", v.gamma_max, src, p);
    read_opt(*it, "a_max", v.a_max, src, p);
    read_opt(*it, "omega_max", v.omega_max, src, p);
    read_opt(*it, "dt", v.dt, src, p);
  }
  if (auto it = j.find("lidar"); it != j.end()) {
    check_keys(*it, {"n_rays", "range_max"}, src, "lidar");
    read_opt(*it, "n_rays", c.lidar.n_rays, src, "lidar");
    read_opt(*it, "range_max", c.lidar.range_max, src, "lidar");
  }
  if (auto it = j.find("reward"); it != j.end()) {
    const std::string p = "reward";
    check_keys(*it,
               {"w_collision", "w_goal", "w_time", "w_progress", "w_over_speed", "w_over_steer"},
               src, p);
    auto& r = c.reward;
    read_opt(*it, "w_collision", r.w_collision, src, p);
    read_opt(*it, "w_goal", r.w_goal, src, p);
    read_opt(*it, "w_time", r.w_time, src, p);
    read_opt(*it, "w_progress", r.w_progress, src, p);
    read_opt(*it, "w_over_speed", r.w_over_speed, src, p);
    read_opt(*it, "w_over_steer", r.w_over_steer, src, p);
  }
  if (auto it = j.find("episode"); it != j.end()) {
    const std::string p = "episode";
    check_keys(*it,
               {"goal_tolerance", "goal_heading_tolerance", "goal_speed_tolerance", "r_safety",
                "max_episode_steps", "frame_stack"},
               src, p);
    auto& e = c.episode;
    read_opt(*it, "goal_tolerance", e.goal_tolerance, src, p);
    read_opt(*it, "goal_heading_tolerance", e.goal_heading_tolerance, src, p);
    read_opt(*it, "goal_speed_tolerance", e.goal_speed_tolerance, src, p);
    read_opt(*it, "r_safety", e.r_safety, src, p);
    read_opt(*it, "max_episode_steps", e.max_episode_steps, src, p);
    read_opt(*it, "frame_stack", e.frame_stack, src, p);
  }
  validate(c, src);
  return c;
}

EnvConfig load_env_config(const std::string& path) {
  return env_config_from_json(read_json_file(path, "env config"), path);
}

json to_json(const EnvConfig& c) {
  auto opt = [](const std::optional<double>& o) { return o ? json(*o) : json(nullptr); };
  const auto& v = c.vehicle;
  const auto& r = c.reward;
  const auto& e = c.episode;
  return json{
      {"vehicle",
       {{"length", v.length},
        {"width", v.width},
        {"wheelbase", v.wheelbase},
        {"rear_overhang", v.rear_overhang},
        {"v_min", v.v_min},
        {"v_max", v.v_max},
        {"gamma_max", v.gamma_max},
        {"a_max", v.a_max},
        {"omega_max", v.omega_max},
        {"dt", v.dt}}},
      {"lidar", {{"n_rays", c.lidar.n_rays}, {"range_max", c.lidar.range_max}}},
      {"reward",
       {{"w_collision", r.w_collision},
        {"w_goal", r.w_goal},
        {"w_time", r.w_time},
        {"w_progress", r.w_progress},
        {"w_over_speed", r.w_over_speed},
        {"w_over_steer", r.w_over_steer}}},
      {"episode",
       {{"goal_tolerance", e.goal_tolerance},
        {"goal_heading_tolerance", opt(e.goal_heading_tolerance)},
        {"goal_speed_tolerance", opt(e.goal_speed_tolerance)},
        {"r_safety", e.r_safety},
        {"max_episode_steps", e.max_episode_steps},
        {"frame_stack", e.frame_stack}}},
  };
}

}  // namespace navenv
