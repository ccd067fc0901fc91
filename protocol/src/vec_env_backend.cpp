#include "navenv/protocol/vec_env_backend.hpp"

#include <algorithm>
#include <cstddef>

namespace navenv::protocol {

namespace {

StepOutputs outputs(const GroupArrays& g, int off) { return g.out.rows_from(off, g.obs_dim); }

}  // namespace

VecEnvBackend::VecEnvBackend(VecEnv& env, int threads, int cpu) : env_(env), pool_(threads, cpu) {}

void VecEnvBackend::reset(const GroupArrays& g) {
  pool_.run([&](int part) {
    const auto [off, n] = slice(g.count, part);
    if (n > 0) env_.reset(g.first + off, n, outputs(g, off));
  });
}

void VecEnvBackend::reseed(const GroupArrays& g, std::uint64_t seed) {
  env_.reseed(g.first, g.count, seed);
}

void VecEnvBackend::reset_some(const GroupArrays& g, const std::uint8_t* ops,
                               const std::uint64_t* seeds) {
  // The server checked every op, so no slice can refuse after another has reset.
  pool_.run([&](int part) {
    const auto [off, n] = slice(g.count, part);
    if (n > 0) env_.reset_some(g.first + off, n, ops + off, seeds + off, outputs(g, off));
  });
}

void VecEnvBackend::step(const GroupArrays& g) {
  // Refuse the whole group before any slice moves.
  if (pool_.size() > 1) env_.check_actions(g.first, g.count, g.actions);
  pool_.run([&](int part) {
    const auto [off, n] = slice(g.count, part);
    if (n > 0)
      env_.step(g.first + off, n, g.actions + static_cast<std::ptrdiff_t>(off) * g.action_dim,
                outputs(g, off));
  });
}

// Part `part` of `count` envs: an even split, the first count % threads parts one env longer.
std::pair<int, int> VecEnvBackend::slice(int count, int part) const {
  const int n = pool_.size(), base = count / n, extra = count % n;
  const int off = part * base + std::min(part, extra);
  return {off, base + (part < extra ? 1 : 0)};
}

}  // namespace navenv::protocol
