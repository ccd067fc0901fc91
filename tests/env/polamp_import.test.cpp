// Tests of env/src/polamp_import.cpp on the reference data in ../shared/polamp (read in place)
// and on small broken copies in a temporary folder.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "navenv/env/polamp_import.hpp"
#include "navenv/env/scenario.hpp"

using namespace navenv;
namespace fs = std::filesystem;

namespace {

const std::string kShared = std::string(NAVENV_SHARED_DIR) + "/polamp";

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

void check_task(const Task& t, const std::vector<double>& row, int map) {
  REQUIRE(row.size() == 10);
  CHECK(t.map == map);
  CHECK(t.start.x == row[0]);
  CHECK(t.start.y == row[1]);
  CHECK(t.start.theta == row[2]);
  CHECK(t.start.v == row[3]);
  CHECK(t.start.gamma == row[4]);
  CHECK(t.goal.x == row[5]);
  CHECK(t.goal.y == row[6]);
  CHECK(t.goal.theta == row[7]);
  CHECK(t.goal.v == row[8]);
  CHECK(t.goal.gamma == row[9]);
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

TEST_CASE("import of the reference safety folder: one map, 70 tasks in file order") {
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

TEST_CASE("import of the reference maps folder: 12 maps, 1200 lines, task N is line N") {
  const PolampImport imp = import_polamp(kShared + "/maps", "polamp-ref");
  const Dataset& d = imp.dataset;
  CHECK(d.name == "polamp-ref");
  REQUIRE(d.maps.size() == 12);
  CHECK(imp.report.train_read == 1200);
  // Two reference starts overlap an obstacle with the default car (the reference env re-drew
  // them): train_map4 line 22, (32, 28) at 160 deg, pokes 1.7 cm into the upper block; train_map6
  // line 99, (8, 24) at -60 deg, 0.43 m into the lower-right block.
  REQUIRE(imp.report.dropped.size() == 2);
  CHECK(imp.report.dropped[0].file == "train_map4.txt");
  CHECK(imp.report.dropped[0].line == 22);
  CHECK(imp.report.dropped[0].split == Split::train);
  CHECK(imp.report.dropped[0].task.start.x == 32);
  CHECK(imp.report.dropped[1].file == "train_map6.txt");
  CHECK(imp.report.dropped[1].line == 99);
  CHECK(describe_dropped(imp.report.dropped[0]) ==
        "train_map4.txt:22: train task dropped, start (32, 28, 2.79267) in collision");
  CHECK(d.provenance.find("train_map4.txt:22") != std::string::npos);
  REQUIRE(d.train.size() == 1198);

  // Walk the files in map order: every line not dropped is the next task.
  std::size_t next = 0;
  for (int m = 0; m < 12; ++m) {
    const std::string file = "train_map" + std::to_string(m) + ".txt";
    const auto rows = read_rows(kShared + "/maps/" + file);
    CHECK(rows.size() == 100);
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const int line = static_cast<int>(i) + 2;
      bool dropped = false;
      for (const auto& t : imp.report.dropped) dropped |= t.file == file && t.line == line;
      if (dropped) continue;
      INFO(file << " line " << line);
      REQUIRE(next < d.train.size());
      check_task(d.train[next++], rows[i], m);
    }
  }
  CHECK(next == d.train.size());

  // Every kept start is clear, every dropped one is not.
  const VehicleConfig vc;
  for (const Task& t : d.train) CHECK_FALSE(car_collides(vc, d.maps[t.map], t.start));
  for (const auto& t : imp.report.dropped) CHECK(car_collides(vc, d.maps[t.task.map], t.task.start));
}

TEST_CASE("a start moved into an obstacle is dropped and reported") {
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
  CHECK(imp.dataset.val[0].start.x == 6);
  // The tasks after the dropped one move up by one.
  const auto rows = read_rows(kShared + "/safety/train_map0.txt");
  check_task(imp.dataset.train[4], rows[4], 0);
  check_task(imp.dataset.train[5], rows[6], 0);
  check_task(imp.dataset.train[68], rows[69], 0);
}

TEST_CASE("name defaults to the folder's name, also with a trailing slash") {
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
  SECTION("no POLAMP files") {
    CHECK_THAT(import_error(), Catch::Contains("no POLAMP files"));
  }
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
    tmp.write("train_map0.txt", "2\n4\t33\t0\t0\t0\t30\t33\t0\t0\t0\t\n36\t30\tx3\t0\t0.1\t5\t20\t1.5\t2.5\t0\t\n");
    CHECK_THAT(import_error(),
               Catch::Contains("train_map0.txt: line 3: column 3: 'x3' is not a number"));
  }
  SECTION("non-finite number") {
    tmp.write("obstacle_map0.txt", "1\n20\t5\tnan\t5\t20\t\n");
    tmp.write("train_map0.txt", kTwoTasks);
    CHECK_THAT(import_error(), Catch::Contains("obstacle_map0.txt: line 2: column 3: 'nan' is not finite"));
  }
  SECTION("wrong column count") {
    tmp.write("obstacle_map0.txt", "1\n20\t5\t0\t5\t\n");
    tmp.write("train_map0.txt", kTwoTasks);
    CHECK_THAT(import_error(),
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
    CHECK_THAT(import_error(), Catch::Contains("obstacle_map0.txt: line 2: column 4 (half_width) must be positive"));
  }
  SECTION("blank line in the middle of a file") {
    tmp.write("obstacle_map0.txt", kObstacles);
    tmp.write("train_map0.txt", "2\n4\t33\t0\t0\t0\t30\t33\t0\t0\t0\t\n\n36\t30\t3\t0\t0\t5\t20\t1\t2\t0\t\n");
    CHECK_THAT(import_error(), Catch::Contains("train_map0.txt: line 3: blank line"));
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
