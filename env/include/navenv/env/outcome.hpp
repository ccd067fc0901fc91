#pragma once
/// @file outcome.hpp
/// How an episode ended, on its own so that the header-only users of the step fields (the
/// protocol, EpisodeStats) need none of the simulation.
#include <cstdint>

namespace navenv {

/// How an episode ended (spec section 7); none while it runs.
enum class Outcome : std::uint8_t { none = 0, success = 1, collision = 2, timeout = 3 };

}  // namespace navenv
