#pragma once
// Small inline scenes shared by the env tests.

#include <nlohmann/json.hpp>

#include <memory>
#include <string>

#include "navenv/env/scenario.hpp"

namespace navenv::test {

// The safety layout of spec section 10, with a few hand-picked tasks.
inline const char* kSafetyScene = R"({
  "format": "navenv-dataset", "format_version": 1, "name": "safety-mini", "version": 1,
  "maps": [{"obstacles": [
    {"cx": 8, "cy": 9, "theta": 0, "half_length": 7, "half_width": 5},
    {"cx": 28, "cy": 9, "theta": 0, "half_length": 7, "half_width": 5},
    {"cx": 8, "cy": 25, "theta": 0, "half_length": 7, "half_width": 5},
    {"cx": 28, "cy": 25, "theta": 0, "half_length": 7, "half_width": 5}]}],
  "splits": {
    "train": [
      {"map": 0, "start": {"x": 5, "y": 17, "theta": 0, "v": 0, "gamma": 0},
       "goal": {"x": 28, "y": 17, "theta": 0, "v": 0, "gamma": 0}},
      {"map": 0, "start": {"x": 9, "y": 17, "theta": 0, "v": 0, "gamma": 0},
       "goal": {"x": 18, "y": 8, "theta": -1.5707963267948966, "v": 0, "gamma": 0}},
      {"map": 0, "start": {"x": 11, "y": 17, "theta": 0, "v": 0, "gamma": 0},
       "goal": {"x": 18, "y": 26, "theta": 1.5707963267948966, "v": 0, "gamma": 0}},
      {"map": 0, "start": {"x": 7, "y": 17, "theta": 0, "v": 0, "gamma": 0},
       "goal": {"x": 8, "y": 1, "theta": 3.141592653589793, "v": 0, "gamma": 0}}],
    "val": [
      {"map": 0, "start": {"x": 6, "y": 17, "theta": 0, "v": 0, "gamma": 0},
       "goal": {"x": 30, "y": 33, "theta": 0, "v": 0, "gamma": 0}}]}
})";

// A dataset of one map with the given obstacles JSON array and one task starting at `start`.
inline nlohmann::json one_task_scene(const std::string& obstacles, const std::string& start,
                                     const std::string& goal, const std::string& bounds = "null") {
  return nlohmann::json::parse(R"({"format": "navenv-dataset", "format_version": 1,
    "name": "scene", "version": 1,
    "maps": [{"obstacles": )" + obstacles +
                               R"(, "bounds": )" + bounds + R"(}],
    "splits": {"train": [{"map": 0, "start": )" +
                               start + R"(, "goal": )" + goal + R"(}],
               "val": []}})");
}

// Gives every task of a kSafetyScene-like dataset two moving obstacles (format version 2): a car
// shuttling along the vertical corridor through the crossroads and one driving west against
// the start in the horizontal corridor's far lane.
inline void add_movers(nlohmann::json& j) {
  j["format_version"] = 2;
  const nlohmann::json movers = nlohmann::json::parse(R"([
    {"motion": "shuttle", "x": 16.6, "y": 6, "v": 1.2, "to": [16.6, 28],
     "half_length": 2.0, "half_width": 0.9},
    {"motion": "waypoints", "x": 33, "y": 18.9, "v": 0.8, "path": [[-12, 18.9]],
     "half_length": 2.0, "half_width": 0.9}])");
  for (const char* split : {"train", "val"})
    for (auto& t : j["splits"][split]) t["moving"] = movers;
}

inline std::unique_ptr<Scenario> make_scenario(const nlohmann::json& j, EnvConfig cfg = {}) {
  return std::make_unique<Scenario>(dataset_from_json(j, "inline", cfg.vehicle), cfg);
}

// Rear-axle state whose body centre is at (cx, cy) with heading theta (default vehicle).
inline std::string state_at_centre(double cx, double cy, double theta = 0.0, double v = 0.0) {
  const double off = VehicleConfig{}.centre_offset();
  nlohmann::json s{{"x", cx - off * std::cos(theta)},
                   {"y", cy - off * std::sin(theta)},
                   {"theta", theta},
                   {"v", v},
                   {"gamma", 0.0}};
  return s.dump();
}

}  // namespace navenv::test
