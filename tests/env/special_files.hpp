#pragma once
// A FIFO to give a loader as its input file, and a way to call the loader that cannot hang the
// test: if the call has not returned within 5 s, a writer opens and closes the FIFO, which ends
// a reader stuck in open() or read() with end of input.

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <future>
#include <stdexcept>
#include <string>

#include <catch2/catch.hpp>

namespace navenv::test {

struct Fifo {
  std::filesystem::path dir, path;
  explicit Fifo(const std::string& name) {
    static int counter = 0;
    dir = std::filesystem::temp_directory_path() /
          ("navenv-fifo-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
    std::filesystem::create_directories(dir);
    path = dir / name;
    REQUIRE(::mkfifo(path.c_str(), 0600) == 0);
  }
  ~Fifo() { std::filesystem::remove_all(dir); }
  std::string str() const { return path.string(); }
};

struct Outcome {
  bool returned = false;  // within 5 s
  std::string error;      // what() of the std::exception it threw, "(no error)" if none
};

inline Outcome call_with_fifo(const Fifo& fifo, const std::function<void()>& f) {
  auto result = std::async(std::launch::async, [&]() -> std::string {
    try {
      f();
    } catch (const std::exception& e) {
      return e.what();
    }
    return "(no error)";
  });
  Outcome o;
  o.returned = result.wait_for(std::chrono::seconds(5)) == std::future_status::ready;
  while (result.wait_for(std::chrono::milliseconds(100)) != std::future_status::ready) {
    const int fd = ::open(fifo.path.c_str(), O_WRONLY | O_NONBLOCK);
    if (fd >= 0) ::close(fd);
  }
  o.error = result.get();
  return o;
}

}  // namespace navenv::test
