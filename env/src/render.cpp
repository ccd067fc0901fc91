#include "navenv/env/render.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <span>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "navenv/util/input_file.hpp"
#include "navenv/util/json_file.hpp"

namespace navenv {

namespace {

constexpr std::array<const char*, 6> kPalette{"#1f77b4", "#d62728", "#9467bd",
                                              "#8c564b", "#e377c2", "#17becf"};
constexpr const char* kStartColour = "#2ca02c";
constexpr const char* kGoalColour = "#ff7f0e";
constexpr const char* kObstacleFill = "#9e9e9e";
constexpr const char* kObstacleStroke = "#424242";
constexpr const char* kMarginColour = "#e53935";
// Moving obstacles: colours of their own (none is in kPalette or the scene's).
constexpr std::array<const char*, 3> kMoverPalette{"#b8860b", "#607d8b", "#827717"};
// How far outside the static drawing (map, cars, trajectories) a mover may widen the extent [m]:
// a mover that drives away is drawn until it leaves the picture, the picture stays the map's.
constexpr double kMoverReach = 3.0;

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  return buf;
}

// The one escaping of every text the SVG and HTML carry (titles, labels, outcomes, dataset
// names). What XML 1.0 does not allow, control characters and bytes that are not UTF-8, becomes
// U+FFFD, so a label like $'a\x01b' cannot make the file ill-formed.
std::string xml_escape(const std::string& s) {
  static const char kReplacement[] = "\xEF\xBF\xBD";  // U+FFFD in UTF-8
  std::string out;
  for (std::size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    const char* entity = c == '&'    ? "&amp;"
                         : c == '<'  ? "&lt;"
                         : c == '>'  ? "&gt;"
                         : c == '"'  ? "&quot;"
                         : c == '\'' ? "&apos;"
                                     : nullptr;
    if (entity) {
      out += entity;
      ++i;
      continue;
    }
    if (c < 0x80) {
      if (c >= 0x20 || c == '\t' || c == '\n' || c == '\r')
        out += static_cast<char>(c);
      else
        out += kReplacement;
      ++i;
      continue;
    }
    // A multi-byte UTF-8 sequence: its length from the lead byte, then continuation bytes.
    const std::size_t len = c >= 0xF0 && c <= 0xF4   ? 4
                            : c >= 0xE0 && c <= 0xEF ? 3
                            : c >= 0xC2 && c <= 0xDF ? 2
                                                     : 0;
    std::uint32_t cp = len == 4 ? c & 0x07u : len == 3 ? c & 0x0Fu : c & 0x1Fu;
    std::size_t k = 1;
    for (; len && k < len && i + k < s.size(); ++k) {
      const auto cc = static_cast<unsigned char>(s[i + k]);
      if ((cc & 0xC0) != 0x80) break;
      cp = (cp << 6) | (cc & 0x3Fu);
    }
    // Overlong forms, surrogates, U+FFFE/U+FFFF and beyond U+10FFFF are not allowed either.
    const bool ok = len && k == len && !(len == 3 && cp < 0x800) && !(len == 4 && cp < 0x10000) &&
                    !(cp >= 0xD800 && cp <= 0xDFFF) && cp != 0xFFFE && cp != 0xFFFF &&
                    cp <= 0x10FFFF;
    if (ok)
      out.append(s, i, len);
    else
      out += kReplacement;
    i += ok ? len : std::max<std::size_t>(k, 1);
  }
  return out;
}

// World (metres, y up) to SVG pixels (y down).
struct View {
  double xmin = 0, ymax = 0, scale = 1, left = 0, top = 0;
  double px(double x) const { return left + (x - xmin) * scale; }
  double py(double y) const { return top + (ymax - y) * scale; }
  double len(double d) const { return d * scale; }
};

// Axis-aligned extent of the drawing in world coordinates.
struct Extent {
  double xmin = std::numeric_limits<double>::infinity(), ymin = xmin;
  double xmax = -xmin, ymax = -xmin;
  void add(double x, double y) {
    xmin = std::min(xmin, x), xmax = std::max(xmax, x);
    ymin = std::min(ymin, y), ymax = std::max(ymax, y);
  }
  void add_rect(double cx, double cy, double theta, double hl, double hw) {
    const double c = std::cos(theta), s = std::sin(theta);
    for (const double sx : {-1.0, 1.0})
      for (const double sy : {-1.0, 1.0})
        add(cx + sx * hl * c - sy * hw * s, cy + sx * hl * s + sy * hw * c);
  }
};

// A rectangle centred at (cx, cy) with heading theta; `extra` goes inside the element.
void rect(std::ostream& o, const View& v, double cx, double cy, double theta, double hl, double hw,
          double corner, const std::string& extra) {
  const double x = v.px(cx), y = v.py(cy);
  o << "<rect x=\"" << num(x - v.len(hl)) << "\" y=\"" << num(y - v.len(hw)) << "\" width=\""
    << num(v.len(2 * hl)) << "\" height=\"" << num(v.len(2 * hw)) << "\"";
  if (corner > 0) o << " rx=\"" << num(v.len(corner)) << "\" ry=\"" << num(v.len(corner)) << "\"";
  if (theta != 0)
    o << " transform=\"rotate(" << num(-theta * 180.0 / kPi) << " " << num(x) << " " << num(y)
      << ")\"";
  o << " " << extra << "/>\n";
}

// The car body at state s, with a line from the rear axle to the front bumper for the heading.
void car(std::ostream& o, const View& v, const VehicleConfig& vc, const CarState& s,
         const std::string& cls, const std::string& style, const char* mark = "#212121") {
  const BodyPose b = body_pose(vc, s);
  o << "<g class=\"" << cls << "\">";
  rect(o, v, b.cx, b.cy, b.theta, 0.5 * vc.length, 0.5 * vc.width, 0, style);
  // A chevron pointing forward near the front bumper, and a dot on the rear axle (x, y).
  const double c = std::cos(s.theta), sn = std::sin(s.theta);
  const auto at = [&](double fwd, double left) {
    return num(v.px(s.x + fwd * c - left * sn)) + "," + num(v.py(s.y + fwd * sn + left * c));
  };
  const double front = vc.length - vc.rear_overhang, arm = std::min(0.8, 0.3 * vc.length);
  const double half = 0.3 * vc.width;
  o << "<polyline class=\"heading\" points=\"" << at(front - 0.15 - arm, half) << " "
    << at(front - 0.15, 0) << " " << at(front - 0.15 - arm, -half) << "\" fill=\"none\" stroke=\""
    << mark << "\" stroke-width=\"1\"/>";
  o << "<circle class=\"axle\" cx=\"" << num(v.px(s.x)) << "\" cy=\"" << num(v.py(s.y))
    << "\" r=\"1.5\" fill=\"" << mark << "\" stroke=\"none\"/></g>\n";
}

// Lidar rays from the body centre of `s`, with real ranges from the scenario; the rays see the
// moving obstacles' rectangles `moving` too.
void lidar(std::ostream& o, const View& v, const Scenario& sc, int map, const CarState& s,
           const char* colour, int index, std::span<const Rect> moving) {
  const EnvConfig& cfg = sc.config();
  std::vector<float> ranges(static_cast<std::size_t>(cfg.lidar.n_rays));
  std::vector<int> scratch(static_cast<std::size_t>(std::max(1, sc.max_obstacles())));
  const BodyPose b = body_pose(cfg.vehicle, s);
  const double min_clearance = sc.cast_lidar(map, b, ranges.data(), scratch.data(), moving);
  o << "<g id=\"lidar-" << index << "\" class=\"lidar\" data-min-clearance=\"" << num(min_clearance)
    << "\" stroke=\"" << colour << "\" stroke-opacity=\"0.45\" stroke-width=\"1\">\n";
  for (int k = 0; k < cfg.lidar.n_rays; ++k) {
    const double a = b.theta + 2.0 * kPi * k / cfg.lidar.n_rays;
    const double r = ranges[static_cast<std::size_t>(k)];
    const double ex = b.cx + r * std::cos(a), ey = b.cy + r * std::sin(a);
    o << "<line class=\"ray\" data-range=\"" << num(r) << "\" x1=\"" << num(v.px(b.cx))
      << "\" y1=\"" << num(v.py(b.cy)) << "\" x2=\"" << num(v.px(ex)) << "\" y2=\"" << num(v.py(ey))
      << "\"/>\n";
    if (r < cfg.lidar.range_max)
      o << "<circle class=\"hit\" cx=\"" << num(v.px(ex)) << "\" cy=\"" << num(v.py(ey))
        << "\" r=\"2\" fill=\"" << colour << "\" stroke=\"none\"/>\n";
  }
  o << "</g>\n";
}

// A "nice" scale-bar length (1, 2 or 5 times a power of ten), at most a quarter of `width`.
double nice_length(double width) {
  const double target = std::max(width / 4.0, 1e-3);
  const double p = std::pow(10.0, std::floor(std::log10(target)));
  for (const double m : {5.0, 2.0, 1.0})
    if (m * p <= target) return m * p;
  return p;
}

double field(const nlohmann::json& j, const char* key, const std::string& where, bool required) {
  const auto it = j.find(key);
  if (it == j.end()) {
    if (required) throw std::runtime_error(where + ": missing field '" + key + "'");
    return 0;
  }
  if (!it->is_number()) throw std::runtime_error(where + ": field '" + key + "' is not a number");
  const double v = it->get<double>();
  if (!std::isfinite(v)) throw std::runtime_error(where + ": field '" + key + "' is not finite");
  return v;
}

}  // namespace

