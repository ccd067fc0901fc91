#pragma once
/// @file cli.hpp
/// Command-line conventions shared by the programs (CLI11, header only): every usage error
/// exits 2, and validators with short messages for every number, path and CPU an option takes.
/// CLI11's own conversions read "0x10" and "010" (octal) as numbers, clamp 2^64 to 2^64 - 1,
/// let NaN through PositiveNumber and print its bound as a 300-digit number; the validators
/// here read numbers with navenv/util/number.hpp instead, so what they accept converts exactly.

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <optional>
#include <string>
#include <type_traits>

#include <CLI/CLI.hpp>

#include "navenv/util/cpus.hpp"
#include "navenv/util/number.hpp"
#include "navenv/util/timeout.hpp"

namespace navenv::cli {

/// Parses argv. Returns the code to exit with: 0 after --help, 2 after a usage error (its
/// message on stderr); std::nullopt to go on.
inline std::optional<int> parse(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }
  return std::nullopt;
}

namespace detail {
inline std::string g(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}
}  // namespace detail

/// A finite number > 0.
inline CLI::Validator positive() {
  return CLI::Validator(
      [](std::string& s) -> std::string {
        const auto v = parse_decimal(s);
        return v && *v > 0 ? "" : "expected a finite number > 0, got '" + s + "'";
      },
      "POSITIVE", "positive");
}

/// A finite number >= 0.
inline CLI::Validator non_negative() {
  return CLI::Validator(
      [](std::string& s) -> std::string {
        const auto v = parse_decimal(s);
        return v && *v >= 0 ? "" : "expected a finite number >= 0, got '" + s + "'";
      },
      "NONNEGATIVE", "non_negative");
}

/// A finite number in [lo, hi]; the message prints the bounds with %g.
inline CLI::Validator range(double lo, double hi) {
  return CLI::Validator(
      [lo, hi](std::string& s) -> std::string {
        const auto v = parse_decimal(s);
        if (v && *v >= lo && *v <= hi) return "";
        return "expected a number in [" + detail::g(lo) + ", " + detail::g(hi) + "], got '" + s +
               "'";
      },
      "in [" + detail::g(lo) + ", " + detail::g(hi) + "]", "range");
}

/// A whole decimal number in [lo, hi] for an option of integer type T (the bounds are T's, so
/// the value converts exactly): "-1" is refused for an unsigned T instead of wrapping to
/// 2^64 - 1, 2^64 instead of clamping, "010" and "0x10" instead of being read as 8 and 16.
template <class T>
CLI::Validator integer(T lo, T hi) {
  static_assert(std::is_integral_v<T> && !std::is_same_v<T, bool>);
  const std::string bounds = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  return CLI::Validator(
      [lo, hi, bounds](std::string& s) -> std::string {
        const auto v = parse_whole<T>(s);
        if (v && *v >= lo && *v <= hi) return "";
        return "expected a whole number in " + bounds + ", got '" + s + "'";
      },
      "INT in " + bounds, "integer");
}

/// A timeout in seconds for option `name` (navenv/util/timeout.hpp: in (0, 1e6]).
inline CLI::Validator timeout_seconds(const std::string& name) {
  return CLI::Validator(
      [name](std::string& s) -> std::string {
        const auto v = parse_decimal(s);
        return v && timeout_ok(*v) ? "" : timeout_error(name, s);
      },
      "SECONDS in (0, 1e6]", "timeout_seconds");
}

/// Any whole number >= 0 that fits a uint64 (a seed).
inline CLI::Validator unsigned_integer() {
  return integer<std::uint64_t>(0, std::numeric_limits<std::uint64_t>::max());
}

/// A path: the empty string is refused (an unset shell variable must not mean the current
/// directory, or the defaults).
inline CLI::Validator non_empty_path() {
  return CLI::Validator([](std::string& s) -> std::string { return s.empty() ? "empty path" : ""; },
                        "PATH", "non_empty_path");
}

/// A CPU this process may run on (navenv/util/cpus.hpp), or -1 (no pinning) when
/// `minus_one_unpins`; the message names the CPUs allowed.
inline CLI::Validator cpu(bool minus_one_unpins) {
  return CLI::Validator(
      [minus_one_unpins](std::string& s) -> std::string {
        const auto v = parse_whole<int>(s);
        if (v && ((minus_one_unpins && *v == -1) || cpu_allowed(*v))) return "";
        return "expected one of the CPUs this process may run on (" +
               cpu_list_text(allowed_cpus()) + ")" +
               (minus_one_unpins ? " or -1 (no pinning)" : "") + ", got '" + s + "'";
      },
      minus_one_unpins ? "CPU or -1" : "CPU", "cpu");
}

}  // namespace navenv::cli

/// In main(): parses with navenv::cli::parse and returns its exit code when there is one.
#define NAVENV_CLI_PARSE(app, argc, argv) \
  if (const auto navenv_cli_rc_ = ::navenv::cli::parse(app, argc, argv)) return *navenv_cli_rc_
