// navenv/util/cli.hpp: every number, path and CPU option is checked by one validator that
// accepts exactly what converts without loss; a usage error exits 2.
#include <catch2/catch.hpp>

#include <chrono>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "navenv/util/cli.hpp"
#include "navenv/util/cpus.hpp"

namespace {

// Parses `args` (after the program name) with the app; returns navenv::cli::parse's code
// (-1: go on).
int parse(CLI::App& app, std::vector<std::string> args) {
  std::vector<char*> argv{const_cast<char*>("prog")};
  for (auto& a : args) argv.push_back(a.data());
  const auto rc = navenv::cli::parse(app, static_cast<int>(argv.size()), argv.data());
  return rc ? *rc : -1;
}

}  // namespace

TEST_CASE("a seed of 2^64 or more is refused, not clamped to 2^64 - 1") {
  for (const char* bad : {"18446744073709551616", "99999999999999999999999", "-1", "1.5", "1e3",
                          "0x10", "010", "+1", " 1", ""}) {
    CAPTURE(bad);
    CLI::App app;
    std::uint64_t seed = 7;
    app.add_option("--seed", seed)->check(navenv::cli::unsigned_integer());
    CHECK(parse(app, {"--seed", bad}) == 2);
  }
  CLI::App app;
  std::uint64_t seed = 0;
  app.add_option("--seed", seed)->check(navenv::cli::unsigned_integer());
  REQUIRE(parse(app, {"--seed", "18446744073709551615"}) == -1);
  CHECK(seed == std::numeric_limits<std::uint64_t>::max());
  CHECK(parse(app, {"--seed", "0"}) == -1);
  CHECK(seed == 0);
}

TEST_CASE("integer options: the range of the option, decimal only") {
  const auto ok = [](const std::string& v, int lo, int hi) {
    CLI::App app;
    int x = 0;
    app.add_option("--n", x)->check(navenv::cli::integer(lo, hi));
    return parse(app, {"--n", v}) == -1;
  };
  CHECK(ok("1", 1, 10));
  CHECK(ok("10", 1, 10));
  CHECK(ok("-3", -5, 5));
  CHECK_FALSE(ok("0", 1, 10));
  CHECK_FALSE(ok("11", 1, 10));
  CHECK_FALSE(ok("99999999999", 1, 1 << 20));  // beyond int: no wrap, no clamp
  CHECK_FALSE(ok("0x10", 1, 100));             // C reads 16
  CHECK_FALSE(ok("010", 1, 100));              // C reads 8
  CHECK_FALSE(ok("5.0", 1, 10));
  CHECK_FALSE(ok("nan", 1, 10));
  // The message names the option and the range.
  CLI::App app;
  long long steps = 0;
  app.add_option("--steps", steps)->check(navenv::cli::integer(1LL, 1LL << 40));
  try {
    app.parse(std::vector<std::string>{"9223372036854775808", "--steps"});  // CLI11: reversed
    FAIL("no error");
  } catch (const CLI::ValidationError& e) {
    CHECK_THAT(e.what(), Catch::Contains("--steps") &&
                             Catch::Contains("expected a whole number in [1, 1099511627776], got "
                                             "'9223372036854775808'"));
  }
}

TEST_CASE("real options refuse hex, inf, nan and spaces") {
  const auto ok = [](const std::string& v) {
    CLI::App app;
    double x = 0;
    app.add_option("--x", x)->check(navenv::cli::positive());
    return parse(app, {"--x", v}) == -1;
  };
  CHECK(ok("1.5"));
  CHECK(ok("2e-3"));
  CHECK_FALSE(ok("0x10"));
  CHECK_FALSE(ok("0x1p3"));
  CHECK_FALSE(ok("inf"));
  CHECK_FALSE(ok("nan"));
  CHECK_FALSE(ok(" 1"));
  CHECK_FALSE(ok("1e400"));
}

TEST_CASE("an empty path is refused: an unset variable is not the current directory") {
  CLI::App app;
  std::string out;
  app.add_option("--out", out)->check(navenv::cli::non_empty_path());
  try {
    app.parse(std::vector<std::string>{"", "--out"});  // CLI11: reversed
    FAIL("no error");
  } catch (const CLI::ValidationError& e) {
    CHECK(std::string(e.what()) == "--out: empty path");
  }
  CHECK(parse(app, {"--out", "runs/x"}) == -1);
  CHECK(out == "runs/x");
}

TEST_CASE("--cpu takes a CPU this process may run on; -1 only where it means no pinning") {
  const std::vector<int> cpus = navenv::allowed_cpus();
  REQUIRE_FALSE(cpus.empty());
  const auto code = [](const std::string& v, bool minus_one) {
    CLI::App app;
    int cpu = -1;
    app.add_option("--cpu", cpu)->check(navenv::cli::cpu(minus_one));
    return parse(app, {"--cpu", v});
  };
  CHECK(code(std::to_string(cpus.front()), false) == -1);
  CHECK(code(std::to_string(cpus.back()), true) == -1);
  CHECK(code("-1", true) == -1);
  CHECK(code("-1", false) == 2);
  CHECK(code("-5", true) == 2);
  CHECK(code(std::to_string(cpus.back() + 1), true) == 2);
  CHECK(code("99999", false) == 2);
  CLI::App app;
  int cpu = -1;
  app.add_option("--cpu", cpu)->check(navenv::cli::cpu(true));
  try {
    app.parse(std::vector<std::string>{"-5", "--cpu"});  // CLI11: reversed
    FAIL("no error");
  } catch (const CLI::ValidationError& e) {
    CHECK_THAT(e.what(),
               Catch::Contains("--cpu: expected one of the CPUs this process may run on (" +
                               navenv::cpu_list_text(cpus) + ") or -1 (no pinning), got '-5'"));
  }
  CHECK(navenv::cpu_list_text({0, 1, 2, 5, 7, 8}) == "0-2,5,7-8");
  CHECK(navenv::cpu_list_text({3}) == "3");
}

TEST_CASE("a timeout option takes (0, 1e6] seconds, as the Python functions do") {
  const auto code = [](const std::string& v) {
    CLI::App app;
    double t = 5;
    app.add_option("--connect-timeout", t)
        ->check(navenv::cli::timeout_seconds("--connect-timeout"));
    return parse(app, {"--connect-timeout", v});
  };
  CHECK(code("0.5") == -1);
  CHECK(code("1e6") == -1);
  for (const char* bad : {"0", "-1", "nan", "inf", "1e7", "abc", "0x10", ""}) {
    CAPTURE(bad);
    CHECK(code(bad) == 2);
  }
  CHECK(navenv::timeout_from_seconds("t", 0.0005) == std::chrono::milliseconds(1));
}
