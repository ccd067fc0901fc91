#pragma once
/// @file process_owner.hpp
/// The process that made an object holding something of other processes (a server session, a
/// child process). A fork()ed child inherits a copy of the object, but the thing it holds is
/// still the parent's: the child's copy must neither use nor release it.

#include <unistd.h>

#include <stdexcept>
#include <string>

namespace navenv {

class ProcessOwner {
 public:
  /// Owned by the calling process.
  ProcessOwner() noexcept : pid_(static_cast<int>(::getpid())) {}

  int pid() const noexcept { return pid_; }
  /// True in the process that made this object, false in a fork()ed child of it.
  bool here() const noexcept { return static_cast<int>(::getpid()) == pid_; }
  /// Throws std::logic_error unless here(): "WHAT was made by pid P; a forked child (pid C)
  /// cannot use it: REMEDY".
  void check(const std::string& what, const std::string& remedy) const {
    if (!here())
      throw std::logic_error(what + " was made by pid " + std::to_string(pid_) +
                             "; a forked child (pid " + std::to_string(::getpid()) +
                             ") cannot use it: " + remedy);
  }

 private:
  int pid_;
};

}  // namespace navenv
