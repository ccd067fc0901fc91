#pragma once
/// @file cli.hpp
/// Command-line conventions shared by the programs (CLI11, header only): every usage error
/// exits 2, and validators with short messages that also refuse NaN and negative seeds
/// (CLI11's PositiveNumber lets NaN through and prints its bound as a 300-digit number).

#include <cmath>
#include <cstdio>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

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
inline std::optional<double> number(const std::string& s) {
  try {
    std::size_t used = 0;
    const double v = std::stod(s, &used);
    if (used != s.size()) return std::nullopt;
    return v;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}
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
        const auto v = detail::number(s);
        return v && std::isfinite(*v) && *v > 0 ? ""
                                                : "expected a finite number > 0, got '" + s + "'";
      },
      "POSITIVE", "positive");
}

/// A finite number >= 0.
inline CLI::Validator non_negative() {
  return CLI::Validator(
      [](std::string& s) -> std::string {
        const auto v = detail::number(s);
        return v && std::isfinite(*v) && *v >= 0 ? ""
                                                 : "expected a finite number >= 0, got '" + s + "'";
      },
      "NONNEGATIVE", "non_negative");
}

/// A finite number in [lo, hi]; the message prints the bounds with %g.
inline CLI::Validator range(double lo, double hi) {
  return CLI::Validator(
      [lo, hi](std::string& s) -> std::string {
        const auto v = detail::number(s);
        if (v && std::isfinite(*v) && *v >= lo && *v <= hi) return "";
        return "expected a number in [" + detail::g(lo) + ", " + detail::g(hi) + "], got '" + s +
               "'";
      },
      "in [" + detail::g(lo) + ", " + detail::g(hi) + "]", "range");
}

/// Decimal digits only (a seed): "-1" is refused instead of wrapping to 2^64 - 1.
inline CLI::Validator unsigned_integer() {
  return CLI::Validator(
      [](std::string& s) -> std::string {
        const bool digits = !s.empty() && s.find_first_not_of("0123456789") == std::string::npos;
        return digits ? "" : "expected a whole number >= 0, got '" + s + "'";
      },
      "UINT", "unsigned_integer");
}

}  // namespace navenv::cli

/// In main(): parses with navenv::cli::parse and returns its exit code when there is one.
#define NAVENV_CLI_PARSE(app, argc, argv) \
  if (const auto navenv_cli_rc_ = ::navenv::cli::parse(app, argc, argv)) return *navenv_cli_rc_
