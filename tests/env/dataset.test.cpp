// Dataset loading errors (spec section 8), canonical text and atomic save.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>

#include "navenv/env/dataset.hpp"
#include "scenes.hpp"
#include "special_files.hpp"

using namespace navenv;
using nlohmann::json;

namespace {

json base() { return json::parse(test::kSafetyScene); }

std::string load_error(const json& j) {
  try {
    dataset_from_json(j, "bad.json");
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST_CASE("a valid dataset loads and round-trips through its canonical text") {
  const Dataset d = dataset_from_json(base(), "inline");
  CHECK(d.name == "safety-mini");
  CHECK(d.maps.size() == 1);
  CHECK(d.maps[0].obstacles.size() == 4);
  CHECK(d.train.size() == 4);
  CHECK(d.val.size() == 1);
  CHECK(d.train[1].goal.theta == Approx(-1.5707963267948966));
  const std::string text = dataset_to_string(d);
  const Dataset again = dataset_from_json(json::parse(text), "again");
  CHECK(dataset_to_string(again) == text);
  CHECK(dataset_hash(again) == dataset_hash(d));
  CHECK(dataset_hash(d).size() == 16);
}

TEST_CASE("each kind of bad field gives its message") {
  json j = base();
  SECTION("missing key") {
    j["splits"]["train"][2]["goal"].erase("theta");
    CHECK(load_error(j) == "bad.json: splits.train[2].goal.theta: missing key");
  }
  SECTION("wrong type") {
    j["maps"][0]["obstacles"][1]["cx"] = "28";
    CHECK(load_error(j) == "bad.json: maps[0].obstacles[1].cx: expected a number, got string");
  }
  SECTION("non-finite number") {
    j["splits"]["val"][0]["start"]["y"] = std::nan("");
    CHECK(load_error(j) == "bad.json: splits.val[0].start.y: expected a finite number");
  }
  SECTION("start pose in collision") {
    j["splits"]["train"][3]["start"]["y"] = 12.0;
    CHECK_THAT(load_error(j),
               Catch::StartsWith("bad.json: splits.train[3].start: start pose collides"));
  }
  SECTION("empty train split") {
    j["splits"]["train"] = json::array();
    CHECK(load_error(j) == "bad.json: splits.train: empty split: a dataset needs training tasks");
  }
  SECTION("unknown map index") {
    j["splits"]["train"][0]["map"] = 3;
    CHECK(load_error(j) ==
          "bad.json: splits.train[0].map: unknown map index 3 (dataset has 1 maps)");
  }
  SECTION("unknown key") {
    j["splits"]["train"][0]["speed"] = 1;
    CHECK(load_error(j) == "bad.json: splits.train[0].speed: unknown key");
  }
  SECTION("bad extent") {
    j["maps"][0]["obstacles"][0]["half_width"] = 0;
    CHECK(load_error(j) == "bad.json: maps[0].obstacles[0].half_width: must be > 0");
  }
  SECTION("wrong format version names both versions") {
    j["format_version"] = 7;
    CHECK_THAT(load_error(j),
               Catch::Contains("format version 7") &&
                   Catch::Contains("reads versions 1 to " + std::to_string(kDatasetFormatVersion)));
  }
  SECTION("goal pose in collision") {
    j["splits"]["val"][0]["goal"]["x"] = 28.0;
    j["splits"]["val"][0]["goal"]["y"] = 25.0;
    CHECK(load_error(j) ==
          "bad.json: splits.val[0].goal: goal pose collides with an obstacle (or leaves the "
          "bounds) of map 0");
  }
  SECTION("numbers beyond float32 or the bound of 1e6") {
    j["splits"]["train"][1]["goal"]["x"] = 1e39;
    CHECK(load_error(j) ==
          "bad.json: splits.train[1].goal.x: |value| 1e+39 is beyond the bound 1e6");
    j = base();
    j["maps"][0]["obstacles"][2]["half_length"] = 2e6;
    CHECK(load_error(j) ==
          "bad.json: maps[0].obstacles[2].half_length: |value| 2000000 is beyond the bound 1e6");
    j = base();
    j["maps"][0]["obstacles"][0]["cy"] = -1000001.0;
    CHECK(load_error(j) ==
          "bad.json: maps[0].obstacles[0].cy: |value| 1000001 is beyond the bound 1e6");
    j = base();
    j["maps"][0]["bounds"] = {{"xmin", -1e300}, {"ymin", 0}, {"xmax", 40}, {"ymax", 40}};
    CHECK(load_error(j) == "bad.json: maps[0].bounds.xmin: |value| 1e+300 is beyond the bound 1e6");
    j = base();
    j["splits"]["val"][0]["goal"]["theta"] = 5e6;
    CHECK(load_error(j) ==
          "bad.json: splits.val[0].goal.theta: |value| 5000000 is beyond the bound 1e6");
    // The bound itself is allowed.
    j = base();
    j["maps"][0]["obstacles"][3]["cx"] = 1e6;
    CHECK(load_error(j) == "(no error)");
  }
  SECTION("start speed outside the vehicle's range") {
    j["splits"]["train"][0]["start"]["v"] = 9.0;
    CHECK_THAT(load_error(j), Catch::StartsWith("bad.json: splits.train[0].start.v: speed"));
  }
}

TEST_CASE("load_dataset names the file; save_dataset writes atomically") {
  const std::string dir = "/tmp/navenv-test-dataset-" + std::to_string(::getpid());
  REQUIRE(std::system(("mkdir -p " + dir).c_str()) == 0);
  const std::string path = dir + "/d.json";
  CHECK_THROWS_WITH(load_dataset(dir + "/missing.json"),
                    Catch::Contains("missing.json: cannot open"));
  { std::ofstream(path) << "{ not json"; }
  CHECK_THROWS_WITH(load_dataset(path), Catch::Contains("d.json: invalid JSON"));
  const Dataset d = dataset_from_json(base(), "inline");
  save_dataset(d, path);
  CHECK(dataset_to_string(load_dataset(path)) == dataset_to_string(d));
  // No temporary file is left beside it.
  CHECK(std::system(("test $(ls " + dir + " | wc -l) -eq 1").c_str()) == 0);
  CHECK_THROWS_WITH(save_dataset(d, dir + "/no/such/dir/x.json"), Catch::Contains("cannot write"));
  REQUIRE(std::system(("rm -rf " + dir).c_str()) == 0);
}

TEST_CASE("split names") {
  CHECK(parse_split("train") == Split::train);
  CHECK(parse_split("val") == Split::val);
  CHECK_THROWS_WITH(parse_split("test"), Catch::Contains("unknown split 'test'"));
}

TEST_CASE("counts past the dataset limits are refused before validation, naming field and limit") {
  // A million obstacles once validated in 191 s: every start and goal is tested against each.
  CHECK(kMaxMaps == 10000);
  CHECK(kMaxObstaclesPerMap == 256);
  CHECK(kMaxTasksPerSplit == 100000);
  json j = base();
  const json far = {{"cx", 500}, {"cy", 500}, {"theta", 0}, {"half_length", 1}, {"half_width", 1}};
  json& obstacles = j["maps"][0]["obstacles"];
  while (obstacles.size() < static_cast<std::size_t>(kMaxObstaclesPerMap)) obstacles.push_back(far);
  CHECK(load_error(j) == "(no error)");
  obstacles.push_back(far);
  CHECK(load_error(j) == "bad.json: maps[0].obstacles: 257 obstacles, more than the limit of 256");

  j = base();
  json& train = j["splits"]["train"];
  while (train.size() <= static_cast<std::size_t>(kMaxTasksPerSplit)) train.push_back(train[0]);
  CHECK(load_error(j) == "bad.json: splits.train: 100001 tasks, more than the limit of 100000");
  j = base();
  json& val = j["splits"]["val"];
  while (val.size() <= static_cast<std::size_t>(kMaxTasksPerSplit)) val.push_back(val[0]);
  CHECK(load_error(j) == "bad.json: splits.val: 100001 tasks, more than the limit of 100000");

  j = base();
  while (j["maps"].size() <= static_cast<std::size_t>(kMaxMaps)) j["maps"].push_back(j["maps"][0]);
  CHECK(load_error(j) == "bad.json: maps: 10001 maps, more than the limit of 10000");
}

TEST_CASE("load_dataset refuses a FIFO or a device at once, not reading it") {
  const test::Fifo fifo("d.json");
  const test::Outcome o = test::call_with_fifo(fifo, [&] { load_dataset(fifo.str()); });
  CHECK(o.returned);
  CHECK(o.error == fifo.str() + ": is a FIFO, not a dataset");
  CHECK_THROWS_WITH(load_dataset("/dev/zero"), "/dev/zero: is a character device, not a dataset");
}
