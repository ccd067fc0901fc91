// Tests of env/src/polamp_import.cpp on small folders written by the tests and, where
// ../shared/polamp is present (test cases tagged [ref]), on the reference data read in place.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "navenv/env/polamp_import.hpp"
#include "navenv/env/scenario.hpp"
#include "reference_data.hpp"
#include "special_files.hpp"

using namespace navenv;
using navenv::test::have_polamp_ref;
namespace fs = std::filesystem;

namespace {

const std::string& kShared = navenv::test::kPolampRef;

// The task lines of a POLAMP file parsed independently of the importer (istream >> double).
std::vector<std::vector<double>> read_rows(const fs::path& file) {
  std::ifstream in(file);
  REQUIRE(in.good());
  std::string line;
  std::getline(in, line);
  const int count = std::stoi(line);
  std::vector<std::vector<double>> rows;
  for (int i = 0; i < count; ++i) {
    REQUIRE(std::getline(in, line));
    std::istringstream ls(line);
    std::vector<double> row;
    for (double v; ls >> v;) row.push_back(v);
    rows.push_back(row);
  }
  return rows;
}

constexpr double kL = 2.5;  // default wheelbase

// A task imported from `row`: the file's (x, y) is the front axle, moved back by L along the
// heading (spec v1.1 section 11); the other numbers are kept.
void check_task(const Task& t, const std::vector<double>& row, int map) {
  REQUIRE(row.size() == 10);
  CHECK(t.map == map);
  CHECK(t.start.x == Approx(row[0] - kL * std::cos(row[2])).margin(1e-12));
  CHECK(t.start.y == Approx(row[1] - kL * std::sin(row[2])).margin(1e-12));
  CHECK(t.start.theta == row[2]);
  CHECK(t.start.v == row[3]);
  CHECK(t.start.gamma == row[4]);
  CHECK(t.goal.x == Approx(row[5] - kL * std::cos(row[7])).margin(1e-12));
  CHECK(t.goal.y == Approx(row[6] - kL * std::sin(row[7])).margin(1e-12));
  CHECK(t.goal.theta == row[7]);
  CHECK(t.goal.v == row[8]);
  CHECK(t.goal.gamma == row[9]);
}

// The task of `row` as v1 read it: the file's (x, y) taken as the rear axle.
Task as_rear_axle(const std::vector<double>& row, int map) {
  Task t;
  t.map = map;
  t.start = CarState{row[0], row[1], row[2], row[3], row[4]};
  t.goal = CarState{row[5], row[6], row[7], row[8], row[9]};
  return t;
}

// A fresh temporary folder, removed at the end of the test.
struct TempDir {
  fs::path path;
  TempDir() {
    static int counter = 0;
    path = fs::temp_directory_path() /
           ("navenv-polamp-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  void write(const std::string& name, const std::string& text) const {
    std::ofstream(path / name, std::ios::binary) << text;
  }
};

// Copies the reference folder `src` into `dst` (files only; the test then edits the copy).
void copy_folder(const fs::path& src, const fs::path& dst) {
  for (const auto& e : fs::directory_iterator(src))
    if (e.path().extension() == ".txt")
      fs::copy_file(e.path(), dst / e.path().filename(), fs::copy_options::overwrite_existing);
  // The reference files are read-only; the copies must be writable.
  for (const auto& e : fs::directory_iterator(dst))
    fs::permissions(e.path(), fs::perms::owner_read | fs::perms::owner_write);
}

std::vector<std::string> read_lines(const fs::path& file) {
  std::ifstream in(file);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}

void write_lines(const fs::path& file, const std::vector<std::string>& lines) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  for (const auto& l : lines) out << l << "\n";
}

const char* kObstacles = "1\n20\t5\t0\t5\t20\t\n";
const char* kTwoTasks =
    "2\n4\t33\t0\t0\t0\t30\t33\t0\t0\t0\t\n"
    "36\t30\t3.14\t0\t0.1\t5\t20\t1.5\t2.5\t0\t\n";

}  // namespace

