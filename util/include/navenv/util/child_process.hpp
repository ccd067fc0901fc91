#pragma once
// A child process (fork + exec) owned by one object: the programs' spawned servers and the tests'
// real processes.

#include <sys/types.h>

#include <chrono>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "navenv/util/process_owner.hpp"

namespace navenv {

/// How a child ended: the status waitpid() reported.
struct ExitStatus {
  int wait_status = 0;

  /// True if the child called exit(); exit_status() is then its status.
  bool exited() const;
  int exit_status() const;
  /// True if a signal ended the child; signal() is then that signal.
  bool signaled() const;
  int signal() const;
  /// The shell's convention: the exit status, or 128 + the signal.
  int code() const;
  /// "exited with status N" or "was killed by signal NAME" (strsignal's name, e.g. "Killed").
  std::string text() const;
};

/// Where the child's output goes and how it is grouped.
struct SpawnOptions {
  /// The child's stdout and stderr both go to this file (created if missing); none: inherited.
  std::optional<std::string> log_file;
  /// Truncate log_file instead of appending to it.
  bool truncate_log = false;
  /// Put the child in a process group of its own, so a terminal's Ctrl-C reaches only the
  /// parent (which then stops the child itself).
  bool own_process_group = false;
};

/// A running child process, stopped when this is destroyed (move-only).
///
/// The child gets SIGTERM when the thread that spawned it ends (PR_SET_PDEATHSIG), and exits at
/// once if that parent already died before the request took effect, so it never outlives its
/// parent, even one that is SIGKILLed. Spawn from a thread that lives as long as the child
/// (the main thread). The child is the spawning process's: in a fork()ed copy of that process
/// (ProcessOwner) every call but pid() throws std::logic_error and the destructor does nothing,
/// so a forked copy never signals or reaps its parent's child.
class ChildProcess {
 public:
  /// No process.
  ChildProcess() noexcept = default;
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;
  ChildProcess(ChildProcess&& o) noexcept;
  ChildProcess& operator=(ChildProcess&& o) noexcept;
  /// stop() if the child has not been reaped yet.
  ~ChildProcess();

  /// Starts `binary` (a path, not searched in PATH) with argv {binary, args...} and this
  /// process's environment. Throws std::runtime_error naming the binary if the log file cannot
  /// be opened or the binary cannot be started (fork or exec failed).
  static ChildProcess spawn(const std::string& binary, const std::vector<std::string>& args,
                            const SpawnOptions& options = {});

  /// The child's pid (kept after it was reaped); -1 if there is no process.
  pid_t pid() const noexcept { return pid_; }
  /// True if a child was spawned and has not been seen to end.
  bool running();
  /// How the child ended, reaping it; none while it runs (or if there is no process).
  std::optional<ExitStatus> try_wait();
  /// try_wait() until the child ends or `timeout` passes. `interrupt`, if set, is called every
  /// 5 ms of the wait and may throw to give it up (Ctrl-C in Python).
  std::optional<ExitStatus> wait_for(std::chrono::milliseconds timeout,
                                     const std::function<void()>& interrupt = {});
  /// Blocks until the child ends. Throws std::logic_error if there is no process.
  ExitStatus wait();
  /// Sends `sig` to the child (nothing once it was reaped).
  void signal(int sig) const;
  /// SIGTERM, then SIGKILL if the child still runs after `timeout`; returns how it ended (at
  /// once if it already had). Throws std::logic_error if there is no process. If `interrupt`
  /// (called as in wait_for) throws, the child is SIGKILLed and reaped before the exception goes
  /// on: no child is left behind.
  ExitStatus stop(std::chrono::milliseconds timeout = std::chrono::seconds(5),
                  const std::function<void()>& interrupt = {});
  /// True in the process that spawned the child (not in a fork()ed copy of it).
  bool owned() const noexcept { return owner_.here(); }

 private:
  void check_owner() const;

  pid_t pid_ = -1;
  ProcessOwner owner_;
  std::optional<ExitStatus> status_;  // set once reaped
};

/// The folder of the running program (/proc/self/exe): where its sibling programs, such as
/// navenv-server beside navenv-train, are found.
std::string program_dir();

}  // namespace navenv
