#include "navenv/util/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>

namespace navenv {
namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw std::runtime_error(path + ": " + what);
}

// Every byte of `text` to `fd`; on failure the reason (ENOSPC, EFBIG, EIO...) is in the error.
void write_all(int fd, const std::string& path, const std::string& text) {
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : EIO;
      ::close(fd);
      fail(path, std::string("write failed: ") + std::strerror(err));
    }
    done += static_cast<std::size_t>(n);
  }
  // close reports what a network or quota-checking file system defers to it.
  if (::close(fd) != 0) fail(path, std::string("write failed: ") + std::strerror(errno));
}

void write_replacing(const std::string& path, const std::string& text) {
  // The pid keeps two processes writing the same path off each other's temporary.
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd < 0) fail(path, "cannot write (temporary " + tmp + "): " + std::strerror(errno));
  try {
    write_all(fd, path, text);
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    std::remove(tmp.c_str());
    fail(path, std::string("cannot rename the temporary file into place: ") + std::strerror(err));
  }
}

// A device or FIFO is the user's sink: written to, never replaced by a regular file.
void write_through(const std::string& path, const std::string& text, bool fifo) {
  // O_NONBLOCK: a FIFO without a reader fails at once (ENXIO) instead of hanging.
  const int fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC | O_NOCTTY | (fifo ? O_NONBLOCK : 0));
  if (fd < 0)
    fail(path, std::string("cannot open for writing: ") +
                   (errno == ENXIO && fifo ? "FIFO has no reader" : std::strerror(errno)));
  if (fifo) ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
  write_all(fd, path, text);
}

}  // namespace

void write_file_atomic(const std::string& path, const std::string& text) {
  // "" would name the temporary ".tmp.<pid>" in the current directory; an unset variable must
  // not write anywhere.
  if (path.empty()) throw std::runtime_error("empty path for the file to write");
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) {
    if (errno == ENOENT) return write_replacing(path, text);
    fail(path, std::string("cannot write: ") + std::strerror(errno));
  }
  if (S_ISLNK(st.st_mode)) {
    // Replace the file the link points at, not the link (as a shell's `>` would).
    namespace fs = std::filesystem;
    fs::path target = path;
    std::error_code ec;
    for (int hops = 0; fs::is_symlink(fs::symlink_status(target, ec)); ++hops) {
      if (hops == 40) fail(path, "too many levels of symbolic links");
      const fs::path next = fs::read_symlink(target, ec);
      if (ec) fail(path, "cannot read the symbolic link: " + ec.message());
      target = (next.is_absolute() ? next : target.parent_path() / next).lexically_normal();
    }
    if (::lstat(target.c_str(), &st) != 0) {
      if (errno == ENOENT) return write_replacing(target.string(), text);
      fail(path, "cannot write its target " + target.string() + ": " + std::strerror(errno));
    }
    if (S_ISREG(st.st_mode)) return write_replacing(target.string(), text);
    if (S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode))
      return write_through(target.string(), text, S_ISFIFO(st.st_mode));
    fail(path, "points at " + target.string() + ", which is not a regular file");
  }
  if (S_ISREG(st.st_mode)) return write_replacing(path, text);
  if (S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode))
    return write_through(path, text, S_ISFIFO(st.st_mode));
  fail(path, S_ISDIR(st.st_mode) ? "is a directory, not a file"
                                 : "is not a regular file (refusing to replace it)");
}

}  // namespace navenv
