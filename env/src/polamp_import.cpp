#include "navenv/env/polamp_import.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <stdexcept>
#include <string_view>

#include <nlohmann/json.hpp>

#include "navenv/env/scenario.hpp"
#include "navenv/util/input_file.hpp"

namespace navenv {

namespace fs = std::filesystem;

namespace {

// One data line of a POLAMP file: its 1-based line number and its numbers.
struct Row {
  int line = 0;
  std::vector<double> values;
};

[[noreturn]] void fail(const fs::path& file, int line, const std::string& what) {
  std::string msg = file.string();
  if (line > 0) msg += ": line " + std::to_string(line);
  throw std::runtime_error(msg + ": " + what);
}

std::string_view trim(std::string_view s) {
  const auto is_space = [](char c) { return c == ' ' || c == '\r' || c == '\n' || c == '\t'; };
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
  return s;
}

// Tab-separated fields; the trailing tab of the format gives no extra field.
std::vector<std::string_view> split_tabs(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t pos = 0;
  while (true) {
    const std::size_t tab = line.find('\t', pos);
    out.push_back(trim(line.substr(pos, tab == std::string_view::npos ? tab : tab - pos)));
    if (tab == std::string_view::npos) break;
    pos = tab + 1;
  }
  if (!out.empty() && out.back().empty()) out.pop_back();
  return out;
}

double parse_number(std::string_view field, const fs::path& file, int line, int column) {
  double v = 0;
  const char* first = field.data();
  const char* last = field.data() + field.size();
  if (!field.empty() && *first == '+') ++first;  // from_chars refuses a leading '+'
  const auto [ptr, ec] = std::from_chars(first, last, v);
  if (field.empty() || ec != std::errc() || ptr != last)
    fail(file, line,
         "column " + std::to_string(column) + ": '" + std::string(field) + "' is not a number");
  if (!std::isfinite(v))
    fail(file, line,
         "column " + std::to_string(column) + ": '" + std::string(field) + "' is not finite");
  if (!(std::abs(v) <= kDatasetBound))  // as dataset validation: float32 must hold it
    fail(file, line,
         "column " + std::to_string(column) + ": '" + std::string(field) +
             "' is beyond the bound |value| <= 1e6");
  return v;
}

// Reads a POLAMP file: first line a count, then exactly that many rows of `columns` numbers.
// Trailing blank lines are allowed; a blank line before the last row is an error.
std::vector<Row> read_table(const fs::path& file, std::size_t columns) {
  std::istringstream in(read_input_file(file.string(), "POLAMP file"));
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(std::move(l));
  while (!lines.empty() && trim(lines.back()).empty()) lines.pop_back();
  if (lines.empty()) fail(file, 1, "empty file (expected a count on the first line)");

  const std::string_view count_text = trim(lines[0]);
  long long count = -1;
  {
    const char* last = count_text.data() + count_text.size();
    const auto [ptr, ec] = std::from_chars(count_text.data(), last, count);
    if (count_text.empty() || ec != std::errc() || ptr != last || count < 0)
      fail(file, 1,
           "bad count '" + std::string(count_text) + "' (expected a non-negative integer)");
  }
  std::vector<Row> rows;
  rows.reserve(lines.size() - 1);
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const int line = static_cast<int>(i) + 1;
    const std::vector<std::string_view> fields = split_tabs(lines[i]);
    if (fields.empty()) fail(file, line, "blank line");
    if (fields.size() != columns)
      fail(file, line,
           "expected " + std::to_string(columns) + " tab-separated columns, got " +
               std::to_string(fields.size()));
    Row r;
    r.line = line;
    for (std::size_t c = 0; c < fields.size(); ++c)
      r.values.push_back(parse_number(fields[c], file, line, static_cast<int>(c) + 1));
    rows.push_back(std::move(r));
  }
  if (static_cast<long long>(rows.size()) != count)
    fail(file, 1,
         "count says " + std::to_string(count) + " rows but the file has " +
             std::to_string(rows.size()));
  return rows;
}

Map read_obstacles(const fs::path& file) {
  Map m;
  for (const Row& r : read_table(file, 5)) {
    // Column order of the format: cx cy theta half_width half_length.
    const Rect rect{r.values[0], r.values[1], r.values[2], r.values[4], r.values[3]};
    if (!(rect.half_width > 0)) fail(file, r.line, "column 4 (half_width) must be positive");
    if (!(rect.half_length > 0)) fail(file, r.line, "column 5 (half_length) must be positive");
    m.obstacles.push_back(rect);
  }
  return m;
}

// The map index of "obstacle_map{i}.txt", "train_map{i}.txt" or "val_map{i}.txt" (with
// `dynamic`: "dyn_train_map{i}.txt" or "dyn_val_map{i}.txt" instead), else -1.
long polamp_file_index(std::string_view name, bool dynamic) {
  constexpr std::string_view kSuffix = ".txt";
  if (name.size() <= kSuffix.size() || name.substr(name.size() - kSuffix.size()) != kSuffix)
    return -1;
  name.remove_suffix(kSuffix.size());
  static constexpr std::array<std::string_view, 3> kStatic{"obstacle_map", "train_map", "val_map"};
  static constexpr std::array<std::string_view, 3> kDynamic{"obstacle_map", "dyn_train_map",
                                                            "dyn_val_map"};
  for (const std::string_view prefix : dynamic ? kDynamic : kStatic) {
    if (name.substr(0, prefix.size()) != prefix) continue;
    const std::string_view digits = name.substr(prefix.size());
    if (digits.empty() || digits.size() > 9 || (digits.size() > 1 && digits[0] == '0')) return -1;
    long index = 0;
    const auto [ptr, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), index);
    return ec == std::errc() && ptr == digits.data() + digits.size() ? index : -1;
  }
  return -1;
}

