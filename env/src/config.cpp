#include "navenv/env/config.hpp"

#include <cmath>

#include <nlohmann/json.hpp>

#include "navenv/util/json_file.hpp"

namespace navenv {
namespace {

using nlohmann::json;

// The keys, once: parsing, the unknown-key checks and to_json are made from these tables (the
// struct, with the defaults and a comment per field, is in config.hpp). A section lists its
// fields; NAVENV_ENV_SECTIONS lists the sections and their tables.
// clang-format off
#define NAVENV_VEHICLE_FIELDS(X) \
  X(length) X(width) X(wheelbase) X(rear_overhang) X(v_min) X(v_max) X(gamma_max) X(a_max) \
  X(omega_max) X(dt)
#define NAVENV_LIDAR_FIELDS(X) X(n_rays) X(range_max)
#define NAVENV_REWARD_FIELDS(X) \
  X(w_collision) X(w_goal) X(w_time) X(w_progress) X(w_over_speed) X(w_over_steer)
#define NAVENV_EPISODE_FIELDS(X) \
  X(goal_tolerance) X(goal_heading_tolerance) X(goal_speed_tolerance) X(r_safety) \
  X(max_episode_steps) X(frame_stack)
#define NAVENV_ENV_SECTIONS(X) \
  X(vehicle, NAVENV_VEHICLE_FIELDS) X(lidar, NAVENV_LIDAR_FIELDS) \
  X(reward, NAVENV_REWARD_FIELDS) X(episode, NAVENV_EPISODE_FIELDS)
// clang-format on

template <class T>
json value_of(const T& v) {
  return json(v);
}
json value_of(const std::optional<double>& o) { return o ? json(*o) : json(nullptr); }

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
#define NAVENV_SECTION_KEY(section, FIELDS) #section,
  check_keys(j, {NAVENV_ENV_SECTIONS(NAVENV_SECTION_KEY)}, src, "");
#undef NAVENV_SECTION_KEY
  // Per section: its unknown keys first, then its values in table order.
#define NAVENV_KEY(name) #name,
#define NAVENV_READ(name) read_opt(*it, #name, sec.name, src, p);
#define NAVENV_SECTION(section, FIELDS)            \
  if (auto it = j.find(#section); it != j.end()) { \
    const std::string p = #section;                \
    check_keys(*it, {FIELDS(NAVENV_KEY)}, src, p); \
    auto& sec = c.section;                         \
    FIELDS(NAVENV_READ)                            \
  }
  NAVENV_ENV_SECTIONS(NAVENV_SECTION)
#undef NAVENV_SECTION
#undef NAVENV_READ
#undef NAVENV_KEY
  validate(c, src);
  return c;
}

EnvConfig load_env_config(const std::string& path) {
  return env_config_from_json(read_json_file(path, "env config"), path);
}

json to_json(const EnvConfig& c) {
  json j;
#define NAVENV_WRITE(name) out[#name] = value_of(sec.name);
#define NAVENV_SECTION(section, FIELDS) \
  {                                     \
    json& out = j[#section];            \
    const auto& sec = c.section;        \
    FIELDS(NAVENV_WRITE)                \
  }
  NAVENV_ENV_SECTIONS(NAVENV_SECTION)
#undef NAVENV_SECTION
#undef NAVENV_WRITE
  return j;
}

}  // namespace navenv
