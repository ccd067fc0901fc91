// Tests of env/src/render.cpp: the SVG holds the expected elements with the right geometry.
#include <catch2/catch.hpp>

#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "navenv/env/render.hpp"
#include "navenv/env/scenario.hpp"
#include "special_files.hpp"

using namespace navenv;

namespace {

// One obstacle 8.75 m ahead of the start's body centre (x 11.25 -> face at x 20), one behind
// at an angle, and a bounded second map.
const char* kScene = R"({
  "format": "navenv-dataset", "format_version": 1, "name": "render-scene", "version": 1,
  "maps": [
    {"obstacles": [
      {"cx": 22, "cy": 10, "theta": 0, "half_length": 2, "half_width": 3},
      {"cx": 4, "cy": 16, "theta": 0.5, "half_length": 1.5, "half_width": 1}]},
    {"obstacles": [{"cx": 10, "cy": 10, "theta": 0, "half_length": 1, "half_width": 1}],
     "bounds": {"xmin": 0, "ymin": 0, "xmax": 30, "ymax": 20}}],
  "splits": {
    "train": [
      {"map": 0, "start": {"x": 10, "y": 10, "theta": 0, "v": 0, "gamma": 0},
       "goal": {"x": 15, "y": 2, "theta": -1.5707963267948966, "v": 0, "gamma": 0}}],
    "val": [
      {"map": 1, "start": {"x": 3, "y": 3, "theta": 0, "v": 0, "gamma": 0},
       "goal": {"x": 25, "y": 15, "theta": 0, "v": 0, "gamma": 0}}]}
})";

Scenario make_scenario() {
  return Scenario(dataset_from_json(nlohmann::json::parse(kScene), "render-scene"), EnvConfig{});
}

std::size_t count(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t pos = s.find(what); pos != std::string::npos; pos = s.find(what, pos + 1)) ++n;
  return n;
}

// The text of the first element group with the given id, up to its closing tag.
std::string group(const std::string& svg, const std::string& id) {
  const std::size_t start = svg.find("<g id=\"" + id + "\"");
  REQUIRE(start != std::string::npos);
  int depth = 0;
  for (std::size_t pos = start;;) {
    const std::size_t open = svg.find("<g", pos + 1), close = svg.find("</g>", pos + 1);
    REQUIRE(close != std::string::npos);
    if (open != std::string::npos && open < close) {
      ++depth;
      pos = open;
    } else {
      if (depth == 0) return svg.substr(start, close + 4 - start);
      --depth;
      pos = close;
    }
  }
}

std::string straight_run(double x0, int steps) {
  std::string s;
  for (int k = 0; k < steps; ++k)
    s += "{\"step\":" + std::to_string(k) + ",\"x\":" + std::to_string(x0 + 0.2 * k) +
         ",\"y\":10,\"theta\":0,\"v\":2,\"gamma\":0,\"reward\":-1}\n";
  return s;
}

}  // namespace

