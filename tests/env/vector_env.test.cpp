// The vector env: groups, same-step autoreset, refused actions, task order, determinism.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <vector>

#include "navenv/env/vector_env.hpp"
#include "navenv/util/fnv1a.hpp"
#include "scenes.hpp"

using namespace navenv;

namespace {

std::unique_ptr<Scenario> safety() {
  return test::make_scenario(nlohmann::json::parse(test::kSafetyScene));
}

// Deterministic "random" actions, a little beyond the bounds now and then.
std::vector<float> action_table(int steps, int envs) {
  Rng rng(12345);
  std::vector<float> a(static_cast<std::size_t>(steps) * envs * 2);
  for (std::size_t i = 0; i < a.size(); i += 2) {
    a[i] = static_cast<float>(rng.uniform(-5.5, 5.5));
    a[i + 1] = static_cast<float>(rng.uniform(-0.3, 0.3));
  }
  return a;
}

struct Hasher : Fnv1a {
  void add(const void* p, std::size_t n) { bytes(p, n); }
  template <class T>
  void add(const std::vector<T>& v, std::size_t first, std::size_t count, std::size_t width = 1) {
    add(v.data() + first * width, count * width * sizeof(T));
  }
};

// Per-env streams of every output byte: hash[e] depends only on env e's own history.
std::vector<std::uint64_t> rollout_hashes(int num_envs, const std::vector<int>& groups, int steps,
                                          std::uint64_t seed = 7) {
  auto sc = safety();
  VecEnv env(*sc, {num_envs, Split::train, TaskOrder::random, seed});
  const int d = sc->obs_dim();
  std::vector<Hasher> h(num_envs);
  const auto table = action_table(steps, 16);
  StepBuffers buf(num_envs, d);
  auto record = [&](int first, int count, StepBuffers& b, bool stepped) {
    for (int i = 0; i < count; ++i) {
      Hasher& x = h[first + i];
      x.add(b.obs, i, 1, d);
      x.add(&b.reward[i], sizeof(float));
      x.add(&b.cost[i], sizeof(float));
      x.add(&b.terminated[i], 1);
      x.add(&b.truncated[i], 1);
      x.add(&b.env_id[i], 4);
      x.add(&b.task_id[i], 4);
      x.add(&b.next_task_id[i], 4);
      x.add(&b.elapsed_step[i], 4);
      x.add(&b.min_clearance[i], 4);
      x.add(&b.outcome[i], 1);
      if (stepped && (b.terminated[i] || b.truncated[i])) {
        x.add(b.final_obs, i, 1, d);
        x.add(&b.episode_return[i], 4);
        x.add(&b.episode_cost[i], 4);
        x.add(&b.episode_length[i], 4);
        x.add(&b.episode_min_clearance[i], 4);
      }
    }
  };
  StepBuffers all(num_envs, d);
  env.reset(0, num_envs, all.view());
  record(0, num_envs, all, false);
  std::vector<float> acts(static_cast<std::size_t>(num_envs) * 2);
  for (int t = 0; t < steps; ++t) {
    for (int e = 0; e < num_envs; ++e) {  // env e's action at step t: the same for any N
      acts[2 * e] = table[(static_cast<std::size_t>(t) * 16 + e % 16) * 2];
      acts[2 * e + 1] = table[(static_cast<std::size_t>(t) * 16 + e % 16) * 2 + 1];
    }
    int first = 0;
    for (int g : groups) {
      StepBuffers gb(g, d);
      env.step(first, g, acts.data() + 2 * first, gb.view());
      record(first, g, gb, true);
      first += g;
    }
    REQUIRE(first == num_envs);
  }
  std::vector<std::uint64_t> out;
  for (auto& x : h) out.push_back(x.h);
  return out;
}

}  // namespace

