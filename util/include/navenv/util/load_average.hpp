#pragma once
/// @file load_average.hpp
/// The machine's 1-minute load average, which the benchmarks record beside every figure.

#include <cstdio>

namespace navenv {

/// First field of /proc/loadavg; 0 where it cannot be read.
inline double load_average() {
  double l = 0;
  if (std::FILE* f = std::fopen("/proc/loadavg", "re")) {
    if (std::fscanf(f, "%lf", &l) != 1) l = 0;
    std::fclose(f);
  }
  return l;
}

}  // namespace navenv
