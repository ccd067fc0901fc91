#include "navenv/env/dataset.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

#include <nlohmann/json.hpp>

#include "navenv/env/scenario.hpp"
#include "navenv/util/atomic_file.hpp"
#include "navenv/util/fnv1a.hpp"
#include "navenv/util/json_file.hpp"

namespace navenv {
namespace {

using nlohmann::json;
using ojson = nlohmann::ordered_json;

constexpr const char* kFormatName = "navenv-dataset";

std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.7g", std::abs(v));
  return buf;
}

// A finite number within kDatasetBound: beyond it float32 observations overflow or lose the
// centimetres, so such a value can only be a mistake.
double bounded(const json& v, const std::string& src, const std::string& p) {
  const double d = as_number(v, src, p);
  if (!(std::abs(d) <= kDatasetBound))
    json_fail(src, p, "|value| " + number_text(d) + " is beyond the bound 1e6");
  return d;
}

// Refuses an array longer than a size limit of dataset.hpp before any of it is validated.
void check_count(const json& arr, int limit, const char* what, const std::string& src,
                 const std::string& p) {
  if (arr.size() > static_cast<std::size_t>(limit))
    json_fail(src, p,
              std::to_string(arr.size()) + " " + what + ", more than the limit of " +
                  std::to_string(limit));
}

Rect parse_rect(const json& j, const std::string& src, const std::string& p) {
  check_keys(j, {"cx", "cy", "theta", "half_length", "half_width"}, src, p);
  Rect r;
  r.cx = bounded(require(j, "cx", src, p), src, p + ".cx");
  r.cy = bounded(require(j, "cy", src, p), src, p + ".cy");
  r.theta = bounded(require(j, "theta", src, p), src, p + ".theta");
  r.half_length = bounded(require(j, "half_length", src, p), src, p + ".half_length");
  r.half_width = bounded(require(j, "half_width", src, p), src, p + ".half_width");
  if (!(r.half_length > 0)) json_fail(src, p + ".half_length", "must be > 0");
  if (!(r.half_width > 0)) json_fail(src, p + ".half_width", "must be > 0");
  return r;
}

Bounds parse_bounds(const json& j, const std::string& src, const std::string& p) {
  check_keys(j, {"xmin", "ymin", "xmax", "ymax"}, src, p);
  Bounds b;
  b.xmin = bounded(require(j, "xmin", src, p), src, p + ".xmin");
  b.ymin = bounded(require(j, "ymin", src, p), src, p + ".ymin");
  b.xmax = bounded(require(j, "xmax", src, p), src, p + ".xmax");
  b.ymax = bounded(require(j, "ymax", src, p), src, p + ".ymax");
  if (!(b.xmax > b.xmin)) json_fail(src, p + ".xmax", "must be > xmin");
  if (!(b.ymax > b.ymin)) json_fail(src, p + ".ymax", "must be > ymin");
  return b;
}

CarState parse_state(const json& j, const std::string& src, const std::string& p) {
  check_keys(j, {"x", "y", "theta", "v", "gamma"}, src, p);
  CarState s;
  s.x = bounded(require(j, "x", src, p), src, p + ".x");
  s.y = bounded(require(j, "y", src, p), src, p + ".y");
  s.theta = bounded(require(j, "theta", src, p), src, p + ".theta");
  s.v = bounded(require(j, "v", src, p), src, p + ".v");
  s.gamma = bounded(require(j, "gamma", src, p), src, p + ".gamma");
  return s;
}

Point2 parse_point(const json& j, const std::string& src, const std::string& p) {
  if (!j.is_array() || j.size() != 2) json_fail(src, p, "expected [x, y]");
  return Point2{bounded(j[0], src, p + "[0]"), bounded(j[1], src, p + "[1]")};
}

// The keys of each motion: a program reads no key it does not list.
MovingObstacle parse_moving(const json& j, const std::string& src, const std::string& p) {
  if (!j.is_object()) json_fail(src, p, "expected an object");
  Motion motion{};
  try {
    motion = parse_motion(as_string(require(j, "motion", src, p), src, p + ".motion"));
  } catch (const std::invalid_argument& e) {
    json_fail(src, p + ".motion", e.what());
  }
  switch (motion) {
    case Motion::constant:
      check_keys(
          j, {"motion", "x", "y", "theta", "v", "steer", "wheelbase", "half_length", "half_width"},
          src, p);
      break;
    case Motion::waypoints:
      check_keys(j, {"motion", "x", "y", "v", "path", "half_length", "half_width"}, src, p);
      break;
    case Motion::shuttle:
      check_keys(j, {"motion", "x", "y", "v", "to", "half_length", "half_width"}, src, p);
      break;
  }
  MovingObstacle m;
  m.motion = motion;
  auto num = [&](const char* key) { return bounded(require(j, key, src, p), src, p + "." + key); };
  m.x = num("x");
  m.y = num("y");
  m.v = num("v");
  m.half_length = num("half_length");
  m.half_width = num("half_width");
  if (!(m.half_length > 0)) json_fail(src, p + ".half_length", "must be > 0");
  if (!(m.half_width > 0)) json_fail(src, p + ".half_width", "must be > 0");
  if (motion == Motion::constant) {
    m.theta = num("theta");
    m.steer = num("steer");
    m.wheelbase = num("wheelbase");
    if (!(m.wheelbase > 0)) json_fail(src, p + ".wheelbase", "must be > 0");
    if (!(std::abs(m.steer) < 1.5)) json_fail(src, p + ".steer", "must be within (-1.5, 1.5) rad");
    return m;
  }
  if (!(m.v >= 0)) json_fail(src, p + ".v", "a path's speed must be >= 0");
  if (motion == Motion::shuttle) {
    m.path.push_back(parse_point(require(j, "to", src, p), src, p + ".to"));
  } else {
    const json& path = require(j, "path", src, p);
    if (!path.is_array() || path.empty())
      json_fail(src, p + ".path", "expected a non-empty array of [x, y] points");
    check_count(path, kMaxWaypoints, "waypoints", src, p + ".path");
    for (std::size_t i = 0; i < path.size(); ++i)
      m.path.push_back(parse_point(path[i], src, p + ".path[" + std::to_string(i) + "]"));
  }
  double px = m.x, py = m.y;
  for (std::size_t i = 0; i < m.path.size(); ++i) {
    // A zero-length segment has no heading (and the shuttle's would divide by zero).
    if (!(std::hypot(m.path[i].x - px, m.path[i].y - py) > 1e-6))
      json_fail(src, p + (motion == Motion::shuttle ? ".to" : ".path[" + std::to_string(i) + "]"),
                "point repeats the one before it");
    px = m.path[i].x;
    py = m.path[i].y;
  }
  return m;
}

std::vector<Task> parse_split(const json& splits, const char* name, const Dataset& d,
                              const VehicleConfig& vehicle, int format_version,
                              const std::string& src) {
  const std::string sp = std::string("splits.") + name;
  const json& arr = require(splits, name, src, "splits");
  if (!arr.is_array()) json_fail(src, sp, "expected an array of tasks");
  check_count(arr, kMaxTasksPerSplit, "tasks", src, sp);
  std::vector<Task> tasks;
  tasks.reserve(arr.size());
  for (std::size_t i = 0; i < arr.size(); ++i) {
    const std::string p = sp + "[" + std::to_string(i) + "]";
    const json& t = arr[i];
    check_keys(t, {"map", "start", "goal", "moving"}, src, p);
    Task task;
    task.map = as_int(require(t, "map", src, p), src, p + ".map");
    if (task.map < 0 || task.map >= static_cast<int>(d.maps.size()))
      json_fail(src, p + ".map",
                "unknown map index " + std::to_string(task.map) + " (dataset has " +
                    std::to_string(d.maps.size()) + " maps)");
    task.start = parse_state(require(t, "start", src, p), src, p + ".start");
    task.goal = parse_state(require(t, "goal", src, p), src, p + ".goal");
    const auto& s = task.start;
    if (s.v < vehicle.v_min || s.v > vehicle.v_max)
      json_fail(src, p + ".start.v",
                "speed " + std::to_string(s.v) + " outside the vehicle's range");
    if (std::abs(s.gamma) > vehicle.gamma_max)
      json_fail(src, p + ".start.gamma",
                "steering " + std::to_string(s.gamma) + " beyond gamma_max");
    if (car_collides(vehicle, d.maps[task.map], task.start))
      json_fail(src, p + ".start",
                "start pose collides with an obstacle (or leaves the bounds) of map " +
                    std::to_string(task.map));
    // A goal the car cannot stand on can never be reached: the task is unsolvable.
    if (car_collides(vehicle, d.maps[task.map], task.goal))
      json_fail(src, p + ".goal",
                "goal pose collides with an obstacle (or leaves the bounds) of map " +
                    std::to_string(task.map));
    if (auto it = t.find("moving"); it != t.end()) {
      if (format_version < 2)
        json_fail(src, p + ".moving", "moving obstacles need format_version 2 (file has 1)");
      if (!it->is_array()) json_fail(src, p + ".moving", "expected an array of moving obstacles");
      check_count(*it, kMaxMovingPerTask, "moving obstacles", src, p + ".moving");
      for (std::size_t k = 0; k < it->size(); ++k) {
        const std::string q = p + ".moving[" + std::to_string(k) + "]";
        MovingObstacle m = parse_moving((*it)[k], src, q);
        if (car_overlaps(vehicle, mover_rect(m, mover_start(m)), task.start))
          json_fail(src, q, "overlaps the start pose at step 0");
        task.moving.push_back(std::move(m));
      }
    }
    tasks.push_back(std::move(task));
  }
  return tasks;
}

ojson state_json(const CarState& s) {
  return ojson{{"x", s.x}, {"y", s.y}, {"theta", s.theta}, {"v", s.v}, {"gamma", s.gamma}};
}

ojson moving_json(const MovingObstacle& m) {
  ojson o{{"motion", motion_name(m.motion)}, {"x", m.x}, {"y", m.y}};
  if (m.motion == Motion::constant) {
    o["theta"] = m.theta;
    o["v"] = m.v;
    o["steer"] = m.steer;
    o["wheelbase"] = m.wheelbase;
  } else {
    o["v"] = m.v;
    if (m.motion == Motion::shuttle) {
      o["to"] = ojson::array({m.path.front().x, m.path.front().y});
    } else {
      o["path"] = ojson::array();
      for (const Point2& q : m.path) o["path"].push_back(ojson::array({q.x, q.y}));
    }
  }
  o["half_length"] = m.half_length;
  o["half_width"] = m.half_width;
  return o;
}

bool has_moving(const Dataset& d) {
  for (Split s : {Split::train, Split::val})
    for (const Task& t : d.tasks(s))
      if (!t.moving.empty()) return true;
  return false;
}

}  // namespace