TEST_CASE("determinism: golden hash, the same for 1 env and for many envs in groups") {
  const auto all = rollout_hashes(16, {16}, 600);
  const auto grouped = rollout_hashes(16, {5, 7, 1, 3}, 600);
  CHECK(all == grouped);
  const auto single = rollout_hashes(1, {1}, 600);
  CHECK(single[0] == all[0]);
  CHECK(rollout_hashes(16, {16}, 600) == all);     // run to run
  CHECK(rollout_hashes(16, {16}, 600, 8) != all);  // the seed matters

  Hasher total;
  for (auto x : all) total.add(&x, sizeof x);
  // Pinned: any change to kinematics, lidar, reward, task draws or output layout changes it.
  // Update only with a reason stated in the commit.
  CHECK(total.h == 0xc83b15c1cf024f62ULL);
}

TEST_CASE("same-step autoreset keeps the final observation apart") {
  auto sc = safety();
  VecEnv env(*sc, {2, Split::train, TaskOrder::ordered, 0});
  StepBuffers b(2, sc->obs_dim());
  env.reset(0, 2, b.view());
  CHECK(b.task_id[0] == 0);
  CHECK(b.task_id[1] == 1);
  // Env 0: task 0 starts at x = 5 in the corridor; full throttle and hard left hits a block.
  const std::vector<float> acts = {5.0f, 0.26f, 0.0f, 0.0f};
  int steps = 0;
  for (; steps < 250; ++steps) {
    env.step(0, 2, acts.data(), b.view());
    if (b.terminated[0]) break;
  }
  REQUIRE(b.terminated[0]);
  CHECK(b.collision[0]);
  CHECK(b.outcome[0] == static_cast<std::uint8_t>(Outcome::collision));
  CHECK(b.episode_length[0] == steps + 1);
  CHECK(b.elapsed_step[0] == steps + 1);
  CHECK(b.task_id[0] == 0);
  CHECK(b.next_task_id[0] == 2);  // ordered: env 0 runs tasks 0, 2, 0, ...
  CHECK(env.state(0).elapsed == 0);
  CHECK(env.state(0).task == 2);
  // obs now holds the next episode's first frame; final_obs the last one of the finished episode.
  const float* fin = b.final_obs.data();
  const float* now = b.obs.data();
  CHECK(std::memcmp(fin, now, sizeof(float) * sc->obs_dim()) != 0);
  CHECK(now[39 + 6] == 0.0f);  // v = 0 at the start
  CHECK(now[39 + 8] == 0.0f);  // a_prev = 0 after reset
  CHECK(fin[39 + 8] == 5.0f);
  CHECK(b.episode_min_clearance[0] <= 0.0f);
  CHECK(b.episode_cost[0] > 0.0f);
  // Env 1 stood still and is still running.
  CHECK_FALSE(b.terminated[1]);
  CHECK(b.outcome[1] == 0);
}

TEST_CASE("a non-finite action is refused, naming the env, with no state change") {
  auto sc = safety();
  VecEnv a(*sc, {4, Split::train, TaskOrder::random, 3});
  VecEnv b(*sc, {4, Split::train, TaskOrder::random, 3});
  StepBuffers ba(4, sc->obs_dim()), bb(4, sc->obs_dim());
  a.reset(0, 4, ba.view());
  b.reset(0, 4, bb.view());
  std::vector<float> good(8, 1.0f), bad = good;
  bad[5] = std::nanf("");
  CHECK_THROWS_WITH(a.step(0, 4, bad.data(), ba.view()),
                    Catch::Contains("env 2") && Catch::Contains("non-finite"));
  bad[5] = INFINITY;
  CHECK_THROWS_WITH(a.step(0, 4, bad.data(), ba.view()), Catch::Contains("env 2"));
  for (int t = 0; t < 20; ++t) {
    a.step(0, 4, good.data(), ba.view());
    b.step(0, 4, good.data(), bb.view());
  }
  CHECK(ba.obs == bb.obs);
  CHECK_THROWS_WITH(a.step(3, 2, good.data(), ba.view()), Catch::Contains("outside [0, 4)"));
}