TEST_CASE("a task without trajectory: obstacles, margins, cars, lidar, legend, scale bar") {
  const Scenario sc = make_scenario();
  const std::string svg = render_task_svg(sc, Split::train, 0, {});
  CHECK(svg.rfind("<?xml", 0) == 0);
  CHECK(svg.find("<svg xmlns=\"http://www.w3.org/2000/svg\"") != std::string::npos);
  CHECK(svg.size() > 100);
  CHECK(svg.substr(svg.size() - 7) == "</svg>\n");
  CHECK(count(svg, "<g") == count(svg, "</g>"));

  const std::string obstacles = group(svg, "obstacles");
  CHECK(count(obstacles, "class=\"obstacle\"") == 2);
  CHECK(count(obstacles, "rotate(") == 1);  // only the tilted one
  // The axis-aligned block: 4 x 6 m at 16 px/m.
  CHECK(obstacles.find("width=\"64.00\" height=\"96.00\"") != std::string::npos);

  const std::string margins = group(svg, "safety-margin");
  CHECK(count(margins, "class=\"margin\"") == 2);
  CHECK(margins.find("stroke-dasharray") != std::string::npos);
  // 0.5 m rounded offset: (4 + 1) x (6 + 1) m with 0.5 m (8 px) corners.
  CHECK(margins.find("width=\"80.00\" height=\"112.00\" rx=\"8.00\" ry=\"8.00\"") !=
        std::string::npos);

  CHECK(count(group(svg, "start"), "class=\"car start-car\"") == 1);
  const std::string goal = group(svg, "goal");
  CHECK(count(goal, "class=\"car goal-car\"") == 1);
  CHECK(goal.find("class=\"goal-tolerance\"") != std::string::npos);
  CHECK(goal.find("r=\"24.00\"") != std::string::npos);  // 1.5 m tolerance
  // A car is 3.8 x 2 m.
  CHECK(group(svg, "start").find("width=\"60.80\" height=\"32.00\"") != std::string::npos);

  const std::string lidar = group(svg, "lidar-0");
  CHECK(count(lidar, "class=\"ray\"") == 39);
  // Ray 0 from the body centre (11.25, 10) hits the block face at x = 20.
  CHECK(lidar.find("class=\"ray\" data-range=\"8.75\"") != std::string::npos);
  CHECK(count(lidar, "data-range=\"10.00\"") > 0);  // rays that hit nothing end at range_max
  CHECK(count(lidar, "class=\"hit\"") == 39 - count(lidar, "data-range=\"10.00\""));

  const std::string legend = group(svg, "legend");
  for (const char* entry :
       {"obstacle", "safety margin 0.5 m", "start", "goal (tolerance 1.5 m)", "39 lidar rays"})
    CHECK(legend.find(entry) != std::string::npos);
  const std::string bar = group(svg, "scale-bar");
  CHECK(bar.find("data-metres=\"5\"") != std::string::npos);
  CHECK(bar.find(">5 m</text>") != std::string::npos);
  CHECK(svg.find("render-scene - train task 0 (map 0)") != std::string::npos);
  CHECK(svg.find("id=\"bounds\"") == std::string::npos);
}

TEST_CASE("bounds are drawn when the map has them") {
  const Scenario sc = make_scenario();
  const std::string svg = render_task_svg(sc, Split::val, 0, {});
  CHECK(svg.find("id=\"bounds\"") != std::string::npos);
  CHECK(svg.find("width=\"480.00\" height=\"320.00\" fill=\"none\"") != std::string::npos);
}

TEST_CASE("two trajectories: own colours, labels, cars every few steps, lidar of last poses") {
  const Scenario sc = make_scenario();
  Trajectory a = parse_trajectory_jsonl(straight_run(10, 25), "a.jsonl", "PPO");
  Trajectory b = parse_trajectory_jsonl(straight_run(10, 12), "b.jsonl", "LPPO <safe> & sound");
  REQUIRE(a.states.size() == 25);
  CHECK(a.outcome.empty());
  b = parse_trajectory_jsonl(
      straight_run(10, 11) +
          "{\"step\":11,\"x\":12.2,\"y\":10,\"theta\":0,\"outcome\":\"timeout\"}\n",
      "b.jsonl", "LPPO <safe> & sound");
  CHECK(b.outcome == "timeout");
  CHECK(a.states[24].x == Approx(14.8));
  CHECK(a.states[3].v == 2);
  RenderOptions opt;
  opt.car_every = 10;
  const std::string svg = render_task_svg(sc, Split::train, 0, {a, b}, opt);

  const std::string t0 = group(svg, "trajectory-0"), t1 = group(svg, "trajectory-1");
  CHECK(count(t0, "class=\"car traj-car") == 3 + 1);  // steps 0, 10, 20 and the last
  CHECK(count(t0, "traj-car last") == 1);
  CHECK(count(t1, "class=\"car traj-car") == 2 + 1);
  CHECK(count(t0, "<polyline class=\"path\"") == 1);
  CHECK(count(t0, "class=\"heading\"") == 4);
  CHECK(count(t0, "stroke=\"#1f77b4\"") > 0);
  CHECK(count(t1, "stroke=\"#d62728\"") > 0);
  CHECK(count(t0, "stroke=\"#d62728\"") == 0);
  // 25 points in the path polyline.
  const std::size_t p = t0.find("points=\"", t0.find("class=\"path\""));
  REQUIRE(p != std::string::npos);
  const std::string points = t0.substr(p + 8, t0.find('"', p + 8) - p - 8);
  CHECK(count(points, ",") == 25);

  // The last pose of PPO is at x = 14.8: ray 0 from body centre 16.05 reaches x = 20.
  const std::string l0 = group(svg, "lidar-0");
  CHECK(l0.find("class=\"ray\" data-range=\"3.95\"") != std::string::npos);
  CHECK(count(group(svg, "lidar-1"), "class=\"ray\"") == 39);

  const std::string legend = group(svg, "legend");
  CHECK(legend.find("PPO (25 poses)") != std::string::npos);
  CHECK(legend.find("LPPO &lt;safe&gt; &amp; sound (timeout, 12 poses)") != std::string::npos);
  CHECK(svg.find("<safe>") == std::string::npos);

  SECTION("no lidar when asked") {
    opt.lidar = false;
    const std::string no_rays = render_task_svg(sc, Split::train, 0, {a}, opt);
    CHECK(no_rays.find("class=\"ray\"") == std::string::npos);
    CHECK(no_rays.find("lidar rays") == std::string::npos);  // nor its legend entry
  }
}

