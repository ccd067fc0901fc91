#pragma once
/// @file run_lock.hpp
/// One writer per run folder: an exclusive flock(2) on a lock file inside it, taken by every
/// trainer (navenv-train, learners/ppo_torch.py through navenv.agent) before it touches the
/// folder's files.

#include <string>

namespace navenv {

/// An exclusive lock on a folder, held while this object lives (move-only).
///
/// The lock is flock(2) on FOLDER/.navenv-lock: the kernel releases it when the holder dies,
/// however it dies (a SIGKILL leaves nothing stale behind), and its descriptor is O_CLOEXEC, so a
/// spawned child (navenv-server) never inherits it. The file stays after release; the holder
/// writes one JSON line into it (pid, host, command) that a refused process reports.
class RunLock {
 public:
  /// The lock file's name inside the folder.
  static constexpr const char* kFileName = ".navenv-lock";

  /// No lock.
  RunLock() noexcept = default;
  /// Creates `folder` if it is missing and takes its lock without waiting. Throws
  /// std::runtime_error "<option> FOLDER is in use by another trainer (pid P on host H: COMMAND);
  /// ..." if another process (or another RunLock of this one) holds it, or naming the lock file
  /// and the system's error if it cannot be created or locked. `option` names the folder in
  /// messages ("--out").
  explicit RunLock(const std::string& folder, const std::string& option = "--out");
  RunLock(const RunLock&) = delete;
  RunLock& operator=(const RunLock&) = delete;
  RunLock(RunLock&& o) noexcept;
  RunLock& operator=(RunLock&& o) noexcept;
  /// Releases the lock.
  ~RunLock();

  /// True while a lock is held.
  bool held() const noexcept { return fd_ >= 0; }
  /// The lock file's path ("" without a lock).
  const std::string& path() const noexcept { return path_; }

 private:
  int fd_ = -1;
  std::string path_;
};

}  // namespace navenv
