// End-to-end tests of navenv-dataset (env/apps/dataset_main.cpp): outputs, exit codes (0 ok,
// 1 bad input, 2 usage) and messages.
#include <catch2/catch.hpp>

#include <sys/stat.h>
#include <sys/sysmacros.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "cli_util.hpp"
#include "navenv/env/dataset.hpp"
#include "navenv/env/polamp_import.hpp"
#include "reference_data.hpp"

using namespace navenv::test;
namespace fs = std::filesystem;

namespace {
const std::string& kShared = kPolampRef;
const std::string kSource = NAVENV_SOURCE_DIR;
}  // namespace

TEST_CASE("navenv-dataset generate writes what validate and info read back") {
  TempDir tmp("dataset-cli");
  const Run g = run("navenv-dataset generate --layout safety --seed 3 --train 14 --val 7 -o " +
                    tmp / "s.json");
  INFO(g.out);
  REQUIRE(g.code == 0);
  CHECK_THAT(g.out, Catch::Contains("safety: 1 maps, 4 obstacles, 14 train and 7 val tasks"));
  const navenv::Dataset d = navenv::load_dataset(tmp / "s.json");
  CHECK(d.provenance == "navenv-dataset generate --layout safety --seed 3 --train 14 --val 7");

  const Run v = run("navenv-dataset validate " + tmp / "s.json");
  CHECK(v.code == 0);
  CHECK_THAT(v.out, Catch::StartsWith("OK ") && Catch::Contains("14 train and 7 val tasks") &&
                        Catch::Contains(navenv::dataset_hash(d)));

  const Run i = run("navenv-dataset info " + tmp / "s.json");
  CHECK(i.code == 0);
  for (const std::string& s :
       {std::string("name:           safety"), "hash:           " + navenv::dataset_hash(d),
        std::string("map 0: 4 obstacles, open plane, 14 train / 7 val tasks"),
        std::string("provenance:     navenv-dataset generate --layout safety")})
    CHECK_THAT(i.out, Catch::Contains(s));

  SECTION("defaults are the reference sizes; --bounds gives polamp12 bounds") {
    const Run p =
        run("navenv-dataset generate --layout polamp12 --seed 1 --bounds -o " + tmp / "p.json");
    REQUIRE(p.code == 0);
    const navenv::Dataset pd = navenv::load_dataset(tmp / "p.json");
    CHECK(pd.train.size() == 1200);
    CHECK(pd.val.size() == 240);
    CHECK(pd.maps[3].bounds.has_value());
    CHECK_THAT(run("navenv-dataset info " + tmp / "p.json").out,
               Catch::Contains("bounds (0, 0, 40, 40)"));
  }
}

TEST_CASE("navenv-dataset regenerates the shipped datasets byte for byte") {
  TempDir tmp("dataset-cli");
  REQUIRE(run("navenv-dataset generate --layout safety --seed 2023 --train 70 --val 35 -o " +
              tmp / "s.json")
              .code == 0);
  CHECK(read_file(tmp / "s.json") == read_file(kSource + "/datasets/safety.json"));
}

TEST_CASE("navenv-dataset import-polamp imports the reference maps, front axle converted",
          "[ref]") {
  if (!have_polamp_ref()) return;
  TempDir tmp("dataset-cli");
  const Run r = run("navenv-dataset import-polamp " + kShared + "/maps -o " + tmp / "m.json");
  INFO(r.out);
  REQUIRE(r.code == 0);
  CHECK_THAT(r.out, Catch::Contains("read 12 maps, 1200 train and 0 val task lines"));
  CHECK_THAT(r.out, Catch::Contains("0 task(s) dropped"));
  CHECK_THAT(r.out, Catch::Contains("maps: 12 maps, 26 obstacles, 1200 train and 0 val tasks"));
  CHECK(run("navenv-dataset validate " + tmp / "m.json").code == 0);
  // train_map0.txt line 2 is the first task; what the file has, moved 2.5 m back.
  const navenv::Dataset d = navenv::load_dataset(tmp / "m.json");
  std::ifstream in(kShared + "/maps/train_map0.txt");
  std::string count;
  std::getline(in, count);
  double v[10];
  for (double& x : v) REQUIRE(in >> x);
  const navenv::CarState start = navenv::polamp_to_rear_axle({v[0], v[1], v[2], v[3], v[4]});
  CHECK(d.train.at(0).start.x == Approx(start.x).margin(1e-12));
  CHECK(d.train.at(0).start.y == Approx(start.y).margin(1e-12));
  CHECK(d.train.at(0).start.x != v[0]);

  const Run named = run("navenv-dataset import-polamp " + kShared +
                        "/safety --name ref-safety -o " + tmp / "s.json");
  REQUIRE(named.code == 0);
  CHECK(navenv::load_dataset(tmp / "s.json").name == "ref-safety");
}