TEST_CASE("rendering is deterministic") {
  const Scenario sc = make_scenario();
  const Trajectory a = parse_trajectory_jsonl(straight_run(10, 30), "a", "x");
  CHECK(render_task_svg(sc, Split::train, 0, {a}) == render_task_svg(sc, Split::train, 0, {a}));
}

TEST_CASE("bad render input gives clear errors") {
  const Scenario sc = make_scenario();
  CHECK_THROWS_WITH(
      render_task_svg(sc, Split::train, 1, {}),
      Catch::Contains("task 1 out of range: split train of dataset render-scene has 1 tasks"));
  CHECK_THROWS_AS(render_task_svg(sc, Split::val, -1, {}), std::out_of_range);
  CHECK_THROWS_AS(render_task_svg(sc, Split::train, 0, {Trajectory{"empty", {}, "", {}}}),
                  std::invalid_argument);

  CHECK_THROWS_WITH(
      parse_trajectory_jsonl("{\"x\":1,\"y\":2,\"theta\":0}\n{\"x\":1,\"theta\":0}\n", "run.jsonl"),
      Catch::Contains("run.jsonl: line 2: missing field 'y'"));
  CHECK_THROWS_WITH(parse_trajectory_jsonl("\n{\"x\":1,\"y\":2,\"theta\":0}\n{oops\n", "run.jsonl"),
                    Catch::Contains("run.jsonl: line 3: invalid JSON"));
  CHECK_THROWS_WITH(parse_trajectory_jsonl("{\"x\":\"1\",\"y\":2,\"theta\":0}\n", "run.jsonl"),
                    Catch::Contains("run.jsonl: line 1: field 'x' is not a number"));
  CHECK_THROWS_WITH(parse_trajectory_jsonl("[1,2]\n", "run.jsonl"),
                    Catch::Contains("run.jsonl: line 1: expected a JSON object"));
  CHECK_THROWS_WITH(parse_trajectory_jsonl("\n\n", "run.jsonl"),
                    Catch::Contains("run.jsonl: no trajectory lines"));
  CHECK_THROWS_WITH(load_trajectory_jsonl("/nonexistent/run.jsonl"),
                    Catch::Contains("/nonexistent/run.jsonl: cannot open trajectory"));
}

