#pragma once
/// @file timeout.hpp
/// Timeouts given in seconds by a user (Python's connect and spawn_server, the programs'
/// --connect-timeout): one rule for what is accepted.

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>

namespace navenv {

/// The longest timeout accepted, in seconds (11.6 days): anything longer is a typo, and a wait
/// that long is ended by Ctrl-C, not by its timeout.
inline constexpr double kMaxTimeoutSeconds = 1e6;

/// `seconds` as milliseconds (at least 1); throws std::invalid_argument "WHAT must be a number
/// of seconds in (0, 1e6], got X" for NaN, infinities, zero, negatives and beyond the bound.
inline std::chrono::milliseconds timeout_from_seconds(const std::string& what, double seconds) {
  if (!(seconds > 0) || !(seconds <= kMaxTimeoutSeconds)) {
    char got[32];
    std::snprintf(got, sizeof got, "%g", seconds);
    throw std::invalid_argument(what + " must be a number of seconds in (0, 1e6], got " + got);
  }
  const auto ms = static_cast<std::int64_t>(std::ceil(seconds * 1000.0));
  return std::chrono::milliseconds(ms);
}

}  // namespace navenv
