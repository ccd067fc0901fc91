#include "navenv/util/run_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <utility>

#include <nlohmann/json.hpp>

#include "navenv/util/json_file.hpp"

namespace navenv {
namespace {

// The command line of this process, its arguments joined by spaces.
std::string own_command() {
  std::ifstream in("/proc/self/cmdline", std::ios::binary);
  std::string cmd((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  while (!cmd.empty() && cmd.back() == '\0') cmd.pop_back();
  for (char& c : cmd)
    if (c == '\0') c = ' ';
  return cmd;
}

std::string own_host() {
  char h[256] = {};
  return ::gethostname(h, sizeof h - 1) == 0 ? std::string(h) : std::string("?");
}

// Who holds the lock, from what it wrote into the file (it may not have written yet).
std::string holder_of(int fd, const std::string& path_of_lock) {
  std::string text(4096, '\0');
  const ssize_t n = ::pread(fd, text.data(), text.size(), 0);
  text.resize(n > 0 ? static_cast<std::size_t>(n) : 0);
  nlohmann::json j;
  try {
    j = parse_json_text(text, path_of_lock);
  } catch (const std::runtime_error&) {
  }
  if (!j.is_object() || !j.contains("pid")) return "a process that has not written its pid yet";
  std::string s = "pid " + j["pid"].dump();
  if (j.contains("host") && j["host"].is_string()) s += " on host " + j["host"].get<std::string>();
  if (j.contains("command") && j["command"].is_string())
    s += ": " + j["command"].get<std::string>();
  return s;
}

}  // namespace

RunLock::RunLock(const std::string& folder, const std::string& option) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(folder, ec);
  if (ec) throw std::runtime_error(option + " " + folder + ": cannot create it: " + ec.message());
  const std::string path = (fs::path(folder) / kFileName).string();
  // O_CLOEXEC: a spawned server must not keep the lock alive after its parent died.
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOCTTY, 0644);
  if (fd < 0)
    throw std::runtime_error(path + ": cannot open the run folder's lock: " + std::strerror(errno));
  int rc;
  while ((rc = ::flock(fd, LOCK_EX | LOCK_NB)) != 0 && errno == EINTR) {
  }
  if (rc != 0) {
    const int err = errno;
    const std::string who = err == EWOULDBLOCK ? holder_of(fd, path) : "";
    ::close(fd);
    if (err != EWOULDBLOCK)
      throw std::runtime_error(path + ": cannot lock the run folder: " + std::strerror(err));
    throw std::runtime_error(option + " " + folder + " is in use by another trainer (" + who +
                             "); wait for it to end or choose another " + option);
  }
  const std::string line =
      nlohmann::json{
          {"pid", static_cast<long>(::getpid())}, {"host", own_host()}, {"command", own_command()}}
          .dump() +
      "\n";
  // Best effort: the lock is what counts, the text only names its holder.
  [[maybe_unused]] const bool named =
      ::ftruncate(fd, 0) == 0 &&
      ::pwrite(fd, line.data(), line.size(), 0) == static_cast<ssize_t>(line.size());
  fd_ = fd;
  path_ = path;
}

RunLock::RunLock(RunLock&& o) noexcept : fd_(std::exchange(o.fd_, -1)), path_(std::move(o.path_)) {}

RunLock& RunLock::operator=(RunLock&& o) noexcept {
  if (this != &o) {
    RunLock old(std::move(*this));
    fd_ = std::exchange(o.fd_, -1);
    path_ = std::move(o.path_);
  }
  return *this;
}

RunLock::~RunLock() {
  if (fd_ >= 0) ::close(fd_);  // closing the only descriptor releases the flock
}

}  // namespace navenv