TEST_CASE("the HTML animation: one frame per state, rays cast from the scenario, costs summed") {
  const Scenario sc = make_scenario();
  std::string lines;
  for (int k = 0; k < 5; ++k)
    lines += "{\"step\":" + std::to_string(k) + ",\"x\":" + std::to_string(10 + 0.5 * k) +
             ",\"y\":10,\"theta\":0,\"v\":2,\"gamma\":0,\"cost\":" + std::to_string(0.25 * k) +
             (k == 4 ? ",\"outcome\":\"timeout\"}\n" : "}\n");
  const Trajectory t = parse_trajectory_jsonl(lines, "run.jsonl", "</script>");
  REQUIRE(t.cost == std::vector<double>{0, 0.25, 0.5, 0.75, 1.0});
  const std::string page = render_task_html(sc, Split::train, 0, t);
  CHECK_THAT(page, Catch::StartsWith("<!DOCTYPE html>") && Catch::EndsWith("</html>\n"));
  // Self-contained: no URL is fetched.
  CHECK(page.find("src=") == std::string::npos);
  CHECK(page.find("href=") == std::string::npos);
  // The label is escaped in the SVG; in the frames JSON "<" never appears.
  CHECK(count(page, "</script>") == 2);
  CHECK(count(group(page, "anim-lidar"), "<line") ==
        static_cast<std::size_t>(sc.config().lidar.n_rays));
  CHECK(page.find("id=\"anim-car\"") != std::string::npos);
  CHECK(page.find("class=\"car traj-car") == std::string::npos);  // no static cars along the path

  const std::size_t start = page.find("<script id=\"frames\" type=\"application/json\">");
  REQUIRE(start != std::string::npos);
  const std::size_t from = page.find('>', start) + 1;
  const auto f = nlohmann::json::parse(page.substr(from, page.find("</script>", from) - from));
  REQUIRE(f.at("x").size() == 5);
  CHECK(f.at("rays").at(0).size() == static_cast<std::size_t>(2 * sc.config().lidar.n_rays));
  CHECK(f.at("sum_cost").at(4).get<double>() == Approx(2.5));
  CHECK(f.at("outcome") == "timeout");
  // Step 0: body centre 1.25 m ahead of (10, 10); the obstacle's face at x 20 is 8.75 m away, so
  // the forward ray (ray 0) ends at x 20 and the clearance is 8.75 m less half the car's length.
  const double scale = f.at("x").at(1).get<double>() - f.at("x").at(0).get<double>();
  CHECK(scale == Approx(0.5 * 16).margin(0.02));
  CHECK(f.at("rays").at(0).at(0).get<double>() - f.at("x").at(0).get<double>() ==
        Approx(8.75 * 16).margin(0.02));

  // Without costs in every line the panel shows none; speeds must be positive.
  const Trajectory no_cost = parse_trajectory_jsonl(straight_run(10, 3), "b", "b");
  CHECK(no_cost.cost.empty());
  CHECK(render_task_html(sc, Split::train, 0, no_cost).find("\"cost\":[null,null,null]") !=
        std::string::npos);
  CHECK_THROWS_AS(render_task_html(sc, Split::train, 0, t, {}, AnimationOptions{0}),
                  std::invalid_argument);
  CHECK_THROWS_AS(render_task_html(sc, Split::train, 3, t), std::out_of_range);
}

TEST_CASE(
    "load_trajectory_jsonl refuses a FIFO or a device at once; a line nests at most 64 deep") {
  const test::Fifo fifo("run.jsonl");
  const test::Outcome o = test::call_with_fifo(fifo, [&] { load_trajectory_jsonl(fifo.str()); });
  CHECK(o.returned);
  CHECK(o.error == fifo.str() + ": is a FIFO, not a trajectory");
  CHECK_THROWS_WITH(load_trajectory_jsonl("/dev/zero"),
                    "/dev/zero: is a character device, not a trajectory");
  CHECK_THROWS_WITH(
      parse_trajectory_jsonl(std::string(100000, '['), "run.jsonl"),
      Catch::Contains("run.jsonl: line 1: ") && Catch::Contains(": nesting deeper than 64"));
}

TEST_CASE(
    "control characters and bytes that are not UTF-8 in a label cannot make the SVG ill-formed") {
  const Scenario sc = make_scenario();
  // Before, navenv-render --label $'a\x01b' wrote the byte 0x01 into the SVG: ill-formed XML.
  const std::string label =
      std::string("a\x01") + "b\x1b[0m \xff\xc3\xa9 <&> \xed\xa0\x80 \xf4\x90\x80\x80";
  const Trajectory t = parse_trajectory_jsonl(straight_run(10, 5), "a.jsonl", label);
  const std::string svg = render_task_svg(sc, Split::train, 0, {t});
  const std::string fffd = "\xEF\xBF\xBD";
  // 0x01 and ESC, a stray 0xff, a surrogate (ED A0 80) and a code point past U+10FFFF become
  // U+FFFD; e-acute (C3 A9) stays; markup is escaped.
  CHECK(svg.find("a" + fffd + "b" + fffd + "[0m " + fffd + "\xc3\xa9 &lt;&amp;&gt; ") !=
        std::string::npos);
  int bad = 0;
  for (const unsigned char c : svg)
    bad += (c < 0x20 && c != '\n' && c != '\t' && c != '\r') || c == 0xff;
  CHECK(bad == 0);
  CHECK(svg.find("\xed\xa0\x80") == std::string::npos);
  CHECK(svg.find("\xf4\x90\x80\x80") == std::string::npos);
}

