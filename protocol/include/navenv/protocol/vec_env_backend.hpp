#pragma once
/// @file vec_env_backend.hpp
/// The Backend navenv-server serves: a group's arrays in the segment -> VecEnv calls on its env
/// range. The VecEnv's output arrays point straight at the group's slots, so every result is
/// written once, where the learner reads it. Target navenv::vec_env_backend (one of the small
/// targets of protocol/ that link all of navenv::env).

#include <cstdint>
#include <utility>

#include "navenv/env/vector_env.hpp"
#include "navenv/protocol/server.hpp"
#include "navenv/protocol/worker_pool.hpp"

namespace navenv::protocol {

/// Serves a VecEnv: each request on a group becomes VecEnv calls on its env range.
class VecEnvBackend : public Backend {
 public:
  /// Serves `env` (which must outlive this) with `threads` threads splitting each group in
  /// disjoint env ranges; workers are pinned from CPU cpu + 1 on (none with cpu < 0).
  VecEnvBackend(VecEnv& env, int threads, int cpu);

  void reset(const GroupArrays& g) override;
  void reseed(const GroupArrays& g, std::uint64_t seed) override;
  void reset_some(const GroupArrays& g, const std::uint8_t* ops,
                  const std::uint64_t* seeds) override;
  /// With more than one thread the whole group's actions are checked before any range moves,
  /// so a refused step leaves every env as it was.
  void step(const GroupArrays& g) override;

 private:
  std::pair<int, int> slice(int count, int part) const;

  VecEnv& env_;
  WorkerPool pool_;
};

}  // namespace navenv::protocol
