#pragma once
/// @file cpus.hpp
/// The CPUs this process may run on (its affinity mask, which taskset, cgroups or a scheduler
/// may have narrowed), for checking a `--cpu K` before pinning to it.

#include <sched.h>

#include <string>
#include <vector>

namespace navenv {

/// The CPUs of the calling thread's affinity mask, ascending ({0} if the kernel will not say).
inline std::vector<int> allowed_cpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  std::vector<int> cpus;
  if (sched_getaffinity(0, sizeof set, &set) != 0) return {0};
  for (int c = 0; c < CPU_SETSIZE; ++c)
    if (CPU_ISSET(c, &set)) cpus.push_back(c);
  return cpus.empty() ? std::vector<int>{0} : cpus;
}

/// CPU lists as the kernel prints them ("0-3,6"), for messages.
inline std::string cpu_list_text(const std::vector<int>& cpus) {
  std::string s;
  for (std::size_t i = 0; i < cpus.size();) {
    std::size_t j = i;
    while (j + 1 < cpus.size() && cpus[j + 1] == cpus[j] + 1) ++j;
    // Appended piecewise: `"," + std::to_string(...)` trips GCC 12's -Wrestrict at -O3.
    if (!s.empty()) s += ',';
    s += std::to_string(cpus[i]);
    if (j > i) {
      s += '-';
      s += std::to_string(cpus[j]);
    }
    i = j + 1;
  }
  return s;
}

/// Whether `cpu` is one of allowed_cpus().
inline bool cpu_allowed(int cpu) {
  for (int c : allowed_cpus())
    if (c == cpu) return true;
  return false;
}

}  // namespace navenv