namespace {

// The first map of kScene with a task whose two movers are a shuttle 8.75 m ahead of the
// start's body centre, crossing the car's line (y 10) at step 24, and a car driving away to
// x -21 in 24 steps.
const char* kDynamicScene = R"({
  "format": "navenv-dataset", "format_version": 2, "name": "render-moving", "version": 1,
  "maps": [
    {"obstacles": [
      {"cx": 22, "cy": 10, "theta": 0, "half_length": 2, "half_width": 3},
      {"cx": 4, "cy": 16, "theta": 0.5, "half_length": 1.5, "half_width": 1}]}],
  "splits": {
    "train": [
      {"map": 0, "start": {"x": 10, "y": 10, "theta": 0, "v": 0, "gamma": 0},
       "goal": {"x": 15, "y": 2, "theta": -1.5707963267948966, "v": 0, "gamma": 0},
       "moving": [
         {"motion": "shuttle", "x": 19, "y": 7.6, "v": 1, "to": [19, 20],
          "half_length": 0.5, "half_width": 0.5},
         {"motion": "constant", "x": 3, "y": 19.5, "theta": 3.141592653589793, "v": 10,
          "steer": 0, "wheelbase": 2.5, "half_length": 2, "half_width": 0.9}]}],
    "val": []}
})";

Scenario make_dynamic_scenario() {
  return Scenario(dataset_from_json(nlohmann::json::parse(kDynamicScene), "render-moving"),
                  EnvConfig{});
}

// The points of the first polyline with class `cls` in `text`, as (x, y) pixels.
std::vector<std::pair<double, double>> polyline(const std::string& text, const std::string& cls) {
  const std::size_t at = text.find("<polyline class=\"" + cls + "\"");
  REQUIRE(at != std::string::npos);
  const std::size_t p = text.find("points=\"", at) + 8;
  std::istringstream in(text.substr(p, text.find('"', p) - p));
  std::vector<std::pair<double, double>> out;
  for (std::string xy; in >> xy;) {
    const std::size_t comma = xy.find(',');
    out.emplace_back(std::stod(xy.substr(0, comma)), std::stod(xy.substr(comma + 1)));
  }
  return out;
}

double svg_width(const std::string& svg) {
  const std::size_t p = svg.find("width=\"", svg.find("<svg")) + 7;
  return std::stod(svg.substr(p, svg.find('"', p) - p));
}

}  // namespace

TEST_CASE("moving obstacles: paths, boxes every few steps, legend, lidar sees them, extent kept") {
  const Scenario sc = make_dynamic_scenario();
  const Trajectory a = parse_trajectory_jsonl(straight_run(10, 25), "a.jsonl", "PPO");
  RenderOptions opt;
  opt.car_every = 10;
  const std::string svg = render_task_svg(sc, Split::train, 0, {a}, opt);
  CHECK(count(svg, "<g") == count(svg, "</g>"));

  // The shuttle's centre path over steps 0..24 (the trajectory's last step), at 16 px/m, from
  // (19, 7.6) up to (19, 10), against the car's path starting at (10, 10).
  const std::string m0 = group(svg, "mover-0");
  CHECK(m0.find("class=\"mover\" data-index=\"0\" data-motion=\"shuttle\" data-steps=\"24\"") !=
        std::string::npos);
  const auto path = polyline(m0, "mover-path");
  const auto car_path = polyline(group(svg, "trajectory-0"), "path");
  REQUIRE(path.size() == 25);
  CHECK(path.front().first - car_path.front().first == Approx(9 * 16).margin(0.011));
  CHECK(path.front().second - car_path.front().second == Approx(2.4 * 16).margin(0.011));
  CHECK(path.back().first - car_path.front().first == Approx(9 * 16).margin(0.011));
  CHECK(path.back().second - car_path.front().second == Approx(0).margin(0.011));
  CHECK(m0.find("stroke-dasharray") != std::string::npos);
  // Boxes at steps 0, 10, 20 and 24: the first and last solid.
  CHECK(count(m0, "class=\"mover-box") == 4);
  CHECK(count(m0, "class=\"mover-box first\" data-step=\"0\"") == 1);
  CHECK(count(m0, "class=\"mover-box last\" data-step=\"24\"") == 1);
  CHECK(count(m0, "stroke=\"#1f77b4\"") == 0);  // not in a trajectory's colour
  CHECK(group(svg, "legend").find("moving obstacle") != std::string::npos);

  // At step 24 the shuttle's box (x 18.5..19.5) covers y 10: ray 0 from the body centre 16.05
  // stops at 18.5 instead of at the block's face at x 20.
  CHECK(group(svg, "lidar-0").find("class=\"ray\" data-range=\"2.45\"") != std::string::npos);

  // The second mover drives to x -21, far off the map: the picture widens by at most
  // kMoverReach (3 m, 48 px) on its side.
  const Scenario static_sc = make_scenario();
  const std::string static_svg = render_task_svg(static_sc, Split::train, 0, {a}, opt);
  CHECK(svg_width(svg) > svg_width(static_svg));
  CHECK(svg_width(svg) <= svg_width(static_svg) + 3 * 16 + 0.01);
  CHECK(polyline(group(svg, "mover-1"), "mover-path").back().first < 0);  // drawn off the plot

  SECTION("without trajectory, the movers are drawn over max_episode_steps; rays at step 0") {
    const std::string none = render_task_svg(sc, Split::train, 0, {});
    CHECK(polyline(group(none, "mover-0"), "mover-path").size() ==
          static_cast<std::size_t>(sc.config().episode.max_episode_steps) + 1);
    // The shuttle at (19, 7.6) is below ray 0: it reaches the block face at x 20.
    CHECK(group(none, "lidar-0").find("class=\"ray\" data-range=\"8.75\"") != std::string::npos);
  }
}