TEST_CASE("the files' front-axle poses become rear-axle states, figures checked by hand") {
  TempDir tmp;
  // One small block far from the cars.
  tmp.write("obstacle_map0.txt", "1\n60\t60\t0\t1\t1\t\n");
  // Headings 0, atan2(3, 4) (cos 0.8, sin 0.6), pi and -pi/2; v and steering must not change.
  tmp.write("train_map0.txt",
            "2\n10\t20\t0\t0\t0.1\t20\t10\t0.6435011087932844\t1.5\t0\t\n"
            "20\t5\t3.141592653589793\t0\t-0.05\t5\t30\t-1.5707963267948966\t0\t0\t\n");
  tmp.write("val_map0.txt", "1\n30\t30\t0.6435011087932844\t0\t0\t40\t30\t0\t0\t0\t\n");
  const PolampImport imp = import_polamp(tmp.path.string(), "hand");
  CHECK(imp.report.dropped.empty());
  REQUIRE(imp.dataset.train.size() == 2);
  REQUIRE(imp.dataset.val.size() == 1);
  const auto pose = [](const CarState& c, double x, double y, double theta) {
    CHECK(c.x == Approx(x).margin(1e-12));
    CHECK(c.y == Approx(y).margin(1e-12));
    CHECK(c.theta == theta);
  };
  const Task& a = imp.dataset.train[0];
  pose(a.start, 7.5, 20, 0);  // 2.5 m behind along +x
  CHECK(a.start.v == 0);
  CHECK(a.start.gamma == 0.1);
  pose(a.goal, 18, 8.5, 0.6435011087932844);  // (20 - 2.5 * 0.8, 10 - 2.5 * 0.6)
  CHECK(a.goal.v == 1.5);
  const Task& b = imp.dataset.train[1];
  pose(b.start, 22.5, 5, 3.141592653589793);  // facing -x: the rear axle is at larger x
  CHECK(b.start.gamma == -0.05);
  pose(b.goal, 5, 32.5, -1.5707963267948966);  // facing -y
  pose(imp.dataset.val[0].start, 28, 28.5, 0.6435011087932844);
  pose(imp.dataset.val[0].goal, 37.5, 30, 0);

  // The body centre then sits L/2 = 1.25 m behind the file's point, where the reference env's
  // shift_state puts it.
  const VehicleConfig vc;
  const double c = a.goal.x + vc.centre_offset() * std::cos(a.goal.theta);
  CHECK(c == Approx(20 - 1.25 * 0.8).margin(1e-12));
  CHECK(vc.centre_offset() == Approx(kL / 2));
  // polamp_to_rear_axle is the same conversion, with the vehicle's wheelbase.
  VehicleConfig longer;
  longer.wheelbase = 3;
  const CarState r = polamp_to_rear_axle(CarState{10, 20, 0, 1, 0.2}, longer);
  CHECK(r.x == 7);
  CHECK(r.y == 20);
  CHECK(r.v == 1);
  CHECK(r.gamma == 0.2);
}

