// No allocation in the step loop: VecEnv::step (with autoresets and frame stacking) is counted
// by a global operator new of this test executable.
#include <catch2/catch.hpp>

#include <atomic>
#include <cstdlib>
#include <new>

#include "navenv/env/vector_env.hpp"
#include "scenes.hpp"

namespace {
std::atomic<long> g_allocs{0};
std::atomic<bool> g_counting{false};

void* counted_alloc(std::size_t n) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocs.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
}  // namespace

// Every replaceable form, so that each new pairs with this file's delete (ASan checks that).
void* operator new(std::size_t n) { return counted_alloc(n); }
void* operator new[](std::size_t n) { return counted_alloc(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return counted_alloc(n);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept { return operator new(n, t); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }

TEST_CASE("VecEnv::step allocates nothing, autoresets included") {
  auto frame_stack = GENERATE(1, 3);
  auto reference_profile = GENERATE(false, true);  // env/configs/polamp.json's rows
  auto moving = GENERATE(false, true);      // every task with moving obstacles, and observing them
  if (moving && reference_profile) return;  // the profile refuses them
  navenv::EnvConfig cfg;
  if (reference_profile)
    cfg = navenv::load_env_config(std::string(NAVENV_SOURCE_DIR) + "/env/configs/polamp.json");
  cfg.episode.frame_stack = frame_stack;
  cfg.episode.max_episode_steps = 40;  // many truncations as well as collisions and goals
  auto scene = nlohmann::json::parse(navenv::test::kSafetyScene);
  if (moving) {
    navenv::test::add_movers(scene);
    cfg.episode.observe_moving = 2;
  }
  auto sc = navenv::test::make_scenario(scene, cfg);
  navenv::VecEnv env(*sc, {8, navenv::Split::train, navenv::TaskOrder::random, 5});
  navenv::StepBuffers b(8, sc->obs_dim());
  const navenv::StepOutputs out = b.view();
  navenv::Rng rng(9);
  std::vector<float> acts(2000 * 16);
  for (auto& a : acts) a = static_cast<float>(rng.uniform(-5.0, 5.0));
  env.reset(0, 8, out);

  long episodes = 0;
  g_allocs = 0;
  g_counting = true;
  for (int t = 0; t < 2000; ++t) {
    env.step(0, 5, acts.data() + t * 16, out);  // two groups, as the server steps them
    for (int i = 0; i < 5; ++i) episodes += b.outcome[i] != 0;
    navenv::StepOutputs rest = out;
    rest.obs += 5 * sc->obs_dim();
    rest.final_obs += 5 * sc->obs_dim();
    rest.reward += 5;
    rest.cost += 5;
    rest.terminated += 5;
    rest.truncated += 5;
    rest.env_id += 5;
    rest.task_id += 5;
    rest.elapsed_step += 5;
    rest.min_clearance += 5;
    rest.collision += 5;
    rest.goal_reached += 5;
    rest.over_speed += 5;
    rest.over_steer += 5;
    rest.episode_return += 5;
    rest.episode_cost += 5;
    rest.episode_length += 5;
    rest.outcome += 5;
    rest.episode_min_clearance += 5;
    rest.next_task_id += 5;
    env.step(5, 3, acts.data() + t * 16 + 10, rest);
  }
  g_counting = false;
  INFO("frame_stack " << frame_stack);
  CHECK(g_allocs.load() == 0);
  CHECK(episodes > 100);  // the autoreset path ran many times
}