TEST_CASE("navenv-dataset: bad input exits 1, usage errors exit 2, nothing half-written") {
  TempDir tmp("dataset-cli");
  { std::ofstream(tmp / "bad.json") << R"({"format": "navenv-dataset", "format_version": 1})"; }
  const Run bad = run("navenv-dataset validate " + tmp / "bad.json");
  CHECK(bad.code == 1);
  CHECK_THAT(bad.out, Catch::Contains("navenv-dataset: error: " + tmp / "bad.json") &&
                          Catch::Contains("name: missing key"));
  CHECK(run("navenv-dataset info " + tmp / "missing.json").code == 1);
  CHECK(run("navenv-dataset import-polamp " + tmp.path.string() + " -o " + tmp / "x.json").code ==
        1);
  CHECK_FALSE(fs::exists(tmp / "x.json"));

  CHECK(run("navenv-dataset").code == 2);
  CHECK(run("navenv-dataset frobnicate").code == 2);
  CHECK(run("navenv-dataset generate --layout maze --seed 1 -o " + tmp / "y.json").code == 2);
  CHECK(
      run("navenv-dataset generate --layout safety --seed 1 --train 0 -o " + tmp / "y.json").code ==
      2);
  CHECK(run("navenv-dataset generate --layout safety -o " + tmp / "y.json").code == 2);  // no seed
  CHECK(
      run("navenv-dataset generate --layout safety --seed 1 --bounds -o " + tmp / "y.json").code ==
      1);
  CHECK(run("navenv-dataset generate --layout safety --seed 1 -o /nonexistent-dir/y.json").code ==
        1);
  CHECK_FALSE(fs::exists(tmp / "y.json"));
  CHECK(run("navenv-dataset --help").code == 0);
  CHECK_THAT(run("navenv-dataset generate --help").out, Catch::Contains("--layout"));
}

TEST_CASE("navenv-dataset import-polamp writes nothing when the import fails validation") {
  TempDir tmp("dataset-import-bad");
  const fs::path dir = tmp.path / "polamp";
  fs::create_directories(dir);
  std::ofstream(dir / "obstacle_map0.txt") << "1\n20\t5\t0\t5\t20\t\n";
  // The only start lies on the obstacle: the task is dropped and no training task is left.
  std::ofstream(dir / "train_map0.txt") << "1\n20\t5\t0\t0\t0\t30\t33\t0\t0\t0\t\n";
  { std::ofstream(tmp / "out.json") << "earlier"; }
  const Run r = run("navenv-dataset import-polamp " + dir.string() + " -o " + tmp / "out.json");
  CHECK(r.code == 1);
  CHECK_THAT(r.out, Catch::Contains("no training task left"));
  CHECK(read_file(tmp.path / "out.json") == "earlier");
  // A start speed out of range.
  std::ofstream(dir / "train_map0.txt") << "1\n4\t33\t0\t7\t0\t30\t33\t0\t0\t0\t\n";
  const Run v = run("navenv-dataset import-polamp " + dir.string() + " -o " + tmp / "v.json");
  CHECK(v.code == 1);
  CHECK_THAT(v.out, Catch::Contains("train_map0.txt: line 2: column 4: start speed 7"));
  CHECK_FALSE(fs::exists(tmp / "v.json"));
}

TEST_CASE("navenv-dataset -o a device node writes through it; the node stays a device") {
  TempDir tmp("dataset-device");
  const fs::path n = tmp.path / "n";
  REQUIRE(::mknod(n.c_str(), S_IFCHR | 0666, ::makedev(1, 3)) == 0);
  const Run r = run("navenv-dataset generate --layout safety --seed 1 -o " + n.string());
  CHECK(r.code == 0);
  CHECK(fs::is_character_file(fs::symlink_status(n)));
  CHECK(std::distance(fs::directory_iterator(tmp.path), {}) == 1);
}

