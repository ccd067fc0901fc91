#include "navenv/util/child_process.hpp"

#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <stdexcept>
#include <system_error>
#include <thread>

namespace navenv {

bool ExitStatus::exited() const { return WIFEXITED(wait_status); }
int ExitStatus::exit_status() const { return WEXITSTATUS(wait_status); }
bool ExitStatus::signaled() const { return WIFSIGNALED(wait_status); }
int ExitStatus::signal() const { return WTERMSIG(wait_status); }
int ExitStatus::code() const { return signaled() ? 128 + signal() : exit_status(); }

std::string ExitStatus::text() const {
  if (exited()) return "exited with status " + std::to_string(exit_status());
  if (signaled()) return std::string("was killed by signal ") + strsignal(signal());
  return "ended";
}

ChildProcess::ChildProcess(ChildProcess&& o) noexcept
    : pid_(o.pid_), owner_(o.owner_), status_(o.status_) {
  o.pid_ = -1;
  o.status_.reset();
}

ChildProcess& ChildProcess::operator=(ChildProcess&& o) noexcept {
  if (this != &o) {
    ChildProcess old(std::move(*this));  // stopped as it goes out of scope
    std::swap(pid_, o.pid_);
    std::swap(owner_, o.owner_);
    std::swap(status_, o.status_);
  }
  return *this;
}

ChildProcess::~ChildProcess() {
  if (pid_ <= 0 || status_ || !owner_.here()) return;  // a forked copy leaves it alone
  try {
    stop();
  } catch (...) {  // a destructor cannot report; the child is at least signalled
  }
}

ChildProcess ChildProcess::spawn(const std::string& binary, const std::vector<std::string>& args,
                                 const SpawnOptions& options) {
  // Everything the child needs is made before fork: between fork and exec only
  // async-signal-safe calls (the parent may have other threads).
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(binary.c_str()));
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  int fd = -1;
  if (options.log_file) {
    const int mode = options.truncate_log ? O_TRUNC : O_APPEND;
    fd = ::open(options.log_file->c_str(), O_WRONLY | O_CREAT | O_CLOEXEC | mode, 0644);
    if (fd < 0)
      throw std::runtime_error(*options.log_file + ": cannot open for the output of " + binary +
                               ": " + std::strerror(errno));
  }
  // The child reports a failed exec through this pipe; a successful exec closes it empty, so
  // when spawn returns the child runs `binary` (in its own group if asked).
  int report[2];
  if (::pipe2(report, O_CLOEXEC) != 0) {
    const int e = errno;
    if (fd >= 0) ::close(fd);
    throw std::runtime_error("cannot start " + binary + ": pipe: " + std::strerror(e));
  }
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int e = errno;
    if (fd >= 0) ::close(fd);
    ::close(report[0]);
    ::close(report[1]);
    throw std::runtime_error("cannot start " + binary + ": fork: " + std::strerror(e));
  }
  if (pid == 0) {
    if (options.own_process_group) ::setpgid(0, 0);
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(127);  // the parent died before the request took effect
    if (fd >= 0) {
      ::dup2(fd, 1);
      ::dup2(fd, 2);
    }
    ::execv(binary.c_str(), argv.data());
    const int e = errno;
    [[maybe_unused]] const ssize_t n = ::write(report[1], &e, sizeof e);
    ::_exit(127);
  }
  if (fd >= 0) ::close(fd);
  ::close(report[1]);
  int exec_errno = 0;
  ssize_t n = 0;
  do {
    n = ::read(report[0], &exec_errno, sizeof exec_errno);
  } while (n < 0 && errno == EINTR);
  ::close(report[0]);
  if (n == static_cast<ssize_t>(sizeof exec_errno)) {
    while (::waitpid(pid, nullptr, 0) < 0 && errno == EINTR) {
    }
    throw std::runtime_error("cannot start " + binary + ": " + std::strerror(exec_errno));
  }
  ChildProcess c;
  c.pid_ = pid;
  return c;
}

void ChildProcess::check_owner() const {
  if (pid_ > 0)
    owner_.check("child process " + std::to_string(pid_),
                 "only the process that spawned it may wait for, signal or stop it");
}

bool ChildProcess::running() { return pid_ > 0 && !try_wait(); }

std::optional<ExitStatus> ChildProcess::try_wait() {
  check_owner();
  if (status_ || pid_ <= 0) return status_;
  int status = 0;
  const pid_t r = ::waitpid(pid_, &status, WNOHANG);
  if (r == pid_) {
    status_ = ExitStatus{status};
  } else if (r < 0 && errno != EINTR) {
    throw std::system_error(errno, std::generic_category(),
                            "waitpid(" + std::to_string(pid_) + ")");
  }
  return status_;
}

std::optional<ExitStatus> ChildProcess::wait_for(std::chrono::milliseconds timeout,
                                                 const std::function<void()>& interrupt) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (true) {
    if (auto s = try_wait()) return s;
    if (pid_ <= 0 || std::chrono::steady_clock::now() >= end) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    if (interrupt) interrupt();
  }
}

ExitStatus ChildProcess::wait() {
  if (pid_ <= 0) throw std::logic_error("ChildProcess::wait: no process");
  check_owner();
  while (!status_) {
    int status = 0;
    const pid_t r = ::waitpid(pid_, &status, 0);
    if (r == pid_) {
      status_ = ExitStatus{status};
    } else if (r < 0 && errno != EINTR) {
      throw std::system_error(errno, std::generic_category(),
                              "waitpid(" + std::to_string(pid_) + ")");
    }
  }
  return *status_;
}

void ChildProcess::signal(int sig) const {
  check_owner();
  if (pid_ > 0 && !status_) ::kill(pid_, sig);
}

ExitStatus ChildProcess::stop(std::chrono::milliseconds timeout,
                              const std::function<void()>& interrupt) {
  if (pid_ <= 0) throw std::logic_error("ChildProcess::stop: no process");
  if (auto s = try_wait()) return *s;
  ::kill(pid_, SIGTERM);
  try {
    if (auto s = wait_for(timeout, interrupt)) return *s;
  } catch (...) {
    ::kill(pid_, SIGKILL);
    wait();
    throw;
  }
  ::kill(pid_, SIGKILL);
  return wait();
}

std::string program_dir() {
  char buf[4096];
  const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) throw std::runtime_error("cannot read /proc/self/exe");
  const std::string p(buf, static_cast<std::size_t>(n));
  return p.substr(0, p.rfind('/'));
}

}  // namespace navenv
