// write_file_atomic: the new bytes or the old file, never a half-written one or a stray temporary.
#include <catch2/catch.hpp>

#include <fcntl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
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
  // The reason is errno's text (a full disk says "No space left on device").
  CHECK(error == p.string() + ": write failed: File too large");
  CHECK(slurp(p) == "old");
  CHECK(t.entries() == 1);
}

TEST_CASE("write_file_atomic names the path when it cannot write or rename") {
  TempDir t;
  CHECK_THROWS_WITH(write_file_atomic((t.dir / "no/such/dir/x").string(), "a"),
                    Catch::StartsWith((t.dir / "no/such/dir/x").string() + ": cannot write"));
  // A directory, empty or not, is refused before any temporary is made.
  const fs::path d = t.dir / "d";
  fs::create_directories(d / "inside");
  fs::create_directories(t.dir / "empty");
  CHECK_THROWS_WITH(write_file_atomic(d.string(), "a"),
                    d.string() + ": is a directory, not a file");
  CHECK_THROWS_WITH(write_file_atomic((t.dir / "empty").string(), "a"),
                    (t.dir / "empty").string() + ": is a directory, not a file");
  CHECK(fs::is_directory(d / "inside"));
  CHECK(fs::is_directory(t.dir / "empty"));
  CHECK(t.entries() == 2);
}

TEST_CASE("a device node is written through, never replaced by a regular file") {
  TempDir t;
  const fs::path n = t.dir / "null";
  // c 1 3 is /dev/null's device number: writes succeed and vanish.
  REQUIRE(::mknod(n.c_str(), S_IFCHR | 0666, ::makedev(1, 3)) == 0);
  write_file_atomic(n.string(), "data");
  CHECK(fs::is_character_file(fs::symlink_status(n)));
  CHECK(t.entries() == 1);
}

TEST_CASE("a FIFO is written through; without a reader it is an error, not a wait") {
  TempDir t;
  const fs::path f = t.dir / "fifo";
  REQUIRE(::mkfifo(f.c_str(), 0600) == 0);
  CHECK_THROWS_WITH(write_file_atomic(f.string(), "x"),
                    f.string() + ": cannot open for writing: FIFO has no reader");
  const int rd = ::open(f.c_str(), O_RDONLY | O_NONBLOCK);
  REQUIRE(rd >= 0);
  write_file_atomic(f.string(), "through");
  char buf[16] = {};
  CHECK(::read(rd, buf, sizeof buf) == 7);
  ::close(rd);
  CHECK(std::string(buf) == "through");
  CHECK(fs::is_fifo(fs::symlink_status(f)));
  CHECK(t.entries() == 1);
}

TEST_CASE("a symbolic link stays a link: its target is replaced or created") {
  TempDir t;
  const fs::path target = t.dir / "target.txt", link = t.dir / "link.txt";
  write_file_atomic(target.string(), "old");
  fs::create_symlink("target.txt", link);  // relative, as ln -s makes them
  write_file_atomic(link.string(), "new");
  CHECK(fs::is_symlink(link));
  CHECK(slurp(target) == "new");
  // A dangling link creates its target.
  const fs::path dangling = t.dir / "dangling", made = t.dir / "made.txt";
  fs::create_symlink(made, dangling);
  write_file_atomic(dangling.string(), "made");
  CHECK(fs::is_symlink(dangling));
  CHECK(slurp(made) == "made");
  // A link to a device writes through to the device.
  const fs::path n = t.dir / "null", to_null = t.dir / "to_null";
  REQUIRE(::mknod(n.c_str(), S_IFCHR | 0666, ::makedev(1, 3)) == 0);
  fs::create_symlink(n, to_null);
  write_file_atomic(to_null.string(), "gone");
  CHECK(fs::is_character_file(fs::symlink_status(n)));
  CHECK(fs::is_symlink(to_null));
  // A link to a directory is refused, naming the link and its target.
  const fs::path d = t.dir / "dir", to_dir = t.dir / "to_dir";
  fs::create_directories(d);
  fs::create_symlink(d, to_dir);
  CHECK_THROWS_WITH(
      write_file_atomic(to_dir.string(), "x"),
      to_dir.string() + ": points at " + d.string() + ", which is not a regular file");
  CHECK(t.entries() == 8);
}