TEST_CASE("navenv-dataset refuses a negative seed and a directory given as a dataset") {
  TempDir tmp("dataset-seed");
  const Run neg = run("navenv-dataset generate --layout safety --seed -1 -o " + tmp / "s.json");
  CHECK(neg.code == 2);
  CHECK_THAT(neg.out, Catch::Contains("--seed"));
  CHECK_FALSE(fs::exists(tmp / "s.json"));
  const Run dir = run("navenv-dataset validate " + tmp.path.string());
  CHECK(dir.code == 1);
  CHECK_THAT(dir.out, Catch::Contains(tmp.path.string() + ": is a directory, not a dataset"));
}

TEST_CASE("navenv-dataset generates the dynamic layouts; bad mover counts exit 1") {
  TempDir tmp("dataset-cli-dynamic");
  REQUIRE(run("navenv-dataset generate --layout safety-dynamic --seed 2023 --train 700 --val 35 "
              "-o " +
              tmp / "d.json")
              .code == 0);
  CHECK(read_file(tmp / "d.json") == read_file(kSource + "/datasets/safety-dynamic.json"));
  // info gives each file's own format version.
  CHECK_THAT(run("navenv-dataset info " + tmp / "d.json").out,
             Catch::Contains("format version: 2") && Catch::Contains("moving obstacles"));
  CHECK_THAT(run("navenv-dataset info " + kSource + "/datasets/safety.json").out,
             Catch::Contains("format version: 1"));
  const Run two =
      run("navenv-dataset generate --layout polamp12-dynamic --seed 1 --train 12 "
          "--val 0 --moving-min 2 --moving-max 2 -o " +
          tmp / "p.json");
  REQUIRE(two.code == 0);
  for (const auto& t : navenv::load_dataset(tmp / "p.json").train) CHECK(t.moving.size() == 2);
  const Run bad =
      run("navenv-dataset generate --layout safety-dynamic --seed 1 --moving-min 3 "
          "--moving-max 2 -o " +
          tmp / "y.json");
  CHECK(bad.code == 1);
  CHECK_THAT(bad.out, Catch::Contains("--moving-max"));
  CHECK(run("navenv-dataset generate --layout safety --seed 1 --moving-max 2 -o " + tmp / "y.json")
            .code == 1);
  CHECK_FALSE(fs::exists(tmp / "y.json"));
}

TEST_CASE("navenv-dataset import-polamp --dynamic reads dyn_train_map{i}.txt") {
  TempDir tmp("dataset-cli-dyn-import");
  const fs::path dir = tmp.path / "dyn";
  fs::create_directories(dir);
  std::ofstream(dir / "obstacle_map0.txt") << "1\n60\t60\t0\t1\t1\t\n";
  std::ofstream(dir / "dyn_train_map0.txt")
      << "2\n10\t20\t0\t0\t0\t30\t20\t0\t0\t0\t8\t20\t0\t0.5\t0\t\n"
         "10\t5\t0\t0\t0\t30\t5\t0\t0\t0\t20\t10\t-1.5707963267948966\t1\t0.1\t\n";
  const Run r =
      run("navenv-dataset import-polamp " + dir.string() + " --dynamic -o " + tmp / "d.json");
  REQUIRE(r.code == 0);
  CHECK_THAT(r.out, Catch::Contains("dyn_train_map0.txt:2: train task dropped, start (10, 20, 0) "
                                    "overlaps the moving obstacle"));
  const navenv::Dataset d = navenv::load_dataset(tmp / "d.json");
  REQUIRE(d.train.size() == 1);
  REQUIRE(d.train[0].moving.size() == 1);
  CHECK(d.train[0].moving[0].half_length == 2.2);
  // Without --dynamic the folder has no train_map0.txt.
  CHECK(run("navenv-dataset import-polamp " + dir.string() + " -o " + tmp / "s.json").code == 1);
  CHECK(
      run("navenv-dataset import-polamp " + dir.string() + " --mover-width 2 -o " + tmp / "s.json")
          .code == 1);
}
