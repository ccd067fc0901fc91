#pragma once
/// @file timeout.hpp
/// Timeouts given in seconds by a user (Python's connect and spawn_server, navenv-random-agent's
/// --connect-timeout through navenv::cli::timeout_seconds): one rule for what is accepted.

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

/// Whether `seconds` is a timeout navenv takes: in (0, kMaxTimeoutSeconds], so not NaN.
inline bool timeout_ok(double seconds) { return seconds > 0 && seconds <= kMaxTimeoutSeconds; }

/// The refusal of a timeout: "WHAT must be a number of seconds in (0, 1e6], got GOT".
inline std::string timeout_error(const std::string& what, const std::string& got) {
  return what + " must be a number of seconds in (0, 1e6], got " + got;
}

/// `seconds` as milliseconds (at least 1); throws std::invalid_argument with timeout_error for
/// NaN, infinities, zero, negatives and beyond the bound.
inline std::chrono::milliseconds timeout_from_seconds(const std::string& what, double seconds) {
  if (!timeout_ok(seconds)) {
    char got[32];
    std::snprintf(got, sizeof got, "%g", seconds);
    throw std::invalid_argument(timeout_error(what, got));
  }
  const auto ms = static_cast<std::int64_t>(std::ceil(seconds * 1000.0));
  return std::chrono::milliseconds(ms);
}

}  // namespace navenv