TEST_CASE("a static task's SVG and page have no mover elements") {
  const Scenario sc = make_scenario();
  const Trajectory a = parse_trajectory_jsonl(straight_run(10, 5), "a.jsonl", "PPO");
  const std::string svg = render_task_svg(sc, Split::train, 0, {a});
  CHECK(svg.find("mover") == std::string::npos);
  CHECK(svg.find("id=\"moving\"") == std::string::npos);
  CHECK(svg.find("moving obstacle") == std::string::npos);
  const std::string page = render_task_html(sc, Split::train, 0, a);
  CHECK(page.find("id=\"anim-movers\"") == std::string::npos);
  CHECK(page.find("\"movers\"") == std::string::npos);
}

TEST_CASE("the HTML animation moves the movers and casts each step's rays with them") {
  const Scenario sc = make_dynamic_scenario();
  const Trajectory t = parse_trajectory_jsonl(straight_run(10, 25), "run.jsonl", "PPO");
  const std::string page = render_task_html(sc, Split::train, 0, t);
  CHECK(page.find("<rect id=\"anim-mover-0\" class=\"mover\" data-index=\"0\"") !=
        std::string::npos);
  CHECK(page.find("<rect id=\"anim-mover-1\" class=\"mover\" data-index=\"1\"") !=
        std::string::npos);
  CHECK(page.find("class=\"mover-box") == std::string::npos);  // the page moves its own boxes
  CHECK(count(page, "class=\"mover-path\"") == 2);

  const std::size_t start = page.find("<script id=\"frames\" type=\"application/json\">");
  REQUIRE(start != std::string::npos);
  const std::size_t from = page.find('>', start) + 1;
  const auto f = nlohmann::json::parse(page.substr(from, page.find("</script>", from) - from));
  REQUIRE(f.at("movers").size() == 2);
  const auto& m = f.at("movers").at(0);
  REQUIRE(m.at("y").size() == 25);
  const auto expected = mover_trajectory(sc.dataset().train[0].moving[0], 24, 0.1);
  for (const int k : {0, 7, 24}) {
    CHECK(m.at("x").at(k).get<double>() == Approx(expected[static_cast<std::size_t>(k)].x));
    CHECK(m.at("y").at(k).get<double>() == Approx(expected[static_cast<std::size_t>(k)].y));
  }
  CHECK(m.at("y").at(24).get<double>() == Approx(10.0));
  CHECK(m.at("py").at(0).get<double>() - m.at("py").at(24).get<double>() ==
        Approx(2.4 * 16).margin(0.02));
  CHECK(m.at("deg").at(0).get<double>() == Approx(-90));
  // Step 24: ray 0 ends at the shuttle's face (2.45 m from the body centre); step 0: at the block.
  CHECK(f.at("rays").at(24).at(0).get<double>() - f.at("x").at(24).get<double>() ==
        Approx(2.45 * 16).margin(0.02));
  CHECK(f.at("rays").at(0).at(0).get<double>() - f.at("x").at(0).get<double>() ==
        Approx(8.75 * 16).margin(0.02));
}