std::string format_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

// The checks of dataset validation that a row can fail, named by file and line: the start's
// speed and steering.
void check_row(const Task& t, const VehicleConfig& vehicle, const fs::path& file, int line) {
  if (t.start.v < vehicle.v_min || t.start.v > vehicle.v_max)
    fail(file, line,
         "column 4: start speed " + format_number(t.start.v) + " outside the vehicle's range [" +
             format_number(vehicle.v_min) + ", " + format_number(vehicle.v_max) + "]");
  if (std::abs(t.start.gamma) > vehicle.gamma_max)
    fail(file, line,
         "column 5: start steering " + format_number(t.start.gamma) + " beyond gamma_max " +
             format_number(vehicle.gamma_max));
}

// The importer of both formats: `dyn` null reads train_map{i}.txt rows of 10 numbers, else
// dyn_train_map{i}.txt rows of 15 with one mover each.
PolampImport import_folder(const std::string& dir_arg, const std::string& name,
                           const VehicleConfig& vehicle, const DynamicImportOptions* dyn);

}  // namespace

MovingObstacle polamp_dynamic_mover(double x, double y, double theta, double v, double steer,
                                    const VehicleConfig& vehicle,
                                    const DynamicImportOptions& options) {
  MovingObstacle m;
  m.motion = Motion::constant;
  // The reference envs that read these rows centre the box wheel_base / 2 ahead of (x, y)
  // (shift_state, getCentredCoordinates).
  const double ahead = 0.5 * vehicle.wheelbase;
  m.x = x + ahead * std::cos(theta);
  m.y = y + ahead * std::sin(theta);
  m.theta = theta;
  m.v = v;
  m.steer = steer;
  m.wheelbase = vehicle.wheelbase;
  m.half_length = options.half_length;
  m.half_width = options.half_width;
  return m;
}

std::string describe_dropped(const DroppedTask& d) {
  const auto pose = [](const char* what, const CarState& c) {
    return std::string(what) + " (" + format_number(c.x) + ", " + format_number(c.y) + ", " +
           format_number(c.theta) + ")";
  };
  std::string where;
  if (d.start_collides) where = pose("start", d.task.start);
  if (d.start_collides && d.goal_collides) where += " and ";
  if (d.goal_collides) where += pose("goal", d.task.goal);
  std::string why = where.empty() ? "" : where + " in collision";
  if (d.mover_overlaps_start)
    why +=
        (why.empty() ? "" : ", ") + pose("start", d.task.start) + " overlaps the moving obstacle";
  return d.file + ":" + std::to_string(d.line) + ": " + split_name(d.split) + " task dropped, " +
         why;
}

CarState polamp_to_rear_axle(const CarState& front, const VehicleConfig& vehicle) {
  CarState rear = front;
  rear.x = front.x - vehicle.wheelbase * std::cos(front.theta);
  rear.y = front.y - vehicle.wheelbase * std::sin(front.theta);
  return rear;
}

PolampImport import_polamp(const std::string& dir, const std::string& name,
                           const VehicleConfig& vehicle) {
  return import_folder(dir, name, vehicle, nullptr);
}

PolampImport import_polamp_dynamic(const std::string& dir, const std::string& name,
                                   const VehicleConfig& vehicle,
                                   const DynamicImportOptions& options) {
  if (!(options.half_length > 0) || !(options.half_width > 0) ||
      !(options.half_length <= kDatasetBound) || !(options.half_width <= kDatasetBound))
    throw std::invalid_argument("import-polamp --dynamic: the mover's extents must be positive");
  return import_folder(dir, name, vehicle, &options);
}

namespace {

PolampImport import_folder(const std::string& dir_arg, const std::string& name,
                           const VehicleConfig& vehicle, const DynamicImportOptions* dyn) {
  const fs::path dir(dir_arg);
  const bool dynamic = dyn != nullptr;
  const std::string task_prefix = dynamic ? "dyn_" : "";
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) fail(dir, 0, "not a directory");

