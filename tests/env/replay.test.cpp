// navenv-replay end to end: the real program on a small dataset and action files.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <fstream>
#include <sstream>

#include "cli_util.hpp"
#include "scenes.hpp"

namespace {

using navenv::test::run;

std::vector<nlohmann::json> lines(const std::string& s) {
  std::vector<nlohmann::json> v;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);) v.push_back(nlohmann::json::parse(l));
  return v;
}

}  // namespace

TEST_CASE("navenv-replay prints one JSON line per step and stops at the episode's end") {
  const navenv::test::TempDir tmp("replay");
  const std::string dir = tmp.path.string();
  const std::string ds = dir + "/d.json", acts = dir + "/a.csv", bin = "navenv-replay";
  std::ofstream(ds) << navenv::test::kSafetyScene;

  SECTION("a short drive") {
    std::ofstream(acts) << "a,omega\n1.0,0\n7.5,0.0\n0,-0.3\n";
    const auto r = run(bin + " --dataset " + ds + " --split train --task 0 --actions " + acts);
    REQUIRE(r.code == 0);
    const auto v = lines(r.out);
    REQUIRE(v.size() == 4);
    CHECK(v[0]["step"] == 0);
    CHECK(v[0]["x"] == 5.0);
    CHECK(v[0]["y"] == 17.0);
    CHECK(v[0]["obs"].size() == 49);
    CHECK(v[1]["v"].get<double>() == Approx(0.1));
    CHECK(v[2]["over_speed"] == true);
    CHECK(v[3]["over_steer"] == true);
    for (const char* k :
         {"step", "x", "y", "theta", "v", "gamma", "obs", "reward", "cost", "terminated",
          "truncated", "collision", "goal_reached", "min_clearance", "over_speed", "over_steer"})
      CHECK(v[3].contains(k));
  }
  SECTION("stops at a collision even with actions left") {
    std::ofstream f(acts);
    f << "a,omega\n";
    for (int i = 0; i < 400; ++i) f << "5,0.2617994\n";
    f.close();
    const auto r = run(bin + " --dataset " + ds + " --split train --task 0 --actions " + acts);
    REQUIRE(r.code == 0);
    const auto v = lines(r.out);
    REQUIRE(v.size() < 401);
    CHECK(v.back()["terminated"] == true);
    CHECK(v.back()["collision"] == true);
    CHECK(v.back()["outcome"] == "collision");
  }
  SECTION("bad input: errors name the file and line, or the task") {
    std::ofstream(acts) << "a,omega\n1,0\n1,zero\n";
    auto r = run(bin + " --dataset " + ds + " --split train --task 0 --actions " + acts);
    CHECK(r.code != 0);
    CHECK_THAT(r.out, Catch::Contains("a.csv:3: omega: expected a finite decimal number within the "
                                      "float32 range, got 'zero'"));
    std::ofstream(acts) << "a,omega\nnan,0\n";
    r = run(bin + " --dataset " + ds + " --split train --task 0 --actions " + acts);
    CHECK_THAT(
        r.out,
        Catch::Contains(
            "a.csv:2: a: expected a finite decimal number within the float32 range, got 'nan'"));
    std::ofstream(acts) << "acc,steer\n";
    r = run(bin + " --dataset " + ds + " --split train --task 0 --actions " + acts);
    CHECK_THAT(r.out, Catch::Contains("expected the header 'a,omega'"));
    r = run(bin + " --dataset " + ds + " --split val --task 5 --actions " + acts);
    CHECK(r.code != 0);
    CHECK_THAT(r.out, Catch::Contains("--task 5") && Catch::Contains("has 1 tasks"));
  }
}