TEST_CASE("collision checks of starts and goals use the converted poses") {
  TempDir tmp;
  // Block x in [2, 4], y in [-1, 1]. A car whose file point is x = 6 heading +x: read as the
  // rear axle its body spans x in [5.35, 9.15] (clear); from the front axle, [2.85, 6.65] (hit).
  tmp.write("obstacle_map0.txt", "1\n3\t0\t0\t1\t1\t\n");
  tmp.write("train_map0.txt",
            "3\n6\t0\t0\t0\t0\t20\t20\t0\t0\t0\t\n"   // start hits
            "20\t20\t0\t0\t0\t6\t0\t0\t0\t0\t\n"      // goal hits
            "20\t10\t0\t0\t0\t30\t10\t0\t0\t0\t\n");  // clear
  const PolampImport imp = import_polamp(tmp.path.string(), "hits");
  REQUIRE(imp.report.dropped.size() == 2);
  const DroppedTask& s = imp.report.dropped[0];
  CHECK(s.line == 2);
  CHECK(s.start_collides);
  CHECK_FALSE(s.goal_collides);
  CHECK(s.task.start.x == 6);  // the report keeps the file's numbers
  CHECK(describe_dropped(s) ==
        "train_map0.txt:2: train task dropped, start (6, 0, 0) in collision");
  const DroppedTask& g = imp.report.dropped[1];
  CHECK(g.line == 3);
  CHECK_FALSE(g.start_collides);
  CHECK(g.goal_collides);
  CHECK(describe_dropped(g) == "train_map0.txt:3: train task dropped, goal (6, 0, 0) in collision");
  REQUIRE(imp.dataset.train.size() == 1);
  CHECK(imp.dataset.train[0].start.x == 17.5);
  CHECK(imp.dataset.provenance.find("train_map0.txt:2; train_map0.txt:3") != std::string::npos);

  // The same poses read as rear axles would have been clear: the conversion is what hits.
  const VehicleConfig vc;
  const Map& m = imp.dataset.maps[0];
  CHECK_FALSE(car_collides(vc, m, CarState{6, 0, 0, 0, 0}));
  CHECK(car_collides(vc, m, polamp_to_rear_axle(CarState{6, 0, 0, 0, 0})));

  DroppedTask both = s;
  both.goal_collides = true;
  CHECK(describe_dropped(both) ==
        "train_map0.txt:2: train task dropped, start (6, 0, 0) and goal (20, 20, 0) in collision");
}

TEST_CASE("import of the reference safety folder: one map, 70 tasks in file order", "[ref]") {
  if (!have_polamp_ref()) return;
  const PolampImport imp = import_polamp(kShared + "/safety");
  const Dataset& d = imp.dataset;
  CHECK(d.name == "safety");
  CHECK(imp.report.maps == 1);
  CHECK(imp.report.train_read == 70);
  CHECK(imp.report.val_read == 0);
  CHECK(imp.report.dropped.empty());
  CHECK(imp.report.files == std::vector<std::string>{"obstacle_map0.txt", "train_map0.txt"});
  REQUIRE(d.maps.size() == 1);
  REQUIRE(d.maps[0].obstacles.size() == 4);
  // The file's column order is cx cy theta half_width half_length.
  for (const Rect& r : d.maps[0].obstacles) {
    CHECK(r.half_length == 7);
    CHECK(r.half_width == 5);
    CHECK(r.theta == 0);
  }
  CHECK_FALSE(d.maps[0].bounds.has_value());
  REQUIRE(d.train.size() == 70);
  CHECK(d.val.empty());
  const auto rows = read_rows(kShared + "/safety/train_map0.txt");
  for (std::size_t i = 0; i < rows.size(); ++i) {
    INFO("task " << i);
    check_task(d.train[i], rows[i], 0);
  }
  CHECK(d.provenance.find("import-polamp") != std::string::npos);
}

