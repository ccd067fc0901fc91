// write_file_atomic: the new bytes or the old file, never a half-written one or a stray temporary.
#include <catch2/catch.hpp>

#include <sys/resource.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "navenv/util/atomic_file.hpp"

namespace fs = std::filesystem;
using navenv::write_file_atomic;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct TempDir {
  fs::path dir = fs::temp_directory_path() / ("navenv-test-atomic-" + std::to_string(::getpid()));
  TempDir() {
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  ~TempDir() { fs::remove_all(dir); }
  std::size_t entries() const {
    return static_cast<std::size_t>(std::distance(fs::directory_iterator(dir), {}));
  }
};

}  // namespace

TEST_CASE("write_file_atomic writes and replaces, leaving no temporary") {
  TempDir t;
  const fs::path p = t.dir / "f.txt";
  write_file_atomic(p.string(), std::string("old\0bytes", 9));
  CHECK(slurp(p) == std::string("old\0bytes", 9));
  write_file_atomic(p.string(), "new");
  CHECK(slurp(p) == "new");
  write_file_atomic(p.string(), "");
  CHECK(slurp(p).empty());
  CHECK(t.entries() == 1);
}

TEST_CASE("a failed write leaves the old file intact and removes the temporary") {
  TempDir t;
  const fs::path p = t.dir / "f.txt";
  write_file_atomic(p.string(), "old");
  // A file size limit makes the write itself fail (EFBIG; SIGXFSZ ignored), even as root.
  rlimit before{};
  REQUIRE(::getrlimit(RLIMIT_FSIZE, &before) == 0);
  rlimit small = before;
  small.rlim_cur = 1024;
  auto* old_handler = std::signal(SIGXFSZ, SIG_IGN);
  REQUIRE(::setrlimit(RLIMIT_FSIZE, &small) == 0);
  std::string error;
  try {
    write_file_atomic(p.string(), std::string(1 << 20, 'x'));
  } catch (const std::runtime_error& e) {
    error = e.what();
  }
  ::setrlimit(RLIMIT_FSIZE, &before);
  std::signal(SIGXFSZ, old_handler);
  CHECK(error == p.string() + ": write failed");
  CHECK(slurp(p) == "old");
  CHECK(t.entries() == 1);
}

TEST_CASE("write_file_atomic names the path when it cannot write or rename") {
  TempDir t;
  CHECK_THROWS_WITH(write_file_atomic((t.dir / "no/such/dir/x").string(), "a"),
                    Catch::StartsWith((t.dir / "no/such/dir/x").string() + ": cannot write"));
  // A non-empty directory cannot be renamed over: the directory stays, the temporary goes.
  const fs::path d = t.dir / "d";
  fs::create_directories(d / "inside");
  CHECK_THROWS_WITH(write_file_atomic(d.string(), "a"),
                    d.string() + ": cannot rename the temporary file into place");
  CHECK(fs::is_directory(d / "inside"));
  CHECK(t.entries() == 1);
}
