#include "navenv/agent/collective.hpp"

#include "navenv/util/rng.hpp"

namespace navenv::agent {

Collective& single_process() {
  static SingleProcess one;
  return one;
}

std::uint64_t rank_seed(std::uint64_t seed, int rank) {
  if (rank == 0) return seed;
  std::uint64_t s = seed ^ (static_cast<std::uint64_t>(rank) * 0x9E3779B97F4A7C15ULL);
  return navenv::splitmix64(s);
}

}  // namespace navenv::agent
