// FNV-1a 64: the published test vectors, and the incremental forms agree with the one-shot one.
#include <catch2/catch.hpp>

#include <cstdint>
#include <string>

#include "navenv/util/fnv1a.hpp"

using navenv::Fnv1a;
using navenv::fnv1a64;

static_assert(fnv1a64("") == 0xcbf29ce484222325ULL, "computed at compile time");

TEST_CASE("FNV-1a 64 test vectors") {
  CHECK(fnv1a64("") == 0xcbf29ce484222325ULL);
  CHECK(fnv1a64("a") == 0xaf63dc4c8601ec8cULL);
  CHECK(fnv1a64("foobar") == 0x85944171f73967e8ULL);
  CHECK(fnv1a64(std::string("\xff\x00", 2)) != fnv1a64("\xff"));  // every byte counts
}

TEST_CASE("incremental hashing equals hashing the concatenation") {
  Fnv1a f;
  f.text("foo");
  f.bytes("bar", 3);
  CHECK(f.h == fnv1a64("foobar"));

  Fnv1a n;
  n.num(0x0102030405060708ULL);  // native order: little-endian on every supported machine
  CHECK(n.h == fnv1a64(std::string("\x08\x07\x06\x05\x04\x03\x02\x01", 8)));
}
