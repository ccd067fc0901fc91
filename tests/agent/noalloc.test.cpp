// The per-step loop allocates nothing: act, record, bootstrap and Policy::act_mean are run with
// every global operator new counted (after one warm-up rollout).
#include <catch2/catch.hpp>

#include <atomic>
#include <cstdlib>
#include <new>

#include "navenv/agent/learner.hpp"
#include "synthetic.hpp"

namespace {
std::atomic<long> g_allocs{0};
std::atomic<bool> g_counting{false};
}  // namespace

// AddressSanitizer owns operator new/delete (and checks that they match); counting there would
// mix its allocator with malloc. The count is checked in the builds without ASan.
#ifndef __SANITIZE_ADDRESS__
#define NAVENV_COUNT_ALLOCS 1

void* operator new(std::size_t n) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocs.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
// The replaced operator new takes its memory from malloc, so free is the matching release; GCC
// cannot see that after inlining and warns.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop
#endif

TEST_CASE("acting, recording and bootstrapping allocate nothing", "[learner][noalloc]") {
#ifndef NAVENV_COUNT_ALLOCS
  WARN("built with AddressSanitizer: allocations are not counted in this build");
  return;
#endif
  auto c = synthetic_config();
  c.lagrangian = navenv::agent::Lagrangian::pid;
  c.num_envs = 64;
  c.groups = 2;
  c.actor_hidden = {64, 64};
  c.critic_hidden = {64, 64};
  navenv::agent::Learner l(c, SyntheticEnv::obs_dim, {-2.0f}, {2.0f});
  SyntheticEnv env(c.num_envs, 1);
  iterate(l, env);  // warm-up
  const int g = c.num_envs / c.groups;
  std::vector<float> actions(static_cast<std::size_t>(c.num_envs));
  env.finished_costs.reserve(100000);
  g_allocs = 0;
  g_counting = true;
  for (int s = 0; s < c.rollout_steps; ++s)
    for (int first = 0; first < c.num_envs; first += g) {
      l.act(first, g, env.obs.data() + 3 * first, actions.data() + first);
      env.step(first, g, actions.data() + first);
      l.record(first, g, env.reward.data() + first, env.cost.data() + first,
               env.term.data() + first, env.trunc.data() + first, env.final_obs.data() + 3 * first);
    }
  for (int first = 0; first < c.num_envs; first += g)
    l.bootstrap(first, g, env.obs.data() + 3 * first);
  float a[64];
  l.policy.act_mean(env.obs.data(), 64, a);
  g_counting = false;
  CHECK(g_allocs.load() == 0);
  // The counter works: an allocation inside the window is seen.
  g_counting = true;
  auto* p = new std::vector<int>(10);
  g_counting = false;
  delete p;
  CHECK(g_allocs.load() >= 1);
}
