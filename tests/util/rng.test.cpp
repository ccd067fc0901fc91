// Rng: same seed, same stream on every platform; ranges of uniform() and below().
#include <catch2/catch.hpp>

#include <cstdint>

#include "navenv/util/rng.hpp"

using navenv::Rng;

TEST_CASE("Rng is deterministic and its streams differ") {
  Rng a(42), b(42), c(42, 1);
  for (int i = 0; i < 100; ++i) {
    const std::uint64_t x = a.next();
    CHECK(x == b.next());
    CHECK(x != c.next());
  }
  // Pinned: the generator is part of the reproducibility contract (docs/env.md).
  CHECK(Rng(0).next() == 0x99ec5f36cb75f2b4ULL);
}

TEST_CASE("Rng ranges") {
  Rng r(7);
  for (int i = 0; i < 10000; ++i) {
    const double u = r.uniform();
    CHECK((u >= 0.0 && u < 1.0));
    CHECK(r.below(7) < 7u);
  }
}
