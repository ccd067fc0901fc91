#pragma once
/// @file number.hpp
/// Numbers a user typed (command-line values, CSV cells), read strictly and the way Python's
/// float() and int() read decimal text: the whole string, decimal only. C's strtod and strtoull
/// (which CLI11 uses) also take "0x10", "inf", "nan", leading spaces, "010" as octal 8, and clamp
/// 2^64 to 2^64 - 1; none of that gets through here.

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <type_traits>

namespace navenv {

/// A finite decimal number: "1", "-0.5", "+2e-3", ".5", "1e-400" (0). std::nullopt for anything
/// else: empty, hex, inf, nan, spaces, trailing text, beyond the range of a double.
inline std::optional<double> parse_decimal(std::string_view s) {
  // One sign at most: Python's float() refuses "+-1".
  if (!s.empty() && s.front() == '+') {
    s.remove_prefix(1);
    if (!s.empty() && s.front() == '-') return std::nullopt;
  }
  // from_chars takes "inf" and "nan" but no hex in the general format; a digit or '.' first
  // leaves only decimals.
  if (s.empty() ||
      !(s.front() == '-' || s.front() == '.' || (s.front() >= '0' && s.front() <= '9')))
    return std::nullopt;
  if (s.front() == '-' && (s.size() == 1 || !(s[1] == '.' || (s[1] >= '0' && s[1] <= '9'))))
    return std::nullopt;
  double v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (end != s.data() + s.size()) return std::nullopt;
  if (ec == std::errc::result_out_of_range) {
    // The syntax is a decimal's: strtod tells an underflow (0 or a denormal) from an overflow.
    const std::string copy(s);
    v = std::strtod(copy.c_str(), nullptr);
  } else if (ec != std::errc()) {
    return std::nullopt;
  }
  if (!std::isfinite(v)) return std::nullopt;
  return v;
}

/// parse_decimal's numbers that stay finite as a float32 (|x| up to about 3.4e38): what a
/// float32 action or observation can hold (Python's env refuses 1e39 as a non-finite action).
inline std::optional<double> parse_decimal_float(std::string_view s) {
  const auto v = parse_decimal(s);
  if (!v || !std::isfinite(static_cast<float>(*v))) return std::nullopt;
  return v;
}

/// A whole decimal number that fits T: "12", "-3" (signed T only), "0". std::nullopt for a sign
/// T cannot hold, '+', leading zeros ("010", octal to C), hex, fractions, exponents, spaces, or
/// a value outside T.
template <class T>
std::optional<T> parse_whole(std::string_view s) {
  static_assert(std::is_integral_v<T> && !std::is_same_v<T, bool>);
  const std::string_view digits = !s.empty() && s.front() == '-' ? s.substr(1) : s;
  if (digits.empty() || digits.find_first_not_of("0123456789") != std::string_view::npos)
    return std::nullopt;
  if (digits.size() > 1 && digits.front() == '0') return std::nullopt;
  T v{};
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size()) return std::nullopt;
  return v;
}

}  // namespace navenv