  // Maps are numbered 0, 1, ...: find the highest index of any POLAMP file, then require all.
  long highest = -1;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const long index = polamp_file_index(entry.path().filename().string(), dynamic);
    highest = std::max(highest, index);
  }
  if (highest < 0)
    fail(dir, 0,
         dynamic ? "no POLAMP dynamic files (obstacle_map0.txt, dyn_train_map0.txt, ...)"
                 : "no POLAMP files (obstacle_map0.txt, train_map0.txt, ...)");

  PolampImport out;
  Dataset& d = out.dataset;
  PolampImportReport& rep = out.report;
  for (long i = 0; i <= highest; ++i) {
    const fs::path obstacles = dir / ("obstacle_map" + std::to_string(i) + ".txt");
    if (!fs::exists(obstacles))
      fail(obstacles, 0,
           "missing (maps must be numbered 0.." + std::to_string(highest) + " without gaps)");
    d.maps.push_back(read_obstacles(obstacles));
    rep.files.push_back(obstacles.filename().string());
  }
  rep.maps = static_cast<int>(d.maps.size());

  for (const Split split : {Split::train, Split::val}) {
    std::vector<Task>& tasks = split == Split::train ? d.train : d.val;
    int& read = split == Split::train ? rep.train_read : rep.val_read;
    for (long i = 0; i <= highest; ++i) {
      const std::string fname =
          task_prefix + split_name(split) + "_map" + std::to_string(i) + ".txt";
      const fs::path file = dir / fname;
      if (!fs::exists(file)) {
        if (split == Split::train) fail(file, 0, "missing (every map needs its training tasks)");
        continue;  // validation files are optional
      }
      rep.files.push_back(fname);
      const Map& map = d.maps[static_cast<std::size_t>(i)];
      for (const Row& r : read_table(file, dynamic ? 15 : 10)) {
        const auto& v = r.values;
        Task read_task;  // the file's front-axle poses (and rear-axle obstacle)
        read_task.map = static_cast<int>(i);
        read_task.start = CarState{v[0], v[1], v[2], v[3], v[4]};
        read_task.goal = CarState{v[5], v[6], v[7], v[8], v[9]};
        ++read;
        check_row(read_task, vehicle, file, r.line);
        Task t = read_task;
        t.start = polamp_to_rear_axle(read_task.start, vehicle);
        t.goal = polamp_to_rear_axle(read_task.goal, vehicle);
        bool mover_hit = false;
        if (dynamic) {
          if (!(std::abs(v[14]) < 1.5))
            fail(file, r.line,
                 "column 15: obstacle steering " + format_number(v[14]) +
                     " outside (-1.5, 1.5) rad");
          MovingObstacle as_read;
          as_read.x = v[10];
          as_read.y = v[11];
          as_read.theta = v[12];
          as_read.v = v[13];
          as_read.steer = v[14];
          read_task.moving = {as_read};
          const MovingObstacle m =
              polamp_dynamic_mover(v[10], v[11], v[12], v[13], v[14], vehicle, *dyn);
          mover_hit = car_overlaps(vehicle, mover_rect(m, mover_start(m)), t.start);
          t.moving = {m};
        }
        const bool start_hit = car_collides(vehicle, map, t.start);
        const bool goal_hit = car_collides(vehicle, map, t.goal);
        if (start_hit || goal_hit || mover_hit)
          rep.dropped.push_back(
              DroppedTask{split, fname, r.line, read_task, start_hit, goal_hit, mover_hit});
        else
          tasks.push_back(t);
      }
    }
  }

  if (d.train.empty())
    fail(dir, 0,
         "no training task left: " + std::to_string(rep.train_read) + " train task line(s) read, " +
             std::to_string(rep.dropped.size()) + " task(s) dropped (start or goal in collision" +
             (dynamic ? ", or start on the moving obstacle" : "") +
             "); a dataset needs training tasks");
  d.name = name.empty() ? fs::absolute(dir).lexically_normal().filename().string() : name;
  if (d.name.empty())
    d.name = fs::absolute(dir).lexically_normal().parent_path().filename().string();
  d.version = 1;
  std::ostringstream prov;
  prov << "navenv-dataset import-polamp " << dir_arg;
  if (dynamic) {
    prov << " --dynamic";
    const DynamicImportOptions def;
    if (dyn->half_length != def.half_length)
      prov << " --mover-length " << format_number(2 * dyn->half_length);
    if (dyn->half_width != def.half_width)
      prov << " --mover-width " << format_number(2 * dyn->half_width);
  }
  prov << " --name " << d.name << " (" << rep.maps
       << " maps; front-axle poses moved to the rear axle; ";
  if (dynamic)
    prov << "one constant mover per row, its (x, y) the rear axle, box centre wheelbase / 2 "
            "ahead; ";
  prov << rep.train_read << " train and " << rep.val_read << " val task lines read; "
       << rep.dropped.size() << " dropped, start or goal in collision";
  if (dynamic) prov << " or start on the mover";
  for (const DroppedTask& t : rep.dropped) prov << "; " << t.file << ":" << t.line;
  prov << ")";
  d.provenance = prov.str();
  // What `navenv-dataset validate` would say of the output, before anything is written.
  dataset_from_json(nlohmann::json::parse(dataset_to_string(d)), dir_arg + " (imported)", vehicle);
  return out;
}

}  // namespace

}  // namespace navenv