Trajectory parse_trajectory_jsonl(const std::string& text, const std::string& source,
                                  const std::string& label) {
  Trajectory t;
  t.label = label;
  std::istringstream in(text);
  int line_no = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = source + ": line " + std::to_string(line_no);
    const nlohmann::json j = parse_json_text(line, where);
    if (!j.is_object()) throw std::runtime_error(where + ": expected a JSON object");
    CarState s;
    s.x = field(j, "x", where, true);
    s.y = field(j, "y", where, true);
    s.theta = field(j, "theta", where, true);
    s.v = field(j, "v", where, false);
    s.gamma = field(j, "gamma", where, false);
    t.states.push_back(s);
    if (j.contains("cost")) t.cost.push_back(field(j, "cost", where, true));
    if (const auto it = j.find("outcome"); it != j.end() && it->is_string())
      t.outcome = it->get<std::string>();
  }
  if (t.states.empty()) throw std::runtime_error(source + ": no trajectory lines");
  if (t.cost.size() != t.states.size()) t.cost.clear();  // only where every line has one
  return t;
}

Trajectory load_trajectory_jsonl(const std::string& path, const std::string& label) {
  return parse_trajectory_jsonl(read_input_file(path, "trajectory"), path, label);
}

namespace {

// What every part of a task's drawing needs: the task, its map, the sizes and the transform.
struct Layout {
  Layout(const Task& t, const Map& m, const EnvConfig& c) : tk(t), map(m), cfg(c) {}
  const Task& tk;
  const Map& map;
  const EnvConfig& cfg;
  std::string title;
  double margin = 0, tol = 0;
  int every = 1;
  Extent e;
  std::vector<std::string> labels;  // of the trajectories, in the legend
  // The states of each moving obstacle of the task after steps 0..N (mover_trajectory): N is
  // the longest trajectory's last step, or max_episode_steps without trajectories.
  std::vector<std::vector<MoverState>> movers;
  // The rectangles of the task's movers after step k.
  std::vector<Rect> mover_rects(std::size_t k) const {
    std::vector<Rect> r;
    for (std::size_t i = 0; i < movers.size(); ++i)
      r.push_back(mover_rect(tk.moving[i], movers[i][std::min(k, movers[i].size() - 1)]));
    return r;
  }
  View v;
  double title_h = 30, scale_h = 44, side = 12;
  double legend_w = 0, plot_w = 0, plot_h = 0, width = 0, height = 0;
  std::size_t n_legend = 0;
};

// Checks the task and the trajectories, and lays the picture out around them.
Layout plan(const Scenario& sc, Split split, int task, const std::vector<Trajectory>& trajectories,
            const RenderOptions& opt) {
  const Dataset& d = sc.dataset();
  const std::vector<Task>& tasks = d.tasks(split);
  if (task < 0 || task >= static_cast<int>(tasks.size()))
    throw std::out_of_range(std::string("task ") + std::to_string(task) + " out of range: split " +
                            split_name(split) + " of dataset " + d.name + " has " +
                            std::to_string(tasks.size()) + " tasks");
  for (const Trajectory& t : trajectories)
    if (t.states.empty()) throw std::invalid_argument("trajectory '" + t.label + "' is empty");
  const Task& tk = tasks[static_cast<std::size_t>(task)];
  Layout L(tk, d.maps[static_cast<std::size_t>(tk.map)], sc.config());
  const Map& map = L.map;
  const VehicleConfig& vc = L.cfg.vehicle;
  L.title = opt.title.empty() ? d.name + " - " + split_name(split) + " task " +
                                    std::to_string(task) + " (map " + std::to_string(tk.map) + ")"
                              : opt.title;
  L.margin = opt.margin < 0 ? L.cfg.episode.r_safety : opt.margin;
  const double scale = opt.pixels_per_metre > 0 ? opt.pixels_per_metre : 16;
  L.every = std::max(1, opt.car_every);

  // Extent: everything drawn, plus the lidar reach of the drawn poses, plus a metre of air.
  Extent& e = L.e;
  for (const Rect& r : map.obstacles)
    e.add_rect(r.cx, r.cy, r.theta, r.half_length + L.margin, r.half_width + L.margin);
  if (map.bounds) {
    e.add(map.bounds->xmin, map.bounds->ymin);
    e.add(map.bounds->xmax, map.bounds->ymax);
  }
  const auto add_car = [&](const CarState& s) {
    const BodyPose b = body_pose(vc, s);
    e.add_rect(b.cx, b.cy, b.theta, 0.5 * vc.length, 0.5 * vc.width);
  };
  add_car(tk.start);
  add_car(tk.goal);
  L.tol = L.cfg.episode.goal_tolerance;
  e.add(tk.goal.x - L.tol, tk.goal.y - L.tol);
  e.add(tk.goal.x + L.tol, tk.goal.y + L.tol);
  for (const Trajectory& t : trajectories)
    for (const CarState& s : t.states) add_car(s);
  if (!tk.moving.empty()) {
    std::size_t longest_run = 0;
    for (const Trajectory& t : trajectories) longest_run = std::max(longest_run, t.states.size());
    const int steps =
        trajectories.empty() ? L.cfg.episode.max_episode_steps : static_cast<int>(longest_run) - 1;
    for (const MovingObstacle& m : tk.moving) L.movers.push_back(mover_trajectory(m, steps, vc.dt));
    // The movers widen the picture only up to kMoverReach around the rest of it: their corners
    // are clamped into that box, so one that drives away does not shrink the map to a dot.
    const Extent box = e;
    const auto clamp_add = [&](double x, double y) {
      e.add(std::clamp(x, box.xmin - kMoverReach, box.xmax + kMoverReach),
            std::clamp(y, box.ymin - kMoverReach, box.ymax + kMoverReach));
    };
    for (std::size_t i = 0; i < L.movers.size(); ++i)
      for (const MoverState& s : L.movers[i]) {
        Extent corners;
        corners.add_rect(s.x, s.y, s.theta, tk.moving[i].half_length, tk.moving[i].half_width);
        clamp_add(corners.xmin, corners.ymin);
        clamp_add(corners.xmax, corners.ymax);
      }
  }
  const double pad = 1.0;
  e.xmin -= pad, e.ymin -= pad, e.xmax += pad, e.ymax += pad;

  for (std::size_t i = 0; i < trajectories.size(); ++i) {
    const Trajectory& t = trajectories[i];
    std::string label = t.label.empty() ? "trajectory " + std::to_string(i + 1) : t.label;
    label += " (" + (t.outcome.empty() ? "" : t.outcome + ", ") + std::to_string(t.states.size()) +
             " poses)";
    L.labels.push_back(std::move(label));
  }
  std::size_t longest = 24;  // the fixed entries
  for (const std::string& l : L.labels) longest = std::max(longest, l.size());
  L.legend_w = 34 + 7.0 * static_cast<double>(longest) + 24;
  View& v = L.v;
  v.xmin = e.xmin;
  v.ymax = e.ymax;
  v.scale = scale;
  v.left = L.side;
  v.top = L.title_h;
  L.plot_w = (e.xmax - e.xmin) * scale, L.plot_h = (e.ymax - e.ymin) * scale;
  L.width = L.side + L.plot_w + L.side + L.legend_w;
  L.n_legend = 5 + trajectories.size() + (L.movers.empty() ? 0 : 1);
  L.height =
      L.title_h + std::max(L.plot_h, 24.0 * static_cast<double>(L.n_legend) + 20) + L.scale_h;
  return L;
}

// The <svg> element (with the plot's transform as data-* attributes when `transform`), the
// title, the plot's frame and the opening of the world group, clipped to the plot.
void open_svg(std::ostream& o, const Layout& L, bool transform) {
  const View& v = L.v;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << num(L.width) << "\" height=\""
    << num(L.height) << "\" viewBox=\"0 0 " << num(L.width) << " " << num(L.height)
    << "\" font-family=\"sans-serif\" font-size=\"12\"";
  if (transform) {
    char buf[256];
    std::snprintf(
        buf, sizeof buf,
        " data-xmin=\"%.17g\" data-ymax=\"%.17g\" data-scale=\"%.17g\" data-left=\"%.17g\" "
        "data-top=\"%.17g\"",
        v.xmin, v.ymax, v.scale, v.left, v.top);
    o << buf;
  }
  o << ">\n";
  o << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  o << "<text id=\"title\" x=\"" << num(L.side) << "\" y=\"20\" font-size=\"15\">"
    << xml_escape(L.title) << "</text>\n";
  o << "<rect id=\"plot-area\" x=\"" << num(v.left) << "\" y=\"" << num(v.top) << "\" width=\""
    << num(L.plot_w) << "\" height=\"" << num(L.plot_h)
    << "\" fill=\"#fafafa\" stroke=\"#bdbdbd\"/>\n";

  o << "<defs><clipPath id=\"plot-clip\"><rect x=\"" << num(v.left) << "\" y=\"" << num(v.top)
    << "\" width=\"" << num(L.plot_w) << "\" height=\"" << num(L.plot_h)
    << "\"/></clipPath></defs>\n";
  o << "<g id=\"world\" clip-path=\"url(#plot-clip)\">\n";
}

// The map (safety margins, obstacles, bounds), the goal with its tolerance and the start.
void draw_scene(std::ostream& o, const Layout& L) {
  const View& v = L.v;
  const VehicleConfig& vc = L.cfg.vehicle;
  const double margin = L.margin;
  // Safety margin first, so the obstacles sit on top of it.
  o << "<g id=\"safety-margin\" fill=\"none\" stroke=\"" << kMarginColour
    << "\" stroke-width=\"1.2\" stroke-dasharray=\"5 3\">\n";
  for (const Rect& r : L.map.obstacles)
    rect(o, v, r.cx, r.cy, r.theta, r.half_length + margin, r.half_width + margin, margin,
         "class=\"margin\"");
  o << "</g>\n";
  o << "<g id=\"obstacles\" fill=\"" << kObstacleFill << "\" stroke=\"" << kObstacleStroke
    << "\" stroke-width=\"1\">\n";
  for (const Rect& r : L.map.obstacles)
    rect(o, v, r.cx, r.cy, r.theta, r.half_length, r.half_width, 0, "class=\"obstacle\"");
  o << "</g>\n";
  if (L.map.bounds) {
    const Bounds& b = *L.map.bounds;
    o << "<rect id=\"bounds\" x=\"" << num(v.px(b.xmin)) << "\" y=\"" << num(v.py(b.ymax))
      << "\" width=\"" << num(v.len(b.xmax - b.xmin)) << "\" height=\""
      << num(v.len(b.ymax - b.ymin))
      << "\" fill=\"none\" stroke=\"#212121\" stroke-width=\"2\"/>\n";
  }

  // Goal tolerance, goal and start cars.
  o << "<g id=\"goal\">\n";
  o << "<circle class=\"goal-tolerance\" cx=\"" << num(v.px(L.tk.goal.x)) << "\" cy=\""
    << num(v.py(L.tk.goal.y)) << "\" r=\"" << num(v.len(L.tol)) << "\" fill=\"none\" stroke=\""
    << kGoalColour << "\" stroke-dasharray=\"3 3\"/>\n";
  car(o, v, vc, L.tk.goal, "car goal-car",
      std::string("fill=\"") + kGoalColour + "\" fill-opacity=\"0.35\" stroke=\"" + kGoalColour +
          "\" stroke-width=\"1.5\"");
  o << "</g>\n";
  o << "<g id=\"start\">\n";
  car(o, v, vc, L.tk.start, "car start-car",
      std::string("fill=\"") + kStartColour + "\" fill-opacity=\"0.35\" stroke=\"" + kStartColour +
          "\" stroke-width=\"1.5\"");
  o << "</g>\n";
}

// Trajectory i: the path of the rear axle; with `cars`, under it the car every L.every steps
// and at the end.
void draw_trajectory(std::ostream& o, const Layout& L, const Trajectory& t, std::size_t i,
                     bool cars) {
  const View& v = L.v;
  const char* colour = kPalette[i % kPalette.size()];
  o << "<g id=\"trajectory-" << i << "\" class=\"trajectory\" data-label=\"" << xml_escape(t.label)
    << "\" data-steps=\"" << t.states.size() << "\">\n";
  for (std::size_t k = 0; k < t.states.size() && cars; ++k) {
    const bool last = k + 1 == t.states.size();
    if (k % static_cast<std::size_t>(L.every) != 0 && !last) continue;
    car(o, v, L.cfg.vehicle, t.states[k], last ? "car traj-car last" : "car traj-car",
        std::string("fill=\"") + (last ? colour : "none") + "\" fill-opacity=\"0.3\" stroke=\"" +
            colour + "\" stroke-opacity=\"" + (last ? "1" : "0.55") + "\" stroke-width=\"1\"",
        colour);
  }
  o << "<polyline class=\"path\" fill=\"none\" stroke=\"" << colour
    << "\" stroke-width=\"2\" points=\"";
  for (std::size_t k = 0; k < t.states.size(); ++k)
    o << (k ? " " : "") << num(v.px(t.states[k].x)) << "," << num(v.py(t.states[k].y));
  o << "\"/>\n</g>\n";
}

// The moving obstacles (none for a static task): each one's centre path over steps 0..N as a
// dashed polyline in its own colour, its box at step 0 and at N (solid) and, faded, every
// L.every steps like the cars along the trajectories. With `boxes` false only the paths (the
// page moves a box of its own).
void draw_movers(std::ostream& o, const Layout& L, bool boxes) {
  if (L.movers.empty()) return;
  const View& v = L.v;
  o << "<g id=\"moving\">\n";
  for (std::size_t i = 0; i < L.movers.size(); ++i) {
    const MovingObstacle& m = L.tk.moving[i];
    const std::vector<MoverState>& states = L.movers[i];
    const char* colour = kMoverPalette[i % kMoverPalette.size()];
    o << "<g id=\"mover-" << i << "\" class=\"mover\" data-index=\"" << i << "\" data-motion=\""
      << motion_name(m.motion) << "\" data-steps=\"" << states.size() - 1 << "\">\n";
    for (std::size_t k = 0; k < states.size() && boxes; ++k) {
      const bool first = k == 0, last = k + 1 == states.size();
      if (k % static_cast<std::size_t>(L.every) != 0 && !last) continue;
      const MoverState& s = states[k];
      const std::string cls = first ? "mover-box first" : last ? "mover-box last" : "mover-box";
      rect(o, v, s.x, s.y, s.theta, m.half_length, m.half_width, 0,
           "class=\"" + cls + "\" data-step=\"" + std::to_string(k) + "\" fill=\"" + colour +
               "\" fill-opacity=\"" + (first || last ? "0.35" : "0.08") + "\" stroke=\"" + colour +
               "\" stroke-opacity=\"" + (first || last ? "1" : "0.45") + "\" stroke-width=\"" +
               (first || last ? "1.5" : "1") + "\"");
    }
    o << "<polyline class=\"mover-path\" fill=\"none\" stroke=\"" << colour
      << "\" stroke-opacity=\"0.7\" stroke-width=\"1.5\" stroke-dasharray=\"6 3\" points=\"";
    for (std::size_t k = 0; k < states.size(); ++k)
      o << (k ? " " : "") << num(v.px(states[k].x)) << "," << num(v.py(states[k].y));
    o << "\"/>\n</g>\n";
  }
  o << "</g>\n";
}

// The page's movers: a box per moving obstacle around the origin, forward along +x, opaque in
// its colour; the script translates and rotates it, and marks the shown state on it (data-x,
// data-y, data-theta in metres and radians).
void draw_animated_movers(std::ostream& o, const Layout& L) {
  if (L.movers.empty()) return;
  const View& v = L.v;
  o << "<g id=\"anim-movers\">\n";
  for (std::size_t i = 0; i < L.movers.size(); ++i) {
    const MovingObstacle& m = L.tk.moving[i];
    const MoverState& s = L.movers[i].front();
    o << "<rect id=\"anim-mover-" << i << "\" class=\"mover\" data-index=\"" << i << "\" x=\""
      << num(-v.len(m.half_length)) << "\" y=\"" << num(-v.len(m.half_width)) << "\" width=\""
      << num(v.len(2 * m.half_length)) << "\" height=\"" << num(v.len(2 * m.half_width))
      << "\" transform=\"translate(" << num(v.px(s.x)) << " " << num(v.py(s.y)) << ") rotate("
      << num(-s.theta * 180.0 / kPi) << ")\" fill=\"" << kMoverPalette[i % kMoverPalette.size()]
      << "\" stroke=\"#212121\" stroke-width=\"1\"/>\n";
  }
  o << "</g>\n";
}

// The empty elements the page's script moves: the rays first, so the car is drawn over them.
// The car in a colour of its own (not the path's), opaque, so that it can be told apart on a
// screenshot.
void draw_animated_car(std::ostream& o, const Layout& L, bool lidar) {
  const View& v = L.v;
  const VehicleConfig& vc = L.cfg.vehicle;
  const char* colour = kPalette[0];
  constexpr const char* kCarColour = "#9467bd";
  o << "<g id=\"anim-lidar\" stroke=\"" << colour << "\" stroke-opacity=\"0.45\" stroke-width=\"1\""
    << (lidar ? "" : " display=\"none\"") << ">\n";
  for (int k = 0; k < L.cfg.lidar.n_rays; ++k) o << "<line class=\"ray\"/>\n";
  o << "</g>\n";
  draw_animated_movers(o, L);
  // The car around the origin, forward along +x; the script translates and rotates it.
  o << "<g id=\"anim-car\"><rect x=\"" << num(-v.len(0.5 * vc.length)) << "\" y=\""
    << num(-v.len(0.5 * vc.width)) << "\" width=\"" << num(v.len(vc.length)) << "\" height=\""
    << num(v.len(vc.width)) << "\" fill=\"" << kCarColour
    << "\" stroke=\"#212121\" stroke-width=\"1\"/>";
  const double arm = std::min(0.8, 0.3 * vc.length), half = 0.3 * vc.width;
  const double tip = vc.length / 2 - 0.15;
  const auto at = [&](double fwd, double left) {
    return num(v.len(fwd)) + "," + num(-v.len(left));
  };
  o << "<polyline points=\"" << at(tip - arm, half) << " " << at(tip, 0) << " "
    << at(tip - arm, -half) << "\" fill=\"none\" stroke=\"#212121\" stroke-width=\"1.5\"/>";
  o << "<circle cx=\"" << num(-v.len(vc.centre_offset()))
    << "\" cy=\"0\" r=\"2\" fill=\"#212121\"/></g>\n";
}

// Lidar of each trajectory's last pose, or of the start when there is none; the rays see the
// movers where they are at that step.
void draw_last_lidar(std::ostream& o, const Layout& L, const Scenario& sc,
                     const std::vector<Trajectory>& trajectories) {
  if (trajectories.empty()) {
    lidar(o, L.v, sc, L.tk.map, L.tk.start, kStartColour, 0, L.mover_rects(0));
    return;
  }
  for (std::size_t i = 0; i < trajectories.size(); ++i)
    lidar(o, L.v, sc, L.tk.map, trajectories[i].states.back(), kPalette[i % kPalette.size()],
          static_cast<int>(i), L.mover_rects(trajectories[i].states.size() - 1));
}

// The legend, right of the plot: the fixed entries, one per trajectory, and with `lidar` the
// rays' entry (its text after the number of rays).
void draw_legend(std::ostream& o, const Layout& L, std::size_t n_trajectories, bool lidar,
                 const char* lidar_text) {
  const double lx = L.side + L.plot_w + L.side + 8;
  double ly = L.v.top + 8;
  o << "<g id=\"legend\">\n";
  o << "<rect x=\"" << num(lx - 8) << "\" y=\"" << num(ly - 4) << "\" width=\""
    << num(L.legend_w - 12) << "\" height=\"" << num(24.0 * static_cast<double>(L.n_legend) + 8)
    << "\" fill=\"white\" stroke=\"#bdbdbd\"/>\n";
  const auto entry = [&](const std::string& swatch, const std::string& text) {
    o << "<g class=\"legend-entry\">" << swatch << "<text x=\"" << num(lx + 34) << "\" y=\""
      << num(ly + 13) << "\">" << xml_escape(text) << "</text></g>\n";
    ly += 24;
  };
  const auto box = [&](const std::string& style) {
    return "<rect x=\"" + num(lx) + "\" y=\"" + num(ly + 3) + "\" width=\"26\" height=\"12\" " +
           style + "/>";
  };
  const auto stroke = [&](const std::string& style) {
    return "<line x1=\"" + num(lx) + "\" y1=\"" + num(ly + 9) + "\" x2=\"" + num(lx + 26) +
           "\" y2=\"" + num(ly + 9) + "\" " + style + "/>";
  };
  entry(box(std::string("fill=\"") + kObstacleFill + "\" stroke=\"" + kObstacleStroke + "\""),
        "obstacle");
  char margin_text[64];
  std::snprintf(margin_text, sizeof margin_text, "safety margin %.2g m", L.margin);
  entry(box(std::string("rx=\"4\" fill=\"none\" stroke=\"") + kMarginColour +
            "\" stroke-dasharray=\"5 3\""),
        margin_text);
  entry(box(std::string("fill=\"") + kStartColour + "\" fill-opacity=\"0.35\" stroke=\"" +
            kStartColour + "\""),
        "start");
  char goal_text[64];
  std::snprintf(goal_text, sizeof goal_text, "goal (tolerance %.2g m)", L.tol);
  entry(box(std::string("fill=\"") + kGoalColour + "\" fill-opacity=\"0.35\" stroke=\"" +
            kGoalColour + "\""),
        goal_text);
  for (std::size_t i = 0; i < n_trajectories; ++i)
    entry(
        stroke(std::string("stroke=\"") + kPalette[i % kPalette.size()] + "\" stroke-width=\"3\""),
        L.labels[i]);
  if (!L.movers.empty())
    entry(box(std::string("fill=\"") + kMoverPalette[0] + "\" fill-opacity=\"0.35\" stroke=\"" +
              kMoverPalette[0] + "\" stroke-dasharray=\"6 3\""),
          "moving obstacle");
  if (lidar)
    entry(stroke(std::string("stroke=\"") + (n_trajectories == 0 ? kStartColour : kPalette[0]) +
                 "\" stroke-opacity=\"0.45\""),
          std::to_string(L.cfg.lidar.n_rays) + lidar_text);
  o << "</g>\n";
}

// The metre scale bar under the plot.
void draw_scale_bar(std::ostream& o, const Layout& L) {
  const View& v = L.v;
  const double bar_m = nice_length(L.e.xmax - L.e.xmin);
  const double bx = v.left, by = v.top + L.plot_h + 22;
  char bar_text[32];
  std::snprintf(bar_text, sizeof bar_text, "%g m", bar_m);
  o << "<g id=\"scale-bar\" data-metres=\"" << bar_m
    << "\" stroke=\"#212121\" stroke-width=\"2\">\n"
    << "<line x1=\"" << num(bx) << "\" y1=\"" << num(by) << "\" x2=\"" << num(bx + v.len(bar_m))
    << "\" y2=\"" << num(by) << "\"/>\n"
    << "<line x1=\"" << num(bx) << "\" y1=\"" << num(by - 5) << "\" x2=\"" << num(bx) << "\" y2=\""
    << num(by + 5) << "\"/>\n"
    << "<line x1=\"" << num(bx + v.len(bar_m)) << "\" y1=\"" << num(by - 5) << "\" x2=\""
    << num(bx + v.len(bar_m)) << "\" y2=\"" << num(by + 5) << "\"/>\n"
    << "<text x=\"" << num(bx + v.len(bar_m) + 8) << "\" y=\"" << num(by + 4)
    << "\" stroke=\"none\" fill=\"#212121\">" << bar_text << "</text>\n</g>\n";
}

// The SVG inside render_task_html's page: the trajectory and the movers as their paths only
// (no cars, no static lidar), the plot's transform on the <svg> and the elements the script
// moves; *view gets the transform, *movers the movers' states at every step of the trajectory.
std::string animated_svg(const Scenario& sc, Split split, int task, const Trajectory& trajectory,
                         const RenderOptions& opt, View* view,
                         std::vector<std::vector<MoverState>>* movers) {
  const std::vector<Trajectory> trajectories{trajectory};
  const Layout L = plan(sc, split, task, trajectories, opt);
  *view = L.v;
  *movers = L.movers;
  std::ostringstream o;
  open_svg(o, L, true);
  draw_scene(o, L);
  draw_movers(o, L, false);
  draw_trajectory(o, L, trajectory, 0, false);
  draw_animated_car(o, L, opt.lidar);
  o << "</g>\n";  // world
  draw_legend(o, L, trajectories.size(), opt.lidar, " lidar rays");
  draw_scale_bar(o, L);
  o << "</svg>\n";
  return o.str();
}

}  // namespace

