// Input files: only regular files are read, opening never blocks, and no more than the limit
// (plus one byte) is read whatever the file claims or does.
#include <catch2/catch.hpp>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <future>

#include <nlohmann/json.hpp>

#include "error_of.hpp"
#include "navenv/util/atomic_file.hpp"
#include "navenv/util/input_file.hpp"
#include "navenv/util/json_file.hpp"

namespace fs = std::filesystem;
using namespace navenv;

namespace {

struct TempDir {
  fs::path path = fs::temp_directory_path() / ("navenv-test-input-" + std::to_string(::getpid()));
  TempDir() { fs::create_directories(path); }
  ~TempDir() { fs::remove_all(path); }
};

}  // namespace

TEST_CASE("a regular file is read whole") {
  TempDir t;
  const std::string p = (t.path / "a.txt").string();
  std::ofstream(p, std::ios::binary) << std::string("x\0y\n", 4);
  CHECK(read_input_file(p) == std::string("x\0y\n", 4));
  std::ofstream(p, std::ios::binary | std::ios::trunc);
  CHECK(read_input_file(p).empty());
  CHECK(error_of([&] { read_input_file((t.path / "none").string(), "dataset"); }) ==
        (t.path / "none").string() + ": cannot open dataset");
  CHECK(error_of([&] { read_input_file(t.path.string(), "dataset"); }) ==
        t.path.string() + ": is a directory, not a dataset");
}

TEST_CASE("a FIFO is refused at once, not waited on") {
  TempDir t;
  const std::string fifo = (t.path / "f.json").string();
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  auto result = std::async(std::launch::async,
                           [&] { return error_of([&] { read_json_file(fifo, "dataset"); }); });
  const bool returned = result.wait_for(std::chrono::seconds(5)) == std::future_status::ready;
  // Frees a reader stuck in open() or read(): a writer that closes at once gives end of input.
  while (result.wait_for(std::chrono::milliseconds(100)) != std::future_status::ready) {
    const int fd = ::open(fifo.c_str(), O_WRONLY | O_NONBLOCK);
    if (fd >= 0) ::close(fd);
  }
  CHECK(returned);
  CHECK(result.get() == fifo + ": is a FIFO, not a dataset");
}

TEST_CASE("devices are refused without reading them") {
  // /dev/zero once was read until memory ran out (13 s, 2.1 GB).
  CHECK(error_of([] { read_json_file("/dev/zero", "dataset"); }) ==
        "/dev/zero: is a character device, not a dataset");
  CHECK(error_of([] { read_input_file("/dev/null"); }) ==
        "/dev/null: is a character device, not a file");
}

TEST_CASE("a file over the size limit is refused, naming its size and the limit") {
  CHECK(kMaxInputFileBytes == std::size_t{256} << 20);
  TempDir t;
  const std::string p = (t.path / "big.json").string();
  std::ofstream(p) << "[]";
  fs::resize_file(p, kMaxInputFileBytes + 1);  // sparse: no disk is used, nothing is read
  CHECK(error_of([&] { read_json_file(p, "dataset"); }) ==
        p + ": dataset of 268435457 bytes is over the limit of 268435456 bytes");
  fs::resize_file(p, 10);
  CHECK(read_input_file(p, "", 10).size() == 10);
  CHECK(error_of([&] { read_input_file(p, "policy", 9); }) ==
        p + ": policy of 10 bytes is over the limit of 9 bytes");
}

TEST_CASE("a file longer than its size says is still cut at the limit") {
  // /proc files are regular with st_size 0: only the read itself can see where they end.
  CHECK_FALSE(read_input_file("/proc/self/status").empty());
  CHECK(error_of([] { read_input_file("/proc/self/status", "config", 16); }) ==
        "/proc/self/status: config is over the limit of 16 bytes");
}

TEST_CASE("an empty path is refused by every reader and by the atomic writer") {
  // An unset shell variable must not name the current directory (open("") fails with ENOENT,
  // which read as "cannot open" without saying why).
  CHECK(error_of([] { read_input_file("", "dataset"); }) == "empty path for dataset");
  CHECK(error_of([] { read_input_file(""); }) == "empty path for file");
  CHECK(error_of([] { read_json_file("", "policy"); }) == "empty path for policy");
  CHECK(error_of([] { write_file_atomic("", "x"); }) == "empty path for the file to write");
}