TEST_CASE("task choice") {
  auto sc = safety();
  SECTION("ordered: each env walks the split with stride N") {
    VecEnv env(*sc, {3, Split::train, TaskOrder::ordered, 0});
    StepBuffers b(3, sc->obs_dim());
    env.reset(0, 3, b.view());
    CHECK(b.task_id == std::vector<std::int32_t>{0, 1, 2});
    env.reset(0, 3, b.view());
    CHECK(b.task_id == std::vector<std::int32_t>{3, 0, 1});  // (i + j N) mod 4
  }
  SECTION("random: uniform over the split, per env stream") {
    VecEnv env(*sc, {1, Split::train, TaskOrder::random, 11});
    StepBuffers b(1, sc->obs_dim());
    std::vector<int> counts(4, 0);
    for (int i = 0; i < 4000; ++i) {
      env.reset(0, 1, b.view());
      ++counts[b.task_id[0]];
    }
    for (int c : counts) CHECK(c > 850);
  }
  SECTION("an empty split is refused") {
    auto j = test::one_task_scene("[]", test::state_at_centre(0, 0),
                                  R"({"x": 5, "y": 0, "theta": 0, "v": 0, "gamma": 0})");
    auto s = test::make_scenario(j);
    CHECK_THROWS_WITH(VecEnv(*s, {1, Split::val, TaskOrder::ordered, 0}),
                      Catch::Contains("split val is empty"));
  }
  SECTION("set_next_task") {
    VecEnv env(*sc, {2, Split::val, TaskOrder::random, 0});
    StepBuffers b(2, sc->obs_dim());
    env.set_next_task(1, 0);
    env.reset(0, 2, b.view());
    CHECK(b.task_id[1] == 0);
    CHECK_THROWS(env.set_next_task(0, 1));
  }
}

TEST_CASE("reseed gives a range the streams of a VecEnv built with that seed") {
  auto sc = safety();
  const int n = 6, d = sc->obs_dim();
  // `used` and `twin` share a history (a forced task, autoresets); then only `used` reseeds
  // envs [2, 5) with seed 9: those match a fresh VecEnv with seed 9, the others match `twin`.
  VecEnv used(*sc, {n, Split::train, TaskOrder::random, 1});
  VecEnv twin(*sc, {n, Split::train, TaskOrder::random, 1});
  StepBuffers bu(n, d), bt(n, d), bf(n, d);
  std::vector<float> acts(static_cast<std::size_t>(n) * 2, 1.0f);
  for (VecEnv* v : {&used, &twin}) {
    v->set_next_task(3, 2);
    v->reset(0, n, bu.view());
    for (int t = 0; t < 300; ++t) v->step(0, n, acts.data(), bu.view());
  }
  used.set_next_task(4, 1);  // dropped by the reseed
  used.reseed(2, 3, 9);
  VecEnv fresh(*sc, {n, Split::train, TaskOrder::random, 9});
  used.reset(0, n, bu.view());
  twin.reset(0, n, bt.view());
  fresh.reset(0, n, bf.view());
  auto same_row = [&](const StepBuffers& a, const StepBuffers& b, int e) {
    return a.next_task_id[e] == b.next_task_id[e] &&
           std::memcmp(&a.obs[static_cast<std::size_t>(e) * d],
                       &b.obs[static_cast<std::size_t>(e) * d], sizeof(float) * d) == 0;
  };
  bool fresh_differs = false;  // seed 9's streams are not seed 1's
  for (int t = 0; t < 400; ++t) {
    for (int e = 0; e < n; ++e) {
      const bool reseeded = e >= 2 && e < 5;
      REQUIRE(same_row(bu, reseeded ? bf : bt, e));
      if (reseeded && !same_row(bt, bf, e)) fresh_differs = true;
    }
    used.step(0, n, acts.data(), bu.view());
    twin.step(0, n, acts.data(), bt.view());
    fresh.step(0, n, acts.data(), bf.view());
  }
  CHECK(fresh_differs);
  CHECK(used.config().seed == 1);
  CHECK_THROWS_WITH(used.reseed(5, 2, 0), Catch::Contains("outside [0, 6)"));
}
