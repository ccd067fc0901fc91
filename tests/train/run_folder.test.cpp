// RunFolder: a new run, an earlier run refused, replaced or resumed, and one trainer at a time.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "navenv/train/run_folder.hpp"

namespace fs = std::filesystem;
using namespace navenv::train;
using Catch::Matchers::Contains;

namespace {
struct TempDir {
  fs::path path = fs::temp_directory_path() / ("navenv-run-folder-" + std::to_string(::getpid()) +
                                               "-" + std::to_string(counter++));
  static inline int counter = 0;
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};
void touch(const fs::path& p) { std::ofstream(p) << "x"; }
}  // namespace

TEST_CASE("a new run folder gets checkpoints/ and env_config.json", "[run_folder]") {
  TempDir d;
  const RunFolder f(d.path / "run", EarlierRun::refuse, {{"frame_stack", 4}});
  CHECK(fs::is_directory(d.path / "run" / "checkpoints"));
  CHECK(fs::exists(f.env_config_path()));
  CHECK(run_files(f.path()).empty());
}

TEST_CASE("an earlier run is refused, replaced or resumed", "[run_folder]") {
  TempDir d;
  const fs::path out = d.path / "run";
  {
    const RunFolder f(out, EarlierRun::refuse, nlohmann::json::object());
    touch(out / "metrics.csv");
    touch(out / "checkpoint.json");
    touch(out / "checkpoints" / "iter_000001.json");
  }
  CHECK(run_files(out).size() == 3);
  CHECK_THROWS_WITH(RunFolder(out, EarlierRun::refuse, nlohmann::json::object()),
                    Contains("holds an earlier run") && Contains("--overwrite"));
  CHECK(run_files(out).size() == 3);  // nothing removed
  { const RunFolder f(out, EarlierRun::resume, nlohmann::json::object()); }
  CHECK(run_files(out).size() == 3);
  { const RunFolder f(out, EarlierRun::overwrite, nlohmann::json::object()); }
  CHECK(run_files(out).empty());
}

TEST_CASE("a run folder holds its lock while it lives", "[run_folder]") {
  TempDir d;
  const RunFolder f(d.path, EarlierRun::refuse, nlohmann::json::object());
  CHECK_THROWS_WITH(RunFolder(d.path, EarlierRun::overwrite, nlohmann::json::object()),
                    Contains("is in use"));
}