const char* split_name(Split s) { return s == Split::train ? "train" : "val"; }

Split parse_split(const std::string& s) {
  if (s == "train") return Split::train;
  if (s == "val") return Split::val;
  throw std::invalid_argument("unknown split '" + s + "' (expected train or val)");
}

Dataset dataset_from_json(const json& j, const std::string& src, const VehicleConfig& vehicle) {
  check_keys(j, {"format", "format_version", "name", "version", "provenance", "maps", "splits"},
             src, "");
  if (as_string(require(j, "format", src, ""), src, "format") != kFormatName)
    json_fail(src, "format", std::string("expected \"") + kFormatName + "\"");
  const int fv = as_int(require(j, "format_version", src, ""), src, "format_version");
  if (fv < 1 || fv > kDatasetFormatVersion)
    json_fail(src, "format_version",
              "file has format version " + std::to_string(fv) +
                  ", this build reads versions 1 to " + std::to_string(kDatasetFormatVersion));
  Dataset d;
  d.name = as_string(require(j, "name", src, ""), src, "name");
  if (d.name.empty()) json_fail(src, "name", "must not be empty");
  d.version = as_int(require(j, "version", src, ""), src, "version");
  if (auto it = j.find("provenance"); it != j.end())
    d.provenance = as_string(*it, src, "provenance");

  const json& maps = require(j, "maps", src, "");
  if (!maps.is_array() || maps.empty())
    json_fail(src, "maps", "expected a non-empty array of maps");
  check_count(maps, kMaxMaps, "maps", src, "maps");
  for (std::size_t m = 0; m < maps.size(); ++m) {
    const std::string p = "maps[" + std::to_string(m) + "]";
    check_keys(maps[m], {"obstacles", "bounds"}, src, p);
    Map map;
    const json& obs = require(maps[m], "obstacles", src, p);
    if (!obs.is_array()) json_fail(src, p + ".obstacles", "expected an array of rectangles");
    check_count(obs, kMaxObstaclesPerMap, "obstacles", src, p + ".obstacles");
    for (std::size_t k = 0; k < obs.size(); ++k)
      map.obstacles.push_back(parse_rect(obs[k], src, p + ".obstacles[" + std::to_string(k) + "]"));
    if (auto it = maps[m].find("bounds"); it != maps[m].end() && !it->is_null())
      map.bounds = parse_bounds(*it, src, p + ".bounds");
    d.maps.push_back(std::move(map));
  }
  const json& splits = require(j, "splits", src, "");
  check_keys(splits, {"train", "val"}, src, "splits");
  d.train = parse_split(splits, "train", d, vehicle, fv, src);
  d.val = parse_split(splits, "val", d, vehicle, fv, src);
  if (d.train.empty())
    json_fail(src, "splits.train", "empty split: a dataset needs training tasks");
  return d;
}

