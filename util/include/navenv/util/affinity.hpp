#pragma once
/// @file affinity.hpp
/// CPU pinning for the programs' `--cpu K` options.

#include <sched.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string>

#include "navenv/util/cpus.hpp"

namespace navenv {

/// Pins the calling thread (not its process) to CPU `cpu`; a negative `cpu` leaves it free.
/// Threads started earlier keep their own affinity, threads started later inherit this one.
/// Throws std::runtime_error naming the CPU when the kernel refuses (no such CPU, not allowed).
inline void pin_this_thread(int cpu) {
  if (cpu < 0) return;
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  if (sched_setaffinity(0, sizeof set, &set) != 0)
    throw std::runtime_error(
        "--cpu " + std::to_string(cpu) + ": sched_setaffinity failed: " + std::strerror(errno) +
        " (this process may run on CPUs " + cpu_list_text(allowed_cpus()) + ")");
}

}  // namespace navenv