TEST_CASE("import of the reference maps folder: 12 maps, 1200 lines, task N is line N", "[ref]") {
  if (!have_polamp_ref()) return;
  const PolampImport imp = import_polamp(kShared + "/maps", "polamp-ref");
  const Dataset& d = imp.dataset;
  CHECK(d.name == "polamp-ref");
  REQUIRE(d.maps.size() == 12);
  CHECK(imp.report.train_read == 1200);
  // From the front axle every start and goal is clear; nothing is dropped.
  CHECK(imp.report.dropped.empty());
  REQUIRE(d.train.size() == 1200);
  CHECK(d.provenance.find("0 dropped") != std::string::npos);

  const VehicleConfig vc;
  int rear_start_hits = 0, rear_goal_hits = 0;
  std::size_t next = 0;
  for (int m = 0; m < 12; ++m) {
    const std::string file = "train_map" + std::to_string(m) + ".txt";
    const auto rows = read_rows(kShared + "/maps/" + file);
    CHECK(rows.size() == 100);
    for (std::size_t i = 0; i < rows.size(); ++i) {
      INFO(file << " line " << i + 2);
      REQUIRE(next < d.train.size());
      check_task(d.train[next++], rows[i], m);
      const Task v1 = as_rear_axle(rows[i], m);
      rear_start_hits += car_collides(vc, d.maps[m], v1.start);
      rear_goal_hits += car_collides(vc, d.maps[m], v1.goal);
    }
  }
  CHECK(next == d.train.size());
  for (const Task& t : d.train) {
    CHECK_FALSE(car_collides(vc, d.maps[t.map], t.start));
    CHECK_FALSE(car_collides(vc, d.maps[t.map], t.goal));
  }
  // Read as the rear axle (spec v1), 2 starts (train_map4 line 22, train_map6 line 99, which v1
  // dropped) and 88 goals overlap an obstacle: the reference files hold the front axle.
  CHECK(rear_start_hits == 2);
  CHECK(rear_goal_hits == 88);
}

TEST_CASE("a start moved into an obstacle is dropped and reported", "[ref]") {
  if (!have_polamp_ref()) return;
  TempDir tmp;
  copy_folder(kShared + "/safety", tmp.path);
  auto lines = read_lines(tmp.path / "train_map0.txt");
  REQUIRE(lines.size() == 71);
  // Task 5 (file line 7): start in the middle of the lower-left block (8, 9).
  lines[6] = "8\t9\t0\t0\t0\t9.2\t0.6\t3.141592653589793\t0\t0\t";
  write_lines(tmp.path / "train_map0.txt", lines);
  // A validation file with one task in collision too.
  tmp.write("val_map0.txt",
            "2\n6\t17\t0\t0\t0\t9\t1\t3.14\t0\t0\t\n28\t25\t0\t0\t0\t9\t1\t3.14\t0\t0\t\n");

  const PolampImport imp = import_polamp(tmp.path.string(), "edited");
  REQUIRE(imp.report.dropped.size() == 2);
  const DroppedTask& a = imp.report.dropped[0];
  CHECK(a.split == Split::train);
  CHECK(a.file == "train_map0.txt");
  CHECK(a.line == 7);
  CHECK(a.task.start.x == 8);
  CHECK(a.task.start.y == 9);
  const DroppedTask& b = imp.report.dropped[1];
  CHECK(b.split == Split::val);
  CHECK(b.file == "val_map0.txt");
  CHECK(b.line == 3);
  CHECK(imp.report.train_read == 70);
  CHECK(imp.report.val_read == 2);
  REQUIRE(imp.dataset.train.size() == 69);
  REQUIRE(imp.dataset.val.size() == 1);
  CHECK(imp.dataset.val[0].start.x == 3.5);  // front axle 6, heading 0
  // The tasks after the dropped one move up by one.
  const auto rows = read_rows(kShared + "/safety/train_map0.txt");
  check_task(imp.dataset.train[4], rows[4], 0);
  check_task(imp.dataset.train[5], rows[6], 0);
  check_task(imp.dataset.train[68], rows[69], 0);
}

TEST_CASE("name defaults to the folder's name, also with a trailing slash", "[ref]") {
  if (!have_polamp_ref()) return;
  CHECK(import_polamp(kShared + "/safety/").dataset.name == "safety");
  CHECK(import_polamp(kShared + "/maps").dataset.name == "maps");
}

