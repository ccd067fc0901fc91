// navenv/util/number.hpp: numbers a user typed, read as Python's float() and int() read decimals.
#include <catch2/catch.hpp>

#include <cstdint>
#include <limits>

#include "navenv/util/number.hpp"

using navenv::parse_decimal;
using navenv::parse_decimal_float;
using navenv::parse_whole;

TEST_CASE("parse_decimal: finite decimals only") {
  CHECK(parse_decimal("1") == 1.0);
  CHECK(parse_decimal("-0.5") == -0.5);
  CHECK(parse_decimal("+2e-3") == 2e-3);
  CHECK(parse_decimal(".5") == 0.5);
  CHECK(parse_decimal("1e-400") == 0.0);  // underflow is 0, as in Python
  CHECK(parse_decimal("0.1") == 0.1);     // the same double strtod gives
  for (const char* bad : {"", "0x10", "0x1p3", "inf", "-inf", "nan", "infinity", " 1", "1 ", "1e",
                          "1e400", "-1e400", "+", "-", "--1", "+-1", "1,5", "abc"}) {
    CAPTURE(bad);
    CHECK_FALSE(parse_decimal(bad));
  }
}

TEST_CASE("parse_decimal_float: what a float32 holds") {
  CHECK(parse_decimal_float("3.4e38") == 3.4e38);
  CHECK(parse_decimal_float("-2.5") == -2.5);
  CHECK_FALSE(parse_decimal_float("1e39"));
  CHECK_FALSE(parse_decimal_float("-1e39"));
  CHECK_FALSE(parse_decimal_float("0x10"));
}

TEST_CASE("parse_whole: decimal, no leading zeros, within the type") {
  CHECK(parse_whole<int>("0") == 0);
  CHECK(parse_whole<int>("-12") == -12);
  CHECK(parse_whole<std::uint64_t>("18446744073709551615") ==
        std::numeric_limits<std::uint64_t>::max());
  CHECK_FALSE(parse_whole<std::uint64_t>("18446744073709551616"));
  CHECK_FALSE(parse_whole<std::uint64_t>("-1"));
  CHECK_FALSE(parse_whole<int>("2147483648"));
  CHECK_FALSE(parse_whole<int>("010"));
  CHECK_FALSE(parse_whole<int>("0x10"));
  CHECK_FALSE(parse_whole<int>("+1"));
  CHECK_FALSE(parse_whole<int>("1.0"));
  CHECK_FALSE(parse_whole<int>("1e3"));
  CHECK_FALSE(parse_whole<int>(""));
  CHECK_FALSE(parse_whole<int>("-"));
}