std::string render_task_svg(const Scenario& sc, Split split, int task,
                            const std::vector<Trajectory>& trajectories, const RenderOptions& opt) {
  const Layout L = plan(sc, split, task, trajectories, opt);
  std::ostringstream o;
  o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  open_svg(o, L, false);
  draw_scene(o, L);
  draw_movers(o, L, true);
  for (std::size_t i = 0; i < trajectories.size(); ++i)
    draw_trajectory(o, L, trajectories[i], i, true);
  if (opt.lidar) draw_last_lidar(o, L, sc, trajectories);
  o << "</g>\n";  // world
  draw_legend(o, L, trajectories.size(), opt.lidar, " lidar rays, last pose");
  draw_scale_bar(o, L);
  o << "</svg>\n";
  return o.str();
}

namespace {

// The page's script: shows frame k (car transform, ray end points, panel), plays at a fixed rate.
constexpr const char* kPlayerScript = R"JS(
(function () {
  const body = document.body;
  window.addEventListener('error', function (e) { body.dataset.error = String(e.message); });
  const F = JSON.parse(document.getElementById('frames').textContent);
  const n = F.x.length, rays = document.querySelectorAll('#anim-lidar line');
  const car = document.getElementById('anim-car'), slider = document.getElementById('step');
  const M = F.movers || [], movers = document.querySelectorAll('#anim-movers .mover');
  const button = document.getElementById('play'), panel = document.getElementById('panel');
  const fmt = function (v, d) { return v === null ? '-' : v.toFixed(d); };
  slider.max = String(n - 1);
  body.dataset.steps = String(n - 1);
  let k = 0, timer = null;
  function show(i) {
    k = Math.max(0, Math.min(n - 1, i));
    car.setAttribute('transform', 'translate(' + F.x[k] + ' ' + F.y[k] + ') rotate(' + F.deg[k] + ')');
    for (let j = 0; j < movers.length; ++j) {
      const m = M[j];
      movers[j].setAttribute('transform', 'translate(' + m.px[k] + ' ' + m.py[k] + ') rotate(' + m.deg[k] + ')');
      movers[j].dataset.x = String(m.x[k]); movers[j].dataset.y = String(m.y[k]);
      movers[j].dataset.theta = String(m.theta[k]); movers[j].dataset.step = String(k);
    }
    const r = F.rays[k];
    for (let j = 0; j < rays.length; ++j) {
      rays[j].setAttribute('x1', F.x[k]); rays[j].setAttribute('y1', F.y[k]);
      rays[j].setAttribute('x2', r[2 * j]); rays[j].setAttribute('y2', r[2 * j + 1]);
    }
    slider.value = String(k);
    panel.textContent = 'step ' + k + ' / ' + (n - 1) + '   v ' + fmt(F.v[k], 2) + ' m/s   cost ' +
        fmt(F.cost[k], 3) + '   summed cost ' + fmt(F.sum_cost[k], 2) + '   min clearance ' +
        fmt(F.clearance[k], 2) + ' m' + (k === n - 1 && F.outcome ? '   ' + F.outcome : '');
    body.dataset.step = String(k);
    if (k === n - 1) { body.dataset.done = '1'; pause(); }
  }
  function pause() { if (timer !== null) { clearInterval(timer); timer = null; } button.textContent = 'play'; }
  function play() {
    if (k === n - 1) show(0);
    pause();
    button.textContent = 'pause';
    timer = setInterval(function () { show(k + 1); }, 1000 / F.steps_per_second);
  }
  button.addEventListener('click', function () { if (timer === null) play(); else pause(); });
  slider.addEventListener('input', function () { pause(); show(Number(slider.value)); });
  document.addEventListener('keydown', function (e) {
    if (e.key === 'ArrowRight') { pause(); show(k + 1); }
    if (e.key === 'ArrowLeft') { pause(); show(k - 1); }
    if (e.key === ' ') { e.preventDefault(); if (timer === null) play(); else pause(); }
  });
  const m = /step=(\d+)/.exec(location.hash);
  if (m) show(Number(m[1])); else { show(0); play(); }
})();
)JS";

