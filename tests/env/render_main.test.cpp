// End-to-end tests of navenv-render (env/apps/render_main.cpp): the SVG file and exit codes.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <string>

#include "cli_util.hpp"
#include "navenv/env/dataset.hpp"

using namespace navenv::test;
namespace fs = std::filesystem;

namespace {
const std::string kSource = NAVENV_SOURCE_DIR;
}  // namespace

TEST_CASE("navenv-render draws a task with trajectories from JSON lines") {
  TempDir tmp("render-cli");
  {
    std::ofstream t(tmp / "run.jsonl");
    for (int k = 0; k < 20; ++k)
      t << "{\"step\":" << k << ",\"x\":" << 6 + 0.25 * k
        << ",\"y\":17,\"theta\":0,\"v\":2.5,\"gamma\":0}\n";
  }
  const std::string ds = kSource + "/datasets/safety.json";
  const Run r = run("navenv-render --dataset " + ds + " --split val --task 3 --trajectory " +
                    tmp / "run.jsonl" + " --label straight --trajectory " + tmp / "run.jsonl" +
                    " -o " + tmp / "out.svg");
  INFO(r.out);
  REQUIRE(r.code == 0);
  const std::string svg = read_file(tmp / "out.svg");
  CHECK_THAT(svg, Catch::StartsWith("<?xml") && Catch::EndsWith("</svg>\n"));
  CHECK_THAT(svg, Catch::Contains("safety - val task 3 (map 0)"));
  CHECK_THAT(svg, Catch::Contains("straight (20 poses)"));
  CHECK_THAT(svg, Catch::Contains(">run (20 poses)"));  // unlabelled: the file's stem
  CHECK_THAT(svg, Catch::Contains("id=\"trajectory-1\""));

  CHECK(run("navenv-render --dataset " + ds + " --split val --task 35 -o " + tmp / "b.svg").code ==
        1);
  CHECK_FALSE(fs::exists(tmp / "b.svg"));
  { std::ofstream(tmp / "broken.jsonl") << "{\"x\":1,\"y\":2,\"theta\":0}\nnot json\n"; }
  const Run broken = run("navenv-render --dataset " + ds + " --task 0 --trajectory " +
                         tmp / "broken.jsonl" + " -o " + tmp / "b.svg");
  CHECK(broken.code == 1);
  CHECK_THAT(broken.out, Catch::Contains("broken.jsonl: line 2: invalid JSON"));
  CHECK(run("navenv-render --dataset " + ds + " --split test -o " + tmp / "b.svg").code == 2);
  CHECK(run("navenv-render --dataset " + ds + " --label a -o " + tmp / "b.svg").code == 2);
  CHECK(run("navenv-render --help").code == 0);

  // The HTML animation plays one trajectory; other output names are refused.
  const Run page = run("navenv-render --dataset " + ds + " --split val --task 3 --trajectory " +
                       tmp / "run.jsonl" + " -o " + tmp / "out.html");
  INFO(page.out);
  REQUIRE(page.code == 0);
  CHECK_THAT(read_file(tmp / "out.html"), Catch::StartsWith("<!DOCTYPE html>"));
  const Run two = run("navenv-render --dataset " + ds + " --trajectory " + tmp / "run.jsonl" +
                      " --trajectory " + tmp / "run.jsonl" + " -o " + tmp / "two.html");
  CHECK(two.code == 2);
  CHECK_THAT(two.out, Catch::Contains("an HTML animation plays one --trajectory (2 given)"));
  CHECK_FALSE(fs::exists(tmp / "two.html"));
  const Run png = run("navenv-render --dataset " + ds + " -o " + tmp / "out.png");
  CHECK(png.code == 2);
  CHECK_THAT(png.out, Catch::Contains("the name must end in .svg or .html"));
}
