// Checkpoints and commit: the schedule of checkpoints/iter_N.json, and a metrics row kept only
// with its checkpoint.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "../agent/synthetic.hpp"
#include "navenv/train/checkpoints.hpp"

namespace fs = std::filesystem;
using namespace navenv;
using namespace navenv::train;
using Catch::Matchers::Contains;

namespace {
struct TempRun {
  fs::path path = fs::temp_directory_path() / ("navenv-checkpoints-" + std::to_string(::getpid()));
  TempRun() { fs::create_directories(path / "checkpoints"); }
  ~TempRun() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};
std::string text(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}
}  // namespace

TEST_CASE("numbered checkpoints follow the schedule; a final save makes none", "[checkpoints]") {
  TempRun run;
  const auto c = synthetic_config();
  agent::Learner l(c, SyntheticEnv::obs_dim, {-2.0f}, {2.0f});
  const Checkpoints ck{run.path, {{"dataset", "d.json"}}, 3};
  CHECK(ck.numbered_path(12).filename() == "iter_000012.json");
  for (std::int64_t it = 1; it <= 7; ++it) {
    l.set_counters(it * 10, it);
    ck.save(l, false);
  }
  l.set_counters(80, 8);
  ck.save(l, true);
  CHECK(fs::exists(ck.numbered_path(3)));
  CHECK(fs::exists(ck.numbered_path(6)));
  CHECK_FALSE(fs::exists(ck.numbered_path(7)));
  CHECK_FALSE(fs::exists(ck.numbered_path(8)));
  CHECK(std::distance(fs::directory_iterator(run.path / "checkpoints"), {}) == 2);
  CHECK(text(ck.checkpoint_path()).find("\"iteration\":8") != std::string::npos);
}

TEST_CASE("a row whose checkpoint cannot be written is taken back", "[checkpoints]") {
  TempRun run;
  const auto c = synthetic_config();
  agent::Learner l(c, SyntheticEnv::obs_dim, {-2.0f}, {2.0f});
  agent::MetricsFile csv((run.path / "metrics.csv").string());
  std::int64_t committed = 0;
  agent::MetricsRow row;
  l.set_counters(10, 1);
  row.iteration = 1;
  commit(l, row, Checkpoints{run.path, {}, 1}, csv, committed);
  CHECK(committed == 1);
  const std::string one_row = text(run.path / "metrics.csv");
  // A run folder whose checkpoint.json is a directory: the write fails.
  const fs::path elsewhere = run.path / "elsewhere";
  fs::create_directories(elsewhere / "checkpoint.json");
  l.set_counters(20, 2);
  row.iteration = 2;
  CHECK_THROWS_WITH(commit(l, row, Checkpoints{elsewhere, {}, 1}, csv, committed),
                    Contains("iteration 2 not saved") && Contains("keep iteration 1"));
  CHECK(committed == 1);
  CHECK(text(run.path / "metrics.csv") == one_row);
}