// Rounds to the hundredth of a pixel (the SVG's own precision), to keep the page small.
double px2(double v) { return std::round(v * 100.0) / 100.0; }

}  // namespace

std::string render_task_html(const Scenario& sc, Split split, int task,
                             const Trajectory& trajectory, const RenderOptions& opt,
                             const AnimationOptions& anim) {
  if (!(anim.steps_per_second > 0) || !std::isfinite(anim.steps_per_second))
    throw std::invalid_argument("steps per second must be positive and finite");
  View v;
  std::vector<std::vector<MoverState>> movers;
  const std::string svg = animated_svg(sc, split, task, trajectory, opt, &v, &movers);
  const Task& tk = sc.dataset().tasks(split)[static_cast<std::size_t>(task)];
  const EnvConfig& cfg = sc.config();
  const int n_rays = cfg.lidar.n_rays;
  std::vector<float> ranges(static_cast<std::size_t>(n_rays));
  std::vector<int> scratch(static_cast<std::size_t>(std::max(1, sc.max_obstacles())));

  nlohmann::json f;
  f["steps_per_second"] = anim.steps_per_second;
  f["outcome"] = trajectory.outcome;
  nlohmann::json xs = nlohmann::json::array(), ys = xs, deg = xs, rays = xs, vs = xs, cost = xs,
                 sum_cost = xs, clearance = xs;
  double summed = 0;
  std::vector<Rect> rects(movers.size());
  for (std::size_t k = 0; k < trajectory.states.size(); ++k) {
    const CarState& s = trajectory.states[k];
    const BodyPose b = body_pose(cfg.vehicle, s);
    xs.push_back(px2(v.px(b.cx)));
    ys.push_back(px2(v.py(b.cy)));
    deg.push_back(px2(-b.theta * 180.0 / kPi));
    // Line k is the state after step k: the movers are where step k put them.
    for (std::size_t i = 0; i < movers.size(); ++i)
      rects[i] = mover_rect(tk.moving[i], movers[i][k]);
    const double min_clearance = sc.cast_lidar(tk.map, b, ranges.data(), scratch.data(), rects);
    nlohmann::json ends = nlohmann::json::array();
    for (int j = 0; j < n_rays; ++j) {
      const double a = b.theta + 2.0 * kPi * j / n_rays, r = ranges[static_cast<std::size_t>(j)];
      ends.push_back(px2(v.px(b.cx + r * std::cos(a))));
      ends.push_back(px2(v.py(b.cy + r * std::sin(a))));
    }
    rays.push_back(std::move(ends));
    vs.push_back(s.v);
    clearance.push_back(min_clearance);
    if (trajectory.cost.empty()) {
      cost.push_back(nullptr);
      sum_cost.push_back(nullptr);
    } else {
      // The first line is the reset (its cost is 0); each later line's cost is its step's.
      summed += trajectory.cost[k];
      cost.push_back(trajectory.cost[k]);
      sum_cost.push_back(summed);
    }
  }
  f["x"] = std::move(xs);
  f["y"] = std::move(ys);
  f["deg"] = std::move(deg);
  f["rays"] = std::move(rays);
  f["v"] = std::move(vs);
  f["cost"] = std::move(cost);
  f["sum_cost"] = std::move(sum_cost);
  f["clearance"] = std::move(clearance);
  // Per mover and step: the box centre in pixels and the rotation (the SVG's), and the state in
  // metres and radians (what the page marks on the element).
  if (!movers.empty()) {
    const auto round6 = [](double x) { return std::round(x * 1e6) / 1e6; };
    nlohmann::json ms = nlohmann::json::array();
    for (const std::vector<MoverState>& states : movers) {
      nlohmann::json mpx = nlohmann::json::array(), mpy = mpx, mdeg = mpx, mx = mpx, my = mpx,
                     mth = mpx;
      for (const MoverState& st : states) {
        mpx.push_back(px2(v.px(st.x)));
        mpy.push_back(px2(v.py(st.y)));
        mdeg.push_back(px2(-st.theta * 180.0 / kPi));
        mx.push_back(round6(st.x));
        my.push_back(round6(st.y));
        mth.push_back(round6(st.theta));
      }
      ms.push_back({{"px", std::move(mpx)},
                    {"py", std::move(mpy)},
                    {"deg", std::move(mdeg)},
                    {"x", std::move(mx)},
                    {"y", std::move(my)},
                    {"theta", std::move(mth)}});
    }
    f["movers"] = std::move(ms);
  }
  // Inside <script>, "</" would end the element: JSON allows "<" escaped as \u003c.
  std::string data;
  for (const char c : f.dump()) data += c == '<' ? std::string("\\u003c") : std::string(1, c);

  const std::string title = opt.title.empty() ? sc.dataset().name + " - " + split_name(split) +
                                                    " task " + std::to_string(task)
                                              : opt.title;
  std::ostringstream o;
  o << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>"
    << xml_escape(title) << "</title>\n<style>\nbody { font-family: sans-serif; margin: 8px; }\n"
    << "#controls { display: flex; gap: 12px; align-items: center; margin: 4px 0 8px; }\n"
    << "#step { width: 420px; }\n#panel { font-family: monospace; white-space: pre; }\n"
    << "</style>\n</head>\n<body>\n<div id=\"controls\"><button id=\"play\">play</button>"
    << "<input id=\"step\" type=\"range\" min=\"0\" max=\"0\" value=\"0\">"
    << "<span id=\"panel\"></span></div>\n"
    << svg << "<script id=\"frames\" type=\"application/json\">" << data << "</script>\n"
    << "<script>" << kPlayerScript << "</script>\n</body>\n</html>\n";
  return o.str();
}

}  // namespace navenv
