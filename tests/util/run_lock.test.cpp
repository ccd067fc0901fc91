// RunLock: one holder per folder, the refusal names the holder, and the lock goes with its
// holder however it ends; a spawned child never keeps it.
#include <catch2/catch.hpp>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>

#include "navenv/util/child_process.hpp"
#include "navenv/util/run_lock.hpp"

namespace fs = std::filesystem;
using navenv::RunLock;
using namespace std::chrono_literals;

namespace {

struct TempDir {
  fs::path dir = fs::temp_directory_path() / ("navenv-test-run-lock-" + std::to_string(::getpid()));
  TempDir() { fs::remove_all(dir); }
  ~TempDir() { fs::remove_all(dir); }
};

// The message of a refused RunLock on `dir`; "" if it was granted.
std::string refusal(const fs::path& dir) {
  try {
    RunLock l(dir.string());
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

// True once `dir` can be locked again, within about 10 s.
bool becomes_free(const fs::path& dir) {
  for (int i = 0; i < 1000; ++i) {
    if (refusal(dir).empty()) return true;
    std::this_thread::sleep_for(10ms);
  }
  return false;
}

}  // namespace

TEST_CASE("a second lock on a folder is refused, naming the holder; release frees it",
          "[util][run_lock]") {
  TempDir t;
  const fs::path run = t.dir / "run";
  {
    RunLock a(run.string());
    CHECK(a.held());
    CHECK(fs::is_directory(run));  // created
    CHECK(a.path() == (run / RunLock::kFileName).string());
    const std::string msg = refusal(run);
    CHECK_THAT(
        msg, Catch::Contains("--out " + run.string() + " is in use by another trainer (pid " +
                             std::to_string(::getpid()) + " on host ") &&
                 Catch::Contains("test_util_run_lock") && Catch::Contains("choose another --out"));
    RunLock moved = std::move(a);
    CHECK_FALSE(a.held());
    CHECK_FALSE(refusal(run).empty());
  }
  CHECK(refusal(run).empty());
  CHECK(fs::exists(run / RunLock::kFileName));  // the file stays; only the flock went
  // A folder that cannot be created is named.
  std::ofstream(t.dir / "file") << "x";
  CHECK_THAT(refusal(t.dir / "file" / "run"),
             Catch::Contains("--out " + (t.dir / "file" / "run").string() + ": cannot create it"));
}

TEST_CASE("a SIGKILLed holder leaves no lock behind", "[util][run_lock]") {
  TempDir t;
  const fs::path run = t.dir / "run";
  int ready[2];
  REQUIRE(::pipe(ready) == 0);
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    try {
      RunLock l(run.string());
      (void)!::write(ready[1], "y", 1);
      ::pause();
    } catch (...) {
    }
    ::_exit(1);
  }
  char c = 0;
  REQUIRE(::read(ready[0], &c, 1) == 1);
  CHECK_THAT(refusal(run), Catch::Contains("(pid " + std::to_string(pid) + " on host "));
  ::kill(pid, SIGKILL);
  ::waitpid(pid, nullptr, 0);
  CHECK(becomes_free(run));
  ::close(ready[0]);
  ::close(ready[1]);
}

TEST_CASE("a child spawned while the lock is held does not inherit it", "[util][run_lock]") {
  TempDir t;
  const fs::path run = t.dir / "run";
  std::optional<RunLock> l(std::in_place, run.string());
  navenv::ChildProcess child = navenv::ChildProcess::spawn("/bin/sleep", {"30"});
  l.reset();
  CHECK(child.running());
  CHECK(refusal(run).empty());  // the child, still running, holds nothing
  child.stop();
}