Dataset load_dataset(const std::string& path, const VehicleConfig& vehicle) {
  return dataset_from_json(read_json_file(path, "dataset"), path, vehicle);
}

std::string dataset_to_string(const Dataset& d) {
  std::ostringstream o;
  o << "{\n";
  o << "  \"format\": " << ojson(kFormatName).dump() << ",\n";
  // Version 1 where no task moves: static datasets keep their bytes and hashes.
  o << "  \"format_version\": " << (has_moving(d) ? kDatasetFormatVersion : 1) << ",\n";
  o << "  \"name\": " << ojson(d.name).dump() << ",\n";
  o << "  \"version\": " << d.version << ",\n";
  o << "  \"provenance\": " << ojson(d.provenance).dump() << ",\n";
  o << "  \"maps\": [\n";
  for (std::size_t m = 0; m < d.maps.size(); ++m) {
    ojson map;
    map["obstacles"] = ojson::array();
    for (const Rect& r : d.maps[m].obstacles)
      map["obstacles"].push_back(ojson{{"cx", r.cx},
                                       {"cy", r.cy},
                                       {"theta", r.theta},
                                       {"half_length", r.half_length},
                                       {"half_width", r.half_width}});
    if (const auto& b = d.maps[m].bounds)
      map["bounds"] =
          ojson{{"xmin", b->xmin}, {"ymin", b->ymin}, {"xmax", b->xmax}, {"ymax", b->ymax}};
    o << "    " << map.dump() << (m + 1 < d.maps.size() ? ",\n" : "\n");
  }
  o << "  ],\n";
  o << "  \"splits\": {\n";
  for (Split s : {Split::train, Split::val}) {
    const auto& tasks = d.tasks(s);
    o << "    \"" << split_name(s) << "\": [" << (tasks.empty() ? "" : "\n");
    for (std::size_t i = 0; i < tasks.size(); ++i) {
      ojson t{{"map", tasks[i].map},
              {"start", state_json(tasks[i].start)},
              {"goal", state_json(tasks[i].goal)}};
      if (!tasks[i].moving.empty()) {
        t["moving"] = ojson::array();
        for (const MovingObstacle& m : tasks[i].moving) t["moving"].push_back(moving_json(m));
      }
      o << "      " << t.dump() << (i + 1 < tasks.size() ? ",\n" : "\n");
    }
    o << (tasks.empty() ? "]" : "    ]") << (s == Split::train ? ",\n" : "\n");
  }
  o << "  }\n}\n";
  return o.str();
}

void save_dataset(const Dataset& d, const std::string& path) {
  write_file_atomic(path, dataset_to_string(d));
}

std::string dataset_hash(const Dataset& d) {
  const std::uint64_t h = fnv1a64(dataset_to_string(d));
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

}  // namespace navenv