TEST_CASE("malformed folders and files give errors naming the file and line") {
  TempDir tmp;
  const std::string dir = tmp.path.string();
  const auto import_error = [&]() -> std::string {
    try {
      import_polamp(dir);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    FAIL("import did not throw");
    return "";
  };

  SECTION("not a directory") {
    CHECK_THROWS_WITH(import_polamp(dir + "/nope"), Catch::Contains("nope: not a directory"));
  }
  SECTION("no POLAMP files") { CHECK_THAT(import_error(), Catch::Contains("no POLAMP files")); }
  SECTION("missing training file") {
    tmp.write("obstacle_map0.txt", kObstacles);
    CHECK_THAT(import_error(), Catch::Contains("train_map0.txt: missing"));
  }
  SECTION("maps not contiguous") {
    tmp.write("obstacle_map0.txt", kObstacles);
    tmp.write("train_map0.txt", kTwoTasks);
    tmp.write("train_map2.txt", kTwoTasks);
    tmp.write("obstacle_map2.txt", kObstacles);
    CHECK_THAT(import_error(), Catch::Contains("obstacle_map1.txt: missing"));
  }
  SECTION("bad count") {
    tmp.write("obstacle_map0.txt", "two\n20\t5\t0\t5\t20\t\n");
    tmp.write("train_map0.txt", kTwoTasks);
    CHECK_THAT(import_error(), Catch::Contains("obstacle_map0.txt: line 1: bad count 'two'"));
  }
  SECTION("count does not match the rows") {
    tmp.write("obstacle_map0.txt", kObstacles);
    tmp.write("train_map0.txt", "3\n4\t33\t0\t0\t0\t30\t33\t0\t0\t0\t\n");
    CHECK_THAT(import_error(),
               Catch::Contains("train_map0.txt: line 1: count says 3 rows but the file has 1"));
  }
  SECTION("non-number") {
    tmp.write("obstacle_map0.txt", kObstacles);
    tmp.write("train_map0.txt",
              "2\n4\t33\t0\t0\t0\t30\t33\t0\t0\t0\t\n36\t30\tx3\t0\t0.1\t5\t20\t1.5\t2.5\t0\t\n");
    CHECK_THAT(import_error(),
               Catch::Contains("train_map0.txt: line 3: column 3: 'x3' is not a number"));
  }
  SECTION("non-finite number") {
    tmp.write("obstacle_map0.txt", "1\n20\t5\tnan\t5\t20\t\n");
    tmp.write("train_map0.txt", kTwoTasks);
    CHECK_THAT(import_error(),
               Catch::Contains("obstacle_map0.txt: line 2: column 3: 'nan' is not finite"));
  }
  SECTION("wrong column count") {
    tmp.write("obstacle_map0.txt", "1\n20\t5\t0\t5\t\n");
    tmp.write("train_map0.txt", kTwoTasks);
    CHECK_THAT(
        import_error(),
        Catch::Contains("obstacle_map0.txt: line 2: expected 5 tab-separated columns, got 4"));
  }
  SECTION("space-separated line") {
    tmp.write("obstacle_map0.txt", kObstacles);
    tmp.write("train_map0.txt", "1\n4 33 0 0 0 30 33 0 0 0\n");
    CHECK_THAT(import_error(),
               Catch::Contains("train_map0.txt: line 2: expected 10 tab-separated columns, got 1"));
  }
  SECTION("non-positive obstacle extent") {
    tmp.write("obstacle_map0.txt", "1\n20\t5\t0\t0\t20\t\n");
    tmp.write("train_map0.txt", kTwoTasks);
    CHECK_THAT(
        import_error(),
        Catch::Contains("obstacle_map0.txt: line 2: column 4 (half_width) must be positive"));
  }
  SECTION("blank line in the middle of a file") {
    tmp.write("obstacle_map0.txt", kObstacles);
    tmp.write("train_map0.txt",
              "2\n4\t33\t0\t0\t0\t30\t33\t0\t0\t0\t\n\n36\t30\t3\t0\t0\t5\t20\t1\t2\t0\t\n");
    CHECK_THAT(import_error(), Catch::Contains("train_map0.txt: line 3: blank line"));
  }
  SECTION("every start in collision leaves no training task") {
    tmp.write("obstacle_map0.txt", kObstacles);
    // Both starts on the obstacle (20, 5) +- (20, 5).
    tmp.write("train_map0.txt",
              "2\n20\t5\t0\t0\t0\t30\t33\t0\t0\t0\t\n"
              "25\t6\t0\t0\t0\t30\t33\t0\t0\t0\t\n");
    CHECK(import_error() == dir +
                                ": no training task left: 2 train task line(s) read, 2 task(s) "
                                "dropped (start or goal in collision); a dataset needs training "
                                "tasks");
  }
  SECTION("zero tasks") {
    tmp.write("obstacle_map0.txt", kObstacles);
    tmp.write("train_map0.txt", "0\n");
    CHECK_THAT(import_error(), Catch::Contains(": no training task left: 0 train task line(s)"));
  }
  SECTION("a start speed outside the vehicle's range") {
    tmp.write("obstacle_map0.txt", kObstacles);
    tmp.write("train_map0.txt",
              "2\n4\t33\t0\t0\t0\t30\t33\t0\t0\t0\t\n"
              "36\t30\t3.14\t99\t0.1\t5\t20\t1.5\t2.5\t0\t\n");
    CHECK(import_error() == (tmp.path / "train_map0.txt").string() +
                                ": line 3: column 4: start speed 99 outside the vehicle's "
                                "range [0, 2.7778]");
  }
  SECTION("a start steering beyond gamma_max") {
    tmp.write("obstacle_map0.txt", kObstacles);
    tmp.write("val_map0.txt", "1\n4\t33\t0\t0\t-3\t30\t33\t0\t0\t0\t\n");
    tmp.write("train_map0.txt", kTwoTasks);
    CHECK_THAT(
        import_error(),
        Catch::Contains("val_map0.txt: line 2: column 5: start steering -3 beyond gamma_max"));
  }
  SECTION("a number beyond the dataset bound") {
    tmp.write("obstacle_map0.txt", kObstacles);
    tmp.write("train_map0.txt", "1\n4\t33\t0\t0\t0\t1e39\t33\t0\t0\t0\t\n");
    CHECK_THAT(import_error(),
               Catch::Contains("train_map0.txt: line 2: column 6: '1e39' is beyond the bound "
                               "|value| <= 1e6"));
  }
  SECTION("well-formed minimal folder with CRLF and trailing blank lines imports") {
    tmp.write("obstacle_map0.txt", "1\r\n20\t5\t0\t5\t20\t\r\n\r\n");
    tmp.write("train_map0.txt", kTwoTasks);
    const PolampImport imp = import_polamp(dir, "tiny");
    REQUIRE(imp.dataset.train.size() == 2);
    CHECK(imp.dataset.train[1].start.theta == 3.14);
    CHECK(imp.dataset.train[1].goal.v == 2.5);
    CHECK(imp.dataset.maps[0].obstacles[0].half_length == 20);
  }
}

TEST_CASE("a POLAMP file that is a FIFO is refused at once, not waited on") {
  const test::Fifo fifo("obstacle_map0.txt");
  std::ofstream(fifo.dir / "train_map0.txt") << "0\n";
  const test::Outcome o = test::call_with_fifo(fifo, [&] { import_polamp(fifo.dir.string()); });
  CHECK(o.returned);
  CHECK(o.error == fifo.str() + ": is a FIFO, not a POLAMP file");
}

// ---- Dynamic task files: dyn_{train,val}_map{i}.txt, 15 columns, one obstacle per row ----

namespace {

// Row 1 of the reference's dyn_train_map0.txt (docs/notes/2026-12-dynamic-obstacles-in-the-
// reference.md, section 3), a row whose start lies on its obstacle, and a plain row.
const char* kDynRows =
    "3\n"
    "4.0\t33.0\t-1.3962634015954636\t0.0\t-0.08726646259971647\t4.0\t14.0\t-1.658062789394613\t"
    "2.5\t0.0\t9.0\t18.75\t2.9670597283903604\t0.2777777777777778\t0.0\t\n"
    "10\t20\t0\t0\t0\t30\t20\t0\t0\t0\t8\t20\t0\t0.5\t0\t\n"
    "10\t5\t0\t0\t0\t30\t5\t0\t0\t0\t20\t10\t-1.5707963267948966\t1\t0.1\t\n";

}  // namespace

TEST_CASE("dynamic rows become tasks with one constant mover, figures checked by hand") {
  TempDir tmp;
  tmp.write("obstacle_map0.txt", "1\n60\t60\t0\t1\t1\t\n");
  tmp.write("dyn_train_map0.txt", kDynRows);
  tmp.write("dyn_val_map0.txt",
            "1\n10\t5\t0\t0\t0\t30\t5\t0\t0\t0\t20\t0\t1.5707963267948966\t0.5\t0\t\n");
  // Static task files in the same folder are not read by the dynamic import.
  tmp.write("train_map0.txt", kTwoTasks);
  const PolampImport imp = import_polamp_dynamic(tmp.path.string(), "dyn");
  const Dataset& d = imp.dataset;
  CHECK(imp.report.train_read == 3);
  CHECK(imp.report.val_read == 1);
  CHECK(imp.report.files ==
        std::vector<std::string>{"obstacle_map0.txt", "dyn_train_map0.txt", "dyn_val_map0.txt"});
  REQUIRE(d.train.size() == 2);
  REQUIRE(d.val.size() == 1);

  // Row 1 by hand: start front axle (4, 33) at -80 deg, goal (4, 14) at -95 deg, moved back by
  // L = 2.5 m; the obstacle's rear axle (9, 18.75) at 170 deg, its box centre L / 2 = 1.25 m
  // ahead: cos 170 = -0.98480775, sin 170 = 0.17364818.
  const Task& t = d.train[0];
  CHECK(t.start.x == Approx(3.56587955).margin(1e-7));
  CHECK(t.start.y == Approx(35.46201938).margin(1e-7));
  CHECK(t.start.gamma == -0.08726646259971647);
  CHECK(t.goal.x == Approx(4.21788935).margin(1e-7));
  CHECK(t.goal.y == Approx(16.49048675).margin(1e-7));
  CHECK(t.goal.v == 2.5);
  REQUIRE(t.moving.size() == 1);
  const MovingObstacle& m = t.moving[0];
  CHECK(m.motion == Motion::constant);
  CHECK(m.x == Approx(7.76899031).margin(1e-7));
  CHECK(m.y == Approx(18.96706023).margin(1e-7));
  CHECK(m.theta == 2.9670597283903604);
  CHECK(m.v == 0.2777777777777778);
  CHECK(m.steer == 0.0);
  CHECK(m.wheelbase == 2.5);
  CHECK(m.half_length == 2.2);  // the 4.4 x 2.4 m box
  CHECK(m.half_width == 1.2);
  // Constant motion with steer 0: a straight line at v, 10 steps = 1 s.
  const auto path = mover_trajectory(m, 10, 0.1);
  CHECK(path.back().x == Approx(7.76899031 - 0.98480775 * 0.2777777778).margin(1e-7));
  CHECK(path.back().y == Approx(18.96706023 + 0.17364818 * 0.2777777778).margin(1e-7));

  // Row 3: heading -90 deg, the centre 1.25 m below (20, 10); steer kept.
  const MovingObstacle& m3 = d.train[1].moving.at(0);
  CHECK(m3.x == Approx(20).margin(1e-12));
  CHECK(m3.y == Approx(8.75).margin(1e-12));
  CHECK(m3.steer == 0.1);
  CHECK(m3.v == 1);
  CHECK(d.val[0].moving.at(0).y == Approx(1.25).margin(1e-12));

  // Row 2's start (rear axle (7.5, 20)) lies on the obstacle's box centred at (9.25, 20).
  REQUIRE(imp.report.dropped.size() == 1);
  const DroppedTask& dr = imp.report.dropped[0];
  CHECK(dr.file == "dyn_train_map0.txt");
  CHECK(dr.line == 3);
  CHECK(dr.mover_overlaps_start);
  CHECK_FALSE(dr.start_collides);
  CHECK_FALSE(dr.goal_collides);
  CHECK(dr.task.moving.at(0).x == 8);  // as read
  CHECK(describe_dropped(dr) ==
        "dyn_train_map0.txt:3: train task dropped, start (10, 20, 0) overlaps the moving "
        "obstacle");
  CHECK(d.provenance.find("--dynamic") != std::string::npos);
  CHECK(d.provenance.find("dyn_train_map0.txt:3") != std::string::npos);

  SECTION("the box size is an option") {
    DynamicImportOptions opt;
    opt.half_length = 2.0;
    opt.half_width = 0.9;
    const PolampImport small = import_polamp_dynamic(tmp.path.string(), "dyn", {}, opt);
    CHECK(small.dataset.train.at(0).moving.at(0).half_length == 2.0);
    CHECK(small.dataset.train.at(0).moving.at(0).half_width == 0.9);
    CHECK(small.dataset.provenance.find("--mover-length 4 --mover-width 1.8") != std::string::npos);
    opt.half_width = 0;
    CHECK_THROWS_AS(import_polamp_dynamic(tmp.path.string(), "dyn", {}, opt),
                    std::invalid_argument);
  }
  SECTION("the static import of the same folder reads train_map0.txt only") {
    const PolampImport st = import_polamp(tmp.path.string(), "st");
    CHECK(st.report.files == std::vector<std::string>{"obstacle_map0.txt", "train_map0.txt"});
    for (const Task& s : st.dataset.train) CHECK(s.moving.empty());
  }
}

TEST_CASE("malformed dynamic files give errors naming the file and line") {
  TempDir tmp;
  const std::string dir = tmp.path.string();
  const auto import_error = [&]() -> std::string {
    try {
      import_polamp_dynamic(dir);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    FAIL("import did not throw");
    return "";
  };
  SECTION("no dynamic files") {
    tmp.write("train_map0.txt", kTwoTasks);
    CHECK_THAT(import_error(), Catch::Contains("no POLAMP dynamic files"));
  }
  SECTION("missing training file") {
    tmp.write("obstacle_map0.txt", kObstacles);
    tmp.write("dyn_val_map0.txt", kDynRows);
    CHECK_THAT(import_error(), Catch::Contains("dyn_train_map0.txt: missing"));
  }
  SECTION("a static row of 10 columns") {
    tmp.write("obstacle_map0.txt", "1\n60\t60\t0\t1\t1\t\n");
    tmp.write("dyn_train_map0.txt", kTwoTasks);
    CHECK_THAT(import_error(),
               Catch::Contains("dyn_train_map0.txt: line 2: expected 15 tab-separated columns, "
                               "got 10"));
  }
  SECTION("obstacle steering out of range") {
    tmp.write("obstacle_map0.txt", "1\n60\t60\t0\t1\t1\t\n");
    tmp.write("dyn_train_map0.txt",
              "2\n10\t5\t0\t0\t0\t30\t5\t0\t0\t0\t20\t10\t0\t1\t0\t\n"
              "10\t5\t0\t0\t0\t30\t5\t0\t0\t0\t20\t10\t0\t1\t1.6\t\n");
    CHECK_THAT(import_error(),
               Catch::Contains("dyn_train_map0.txt: line 3: column 15: obstacle steering 1.6"));
  }
  SECTION("every row dropped") {
    tmp.write("obstacle_map0.txt", "1\n60\t60\t0\t1\t1\t\n");
    tmp.write("dyn_train_map0.txt", "1\n10\t20\t0\t0\t0\t30\t20\t0\t0\t0\t8\t20\t0\t0.5\t0\t\n");
    CHECK_THAT(import_error(), Catch::Contains("no training task left"));
  }
}
