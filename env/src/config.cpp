#include "navenv/env/config.hpp"

#include <cmath>
#include <filesystem>
#include <span>
#include <string_view>
#include <type_traits>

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
  X(omega_max) X(dt) X(kinematics)
#define NAVENV_LIDAR_FIELDS(X) X(n_rays) X(range_max) X(origin) X(model)
#define NAVENV_REWARD_FIELDS(X) \
  X(w_collision) X(w_goal) X(w_time) X(w_progress) X(w_over_speed) X(w_over_steer) \
  X(w_clearance) X(progress_floor)
#define NAVENV_EPISODE_FIELDS(X) \
  X(goal_tolerance) X(goal_heading_tolerance) X(goal_speed_tolerance) X(r_safety) \
  X(max_episode_steps) X(frame_stack) X(goal_point) X(last_step_goal) X(min_distance) \
  X(cost_zone) X(cost) X(cost_speed_threshold) X(collision_test) X(edge_box) X(observation) \
  X(observe_moving)
#define NAVENV_ENV_SECTIONS(X) \
  X(vehicle, NAVENV_VEHICLE_FIELDS) X(lidar, NAVENV_LIDAR_FIELDS) \
  X(reward, NAVENV_REWARD_FIELDS) X(episode, NAVENV_EPISODE_FIELDS)
// clang-format on

// The JSON names of each enum's values, in the enum's order (config.hpp).
constexpr std::string_view kKinematics[] = {"rear_axle", "polamp"};
constexpr std::string_view kLidarOrigin[] = {"body_centre", "front_axle"};
constexpr std::string_view kLidarModel[] = {"box2d", "polamp"};
constexpr std::string_view kGoalPoint[] = {"rear_axle", "front_axle"};
constexpr std::string_view kLastStepGoal[] = {"success", "failure"};
constexpr std::string_view kMinDistance[] = {"clearance", "min_range"};
constexpr std::string_view kCostZone[] = {"clearance", "polamp_box"};
constexpr std::string_view kCostValue[] = {"speed", "indicator"};
constexpr std::string_view kCollisionTest[] = {"exact", "polamp_beams"};
constexpr std::string_view kObservationFrame[] = {"car", "polamp_goal_line"};
std::span<const std::string_view> names_of(Kinematics) { return kKinematics; }
std::span<const std::string_view> names_of(LidarOrigin) { return kLidarOrigin; }
std::span<const std::string_view> names_of(LidarModel) { return kLidarModel; }
std::span<const std::string_view> names_of(GoalPoint) { return kGoalPoint; }
std::span<const std::string_view> names_of(LastStepGoal) { return kLastStepGoal; }
std::span<const std::string_view> names_of(MinDistance) { return kMinDistance; }
std::span<const std::string_view> names_of(CostZone) { return kCostZone; }
std::span<const std::string_view> names_of(CostValue) { return kCostValue; }
std::span<const std::string_view> names_of(CollisionTest) { return kCollisionTest; }
std::span<const std::string_view> names_of(ObservationFrame) { return kObservationFrame; }

template <class T>
json value_of(const T& v) {
  if constexpr (std::is_enum_v<T>)
    return json(std::string(names_of(v)[static_cast<std::size_t>(v)]));
  else
    return json(v);
}
json value_of(const std::optional<double>& o) { return o ? json(*o) : json(nullptr); }
json value_of(const std::optional<std::array<double, 4>>& o) {
  return o ? json(*o) : json(nullptr);
}

template <class E>
requires std::is_enum_v<E>
void read_opt(const json& obj, const char* key, E& field, const std::string& src,
              const std::string& path) {
  auto it = obj.find(key);
  if (it == obj.end()) return;
  const auto names = names_of(field);
  std::string choices;
  for (std::string_view n : names) choices += (choices.empty() ? "" : ", ") + std::string(n);
  if (it->is_string()) {
    const std::string& v = it->get_ref<const std::string&>();
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == v) {
        field = static_cast<E>(i);
        return;
      }
  }
  json_fail(src, path + "." + key, "expected one of " + choices + ", got " + it->dump());
}

// Overrides `field` with obj[key] when present.
void read_opt(const json& obj, const char* key, double& field, const std::string& src,
              const std::string& path) {
  if (auto it = obj.find(key); it != obj.end()) field = as_number(*it, src, path + "." + key);
}
void read_opt(const json& obj, const char* key, int& field, const std::string& src,
              const std::string& path) {
  if (auto it = obj.find(key); it != obj.end()) field = as_int(*it, src, path + "." + key);
}
void read_opt(const json& obj, const char* key, std::optional<std::array<double, 4>>& field,
              const std::string& src, const std::string& path) {
  auto it = obj.find(key);
  if (it == obj.end()) return;
  const std::string p = path + "." + key;
  if (it->is_null()) {
    field.reset();
    return;
  }
  if (!it->is_array() || it->size() != 4)
    json_fail(src, p, "expected null or [xmin, ymin, xmax, ymax]");
  std::array<double, 4> b{};
  for (std::size_t i = 0; i < 4; ++i)
    b[i] = as_number((*it)[i], src, p + "[" + std::to_string(i) + "]");
  if (!(b[0] < b[2]) || !(b[1] < b[3])) json_fail(src, p, "needs xmin < xmax and ymin < ymax");
  field = b;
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
  if (c.episode.observe_moving < 0 || c.episode.observe_moving > kMaxObservedMoving)
    json_fail(src, "episode.observe_moving",
              "must be in [0, " + std::to_string(kMaxObservedMoving) + "]");
  if (!(std::abs(c.episode.cost_speed_threshold) <= 1e6))
    json_fail(src, "episode.cost_speed_threshold", "must be in [-1e6, 1e6]");
  if (!(std::abs(c.reward.w_clearance) <= 1e6))
    json_fail(src, "reward.w_clearance", "must be in [-1e6, 1e6]");
  if (!(c.reward.progress_floor >= 0 && c.reward.progress_floor <= 1e6))
    json_fail(src, "reward.progress_floor", "must be in [0, 1e6]");
  // The reference's collision test reads its own beams: which obstacles a beam met within reach.
  if (c.episode.collision_test == CollisionTest::polamp_beams &&
      (c.lidar.model != LidarModel::polamp || c.lidar.origin != LidarOrigin::front_axle))
    json_fail(src, "episode.collision_test",
              "polamp_beams needs lidar.model \"polamp\" and lidar.origin \"front_axle\" (it reads "
              "those beams)");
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

EnvConfig env_config_of_agent_file(const json& agent_file, const std::string& path) {
  const auto it = agent_file.find("env");
  if (it == agent_file.end()) return EnvConfig{};
  // A file named relative to the agent config's folder.
  auto read_named = [&](const json& name, const char* key) {
    if (!name.is_string()) json_fail(path, key, "expected the path of an env config file");
    const std::filesystem::path file =
        std::filesystem::path(path).parent_path() / name.get<std::string>();
    if (!std::filesystem::is_regular_file(file))
      json_fail(path, key, "no env config file " + file.string());
    return read_json_file(file.string(), "env config");
  };
  if (it->is_string()) return env_config_from_json(read_named(*it, "env"), path + ": env");
  if (it->is_object() && it->contains("base")) {
    // {"base": file, section: {key: value}}: the file's config with these keys replaced.
    json merged = read_named(it->at("base"), "env.base");
    json over = *it;
    over.erase("base");
    merged.merge_patch(over);
    return env_config_from_json(merged,
                                path + ": env (on " + it->at("base").get<std::string>() + ")");
  }
  return env_config_from_json(*it, path + ": env");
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
