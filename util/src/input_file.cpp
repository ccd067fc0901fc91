#include "navenv/util/input_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string_view>

namespace navenv {
namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw std::runtime_error(path + ": " + what);
}

const char* kind_of(mode_t m) {
  if (S_ISDIR(m)) return "a directory";
  if (S_ISFIFO(m)) return "a FIFO";
  if (S_ISCHR(m)) return "a character device";
  if (S_ISBLK(m)) return "a block device";
  if (S_ISSOCK(m)) return "a socket";
  return "a special file";
}

// Closes the descriptor on every way out, errors included.
struct Fd {
  int fd;
  ~Fd() { ::close(fd); }
};

}  // namespace

std::string read_input_file(const std::string& path, const std::string& what,
                            std::size_t max_bytes) {
  const std::string kind = what.empty() ? "file" : what;
  // An unset shell variable must not name the current directory or a default.
  if (path.empty()) throw std::runtime_error("empty path for " + kind);
  // O_NONBLOCK: opening a FIFO without a writer would wait forever (and hold Python's GIL, so
  // not even Ctrl-C stops it); fstat then refuses it.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY | O_NONBLOCK);
  if (fd < 0) fail(path, "cannot open" + (what.empty() ? "" : " " + what));
  const Fd guard{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) fail(path, "cannot read " + kind + ": " + std::strerror(errno));
  if (!S_ISREG(st.st_mode)) {
    const bool vowel = std::string_view("aeiou").find(kind[0]) != std::string_view::npos;
    fail(path, std::string("is ") + kind_of(st.st_mode) + ", not " + (vowel ? "an " : "a ") + kind);
  }
  const auto over = [&](const std::string& size) {
    fail(path, kind + size + " is over the limit of " + std::to_string(max_bytes) + " bytes");
  };
  if (static_cast<unsigned long long>(st.st_size) > max_bytes)
    over(" of " + std::to_string(st.st_size) + " bytes");
  // st_size is a hint (a file in /proc says 0, a log grows): read up to one byte past the
  // limit, so that whatever the file does, memory stays bounded and an overlong file is refused.
  std::string text;
  text.resize(std::min<std::size_t>(static_cast<std::size_t>(st.st_size), max_bytes) + 1);
  std::size_t done = 0;
  for (;;) {
    if (done == text.size()) {
      if (text.size() > max_bytes) over("");
      text.resize(std::min(max_bytes + 1, std::max<std::size_t>(2 * text.size(), 4096)));
    }
    const ssize_t n = ::read(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) fail(path, "cannot read " + kind + ": " + std::strerror(errno));
    if (n == 0) break;
    done += static_cast<std::size_t>(n);
  }
  text.resize(done);
  return text;
}

}  // namespace navenv
