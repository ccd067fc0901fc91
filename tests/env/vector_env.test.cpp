// The vector env: groups, the autoreset modes, reset_some, refused actions and resets, task
// order and seeds, determinism.
#include <catch2/catch.hpp>

#include <algorithm>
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
  // Every step field, each row whole: the buffers are new each step, so the rows a step leaves
  // alone (final_obs and episode_* where no episode ended) hash as zeros.
  auto record = [&](int first, int count, StepBuffers& b) {
    for (int i = 0; i < count; ++i) {
      Hasher& x = h[first + i];
#define NAVENV_X(name, type, width, info, meaning) \
  x.add(b.name, i, 1, StepFieldWidth::width == StepFieldWidth::obs ? d : 1);
      NAVENV_STEP_FIELDS(NAVENV_X)
#undef NAVENV_X
    }
  };
  StepBuffers all(num_envs, d);
  env.reset(0, num_envs, all.view());
  record(0, num_envs, all);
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
      record(first, g, gb);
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
  CHECK(total.h == 0xd8b6e2726f897617ULL);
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

// ---- autoreset modes, reset_some, seed_env ---------------------------------------------------

namespace {

// Every step field of row i of `b`, as bytes (final_obs and episode_* too: with no episode end
// they keep what they held, so two runs that agree keep agreeing there).
std::vector<unsigned char> row_bytes(const StepBuffers& b, int i) {
  std::vector<unsigned char> out;
  auto put = [&](const auto& v, std::size_t width) {
    const auto* p = reinterpret_cast<const unsigned char*>(v.data() + i * width);
    out.insert(out.end(), p, p + width * sizeof(v[0]));
  };
  const auto d = static_cast<std::size_t>(b.obs_dim);
#define NAVENV_X(name, type, width, info, meaning) \
  put(b.name, StepFieldWidth::width == StepFieldWidth::obs ? d : 1);
  NAVENV_STEP_FIELDS(NAVENV_X)
#undef NAVENV_X
  return out;
}

bool same_obs(const StepBuffers& a, int i, const StepBuffers& b, int j) {
  const auto d = static_cast<std::size_t>(a.obs_dim);
  return std::memcmp(&a.obs[i * d], &b.obs[j * d], sizeof(float) * d) == 0;
}

// Fills every field of `b` with a value no step writes.
void fill_sentinels(StepBuffers& b) {
#define NAVENV_X(name, type, width, info, meaning) \
  std::fill(b.name.begin(), b.name.end(), static_cast<type>(77));
  NAVENV_STEP_FIELDS(NAVENV_X)
#undef NAVENV_X
}

// Drives env 0 (ordered, task 0) into a block: full throttle, hard left.
const std::vector<float> kCrash = {5.0f, 0.26f, 0.0f, 0.0f};

}  // namespace

TEST_CASE("next-step autoreset: the ending step keeps the last observation, the next one resets") {
  auto sc = safety();
  const int d = sc->obs_dim();
  VecEnv env(*sc, {2, Split::train, TaskOrder::ordered, 0, AutoresetMode::next_step});
  CHECK(env.config().autoreset == AutoresetMode::next_step);
  StepBuffers b(2, d);
  env.reset(0, 2, b.view());
  int steps = 0;
  for (; steps < 250; ++steps) {
    env.step(0, 2, kCrash.data(), b.view());
    if (b.terminated[0]) break;
    CHECK_FALSE(env.ended(0));
  }
  REQUIRE(b.terminated[0]);
  CHECK(env.ended(0));
  CHECK_FALSE(env.ended(1));
  CHECK(b.collision[0]);
  CHECK(b.outcome[0] == static_cast<std::uint8_t>(Outcome::collision));
  CHECK(b.episode_length[0] == steps + 1);
  CHECK(b.elapsed_step[0] == steps + 1);
  CHECK(b.episode_cost[0] > 0.0f);
  CHECK(b.episode_min_clearance[0] <= 0.0f);
  CHECK(b.task_id[0] == 0);
  CHECK(b.next_task_id[0] == 0);  // still the finished task: the reset comes later
  CHECK(env.state(0).task == 0);
  CHECK(std::memcmp(b.obs.data(), b.final_obs.data(), sizeof(float) * d) == 0);  // obs == final
  CHECK(b.obs[39 + 8] == 5.0f);                                                  // a_prev

  // The next step resets env 0 (its action, beyond the bounds, is ignored) and steps env 1.
  StepBuffers next(2, d);
  fill_sentinels(next);
  const std::vector<float> wild = {9.0f, -3.0f, 1.0f, 0.0f};
  env.step(0, 2, wild.data(), next.view());
  CHECK_FALSE(env.ended(0));
  CHECK(next.reward[0] == 0.0f);
  CHECK(next.cost[0] == 0.0f);
  CHECK(next.terminated[0] == 0);
  CHECK(next.truncated[0] == 0);
  CHECK(next.collision[0] == 0);
  CHECK(next.goal_reached[0] == 0);
  CHECK(next.over_speed[0] == 0);  // 9 > a_max would say 1 had it been stepped
  CHECK(next.over_steer[0] == 0);
  CHECK(next.outcome[0] == 0);
  CHECK(next.elapsed_step[0] == 0);
  CHECK(next.env_id[0] == 0);
  CHECK(next.task_id[0] == 2);  // ordered: env 0 runs tasks 0, 2, 0, ...
  CHECK(next.next_task_id[0] == 2);
  CHECK(env.state(0).task == 2);
  CHECK(env.state(0).elapsed == 0);
  // final_obs and the episode summaries are not written: no episode ended in this step.
  CHECK(next.final_obs[0] == 77.0f);
  CHECK(next.episode_return[0] == 77.0f);
  CHECK(next.episode_length[0] == 77);
  // obs and min_clearance are those of a fresh reset of task 2.
  VecEnv fresh(*sc, {1, Split::train, TaskOrder::ordered, 0});
  fresh.set_next_task(0, 2);
  StepBuffers f(1, d);
  fresh.reset(0, 1, f.view());
  CHECK(same_obs(next, 0, f, 0));
  CHECK(next.min_clearance[0] == f.min_clearance[0]);
  // Env 1 was stepped with its action.
  CHECK(next.over_speed[1] == 0);
  CHECK(next.elapsed_step[1] == steps + 2);
  CHECK(next.reward[1] != 77.0f);
}

TEST_CASE("next-step gives same-step's bytes where no episode ends, and the same episodes") {
  // Each env is stepped on its own (count 1) so that a next-step env can spend a step on its
  // reset and still get the same action sequence as its same-step twin.
  const int fs = GENERATE(1, 3);
  EnvConfig cfg;
  cfg.episode.frame_stack = fs;
  cfg.episode.max_episode_steps = 60;  // timeouts too, not only collisions
  auto sc = test::make_scenario(nlohmann::json::parse(test::kSafetyScene), cfg);
  const int n = 5, d = sc->obs_dim(), steps = 1500;
  VecEnv same(*sc, {n, Split::train, TaskOrder::random, 4, AutoresetMode::same_step});
  VecEnv next(*sc, {n, Split::train, TaskOrder::random, 4, AutoresetMode::next_step});
  std::vector<StepBuffers> bs, bn;
  for (int e = 0; e < n; ++e) {
    bs.emplace_back(1, d);
    bn.emplace_back(1, d);
    same.reset(e, 1, bs.back().view());
    next.reset(e, 1, bn.back().view());
    REQUIRE(row_bytes(bs[e], 0) == row_bytes(bn[e], 0));
  }
  const auto table = action_table(steps, n);
  struct Episode {
    int task, length;
    std::uint8_t outcome;
    float ret, cost;
    bool operator==(const Episode& o) const {
      return task == o.task && length == o.length && outcome == o.outcome && ret == o.ret &&
             cost == o.cost;
    }
  };
  std::vector<std::vector<Episode>> eps_same(n), eps_next(n);
  int ends = 0, mismatches = 0;
  const std::vector<float> junk = {-9.0f, 4.0f};
  for (int e = 0; e < n; ++e) {
    for (int t = 0; t < steps; ++t) {
      const float* a = &table[(static_cast<std::size_t>(t) * n + e) * 2];
      StepBuffers& s = bs[e];
      StepBuffers& x = bn[e];
      same.step(e, 1, a, s.view());
      next.step(e, 1, a, x.view());
      if (!(s.terminated[0] || s.truncated[0])) {
        mismatches += row_bytes(s, 0) != row_bytes(x, 0);
        continue;
      }
      ++ends;
      eps_same[e].push_back({s.task_id[0], s.episode_length[0], s.outcome[0], s.episode_return[0],
                             s.episode_cost[0]});
      eps_next[e].push_back({x.task_id[0], x.episode_length[0], x.outcome[0], x.episode_return[0],
                             x.episode_cost[0]});
      // The ending step: the same step report, the last observation in obs and final_obs.
      mismatches += std::memcmp(s.final_obs.data(), x.obs.data(), sizeof(float) * d) != 0;
      mismatches += std::memcmp(s.final_obs.data(), x.final_obs.data(), sizeof(float) * d) != 0;
      mismatches += s.reward[0] != x.reward[0] || s.cost[0] != x.cost[0] ||
                    s.terminated[0] != x.terminated[0] || s.truncated[0] != x.truncated[0] ||
                    s.elapsed_step[0] != x.elapsed_step[0] ||
                    s.min_clearance[0] != x.min_clearance[0] ||
                    s.episode_min_clearance[0] != x.episode_min_clearance[0];
      mismatches += x.next_task_id[0] != x.task_id[0];
      REQUIRE(next.ended(e));
      // The reset step: same-step's new episode, a step late.
      next.step(e, 1, junk.data(), x.view());
      mismatches += x.task_id[0] != s.next_task_id[0] || x.next_task_id[0] != s.next_task_id[0];
      mismatches += std::memcmp(s.obs.data(), x.obs.data(), sizeof(float) * d) != 0;
      mismatches += x.reward[0] != 0.0f || x.terminated[0] || x.truncated[0] ||
                    x.elapsed_step[0] != 0 || x.outcome[0] != 0;
      // final_obs and episode_* now agree (both written at the ending step); the next step
      // rewrites every other field in both.
    }
  }
  CHECK(mismatches == 0);
  CHECK(ends > 20);
  CHECK(eps_same == eps_next);
}

TEST_CASE(
    "autoreset disabled: an ended env must be reset; stepping it is refused, changing nothing") {
  auto sc = safety();
  const int n = 3, d = sc->obs_dim();
  VecEnv env(*sc, {n, Split::train, TaskOrder::ordered, 0, AutoresetMode::disabled});
  VecEnv twin(*sc, {n, Split::train, TaskOrder::ordered, 0, AutoresetMode::disabled});
  StepBuffers b(n, d), bt(n, d);
  env.reset(0, n, b.view());
  twin.reset(0, n, bt.view());
  const std::vector<float> acts = {5.0f, 0.26f, 0.5f, 0.0f, 0.0f, 0.0f};
  for (int t = 0; t < 250 && !b.terminated[0]; ++t) {
    env.step(0, n, acts.data(), b.view());
    twin.step(0, n, acts.data(), bt.view());
  }
  REQUIRE(b.terminated[0]);
  CHECK(env.ended(0));
  CHECK(std::memcmp(b.obs.data(), b.final_obs.data(), sizeof(float) * d) == 0);
  CHECK(b.next_task_id[0] == b.task_id[0]);

  const StepBuffers before = b;
  CHECK_THROWS_WITH(env.step(0, n, acts.data(), b.view()),
                    Catch::Contains("env 0") && Catch::Contains("autoreset is disabled") &&
                        Catch::Contains("step refused"));
  CHECK_THROWS_WITH(env.check_actions(0, 1, acts.data()), Catch::Contains("env 0"));
  CHECK(env.ended(0));
  for (int i = 0; i < n; ++i) CHECK(row_bytes(b, i) == row_bytes(before, i));
  // The other envs step on; env 0 waits.
  env.step(1, 2, acts.data() + 2, b.view().rows_from(1, d));
  twin.step(1, 2, acts.data() + 2, bt.view().rows_from(1, d));
  CHECK(env.ended(0));

  SECTION("reset_some clears it") {
    const std::vector<std::uint8_t> ops = {1, 0, 0};
    env.reset_some(0, n, ops.data(), nullptr, b.view());
    twin.reset_some(0, n, ops.data(), nullptr, bt.view());
  }
  SECTION("reset clears it") {
    env.reset(0, 1, b.view());
    twin.reset(0, 1, bt.view());
  }
  CHECK_FALSE(env.ended(0));
  CHECK(b.task_id[0] == 3);  // ordered, 3 envs, 4 tasks: env 0 runs 0, 3, 2, ...
  // The refusal changed nothing: env and its twin go on in step.
  int differ = 0;
  for (int t = 0; t < 400; ++t) {
    for (int i = 0; i < n; ++i) differ += row_bytes(b, i) != row_bytes(bt, i);
    std::vector<std::uint8_t> ops(n);
    for (int i = 0; i < n; ++i) ops[static_cast<std::size_t>(i)] = env.ended(i);
    env.reset_some(0, n, ops.data(), nullptr, b.view());
    twin.reset_some(0, n, ops.data(), nullptr, bt.view());
    env.step(0, n, acts.data(), b.view());
    twin.step(0, n, acts.data(), bt.view());
  }
  CHECK(differ == 0);
}

TEST_CASE("reset_some: keep, reset and reseed; kept rows untouched; a bad op refused whole") {
  auto sc = safety();
  const int n = 5, d = sc->obs_dim();
  const auto mode =
      GENERATE(AutoresetMode::same_step, AutoresetMode::next_step, AutoresetMode::disabled);
  VecEnv env(*sc, {n, Split::train, TaskOrder::random, 1, mode});
  VecEnv twin(*sc, {n, Split::train, TaskOrder::random, 1, mode});
  StepBuffers b(n, d), bt(n, d);
  env.reset(0, n, b.view());
  twin.reset(0, n, bt.view());
  std::vector<float> acts(static_cast<std::size_t>(n) * 2, 0.0f);
  for (int i = 0; i < n; ++i) acts[2 * static_cast<std::size_t>(i)] = 0.05f;  // slow: no ends
  for (int t = 0; t < 20; ++t) {
    env.step(0, n, acts.data(), b.view());
    twin.step(0, n, acts.data(), bt.view());
  }
  const std::vector<std::uint64_t> seeds = {5, 6, 42, 8, 9};

  SECTION("an op above 2 refuses the whole call, naming the env, before any change") {
    StepBuffers s(n, d);
    fill_sentinels(s);
    const std::vector<std::uint8_t> bad = {1, 2, 0, 3, 1};
    CHECK_THROWS_WITH(env.reset_some(0, n, bad.data(), seeds.data(), s.view()),
                      Catch::Contains("env 3") && Catch::Contains("reset op 3"));
    const std::vector<std::uint8_t> bad2 = {255};
    CHECK_THROWS_WITH(env.reset_some(4, 1, bad2.data(), seeds.data(), s.view()),
                      Catch::Contains("env 4") && Catch::Contains("reset op 255"));
    const std::vector<std::uint8_t> reseed = {0, 2};
    CHECK_THROWS_WITH(env.reset_some(0, 2, reseed.data(), nullptr, s.view()),
                      Catch::Contains("env 1") && Catch::Contains("no seeds"));
    CHECK_THROWS_WITH(env.reset_some(4, 2, reseed.data(), seeds.data(), s.view()),
                      Catch::Contains("outside [0, 5)"));
    StepBuffers untouched(n, d);
    fill_sentinels(untouched);
    for (int i = 0; i < n; ++i) CHECK(row_bytes(s, i) == row_bytes(untouched, i));
    for (int t = 0; t < 100; ++t) {  // env and twin still agree
      env.step(0, n, acts.data(), b.view());
      twin.step(0, n, acts.data(), bt.view());
      for (int i = 0; i < n; ++i) REQUIRE(row_bytes(b, i) == row_bytes(bt, i));
    }
  }

  SECTION("keep, reset, reseed") {
    const std::vector<std::uint8_t> ops = {0, 1, 2, 0, 1};
    StepBuffers s(n, d);
    fill_sentinels(s);
    const StepBuffers kept = s;
    const EnvState kept0 = env.state(0);
    env.reset_some(0, n, ops.data(), seeds.data(), s.view());
    // Kept envs: rows not written, episodes running on.
    for (int i : {0, 3}) CHECK(row_bytes(s, i) == row_bytes(kept, i));
    CHECK(env.state(0).elapsed == 20);
    CHECK(env.state(0).car.x == kept0.car.x);
    // Reset envs: the episodes a reset of the twin starts.
    twin.reset(1, 1, bt.view().rows_from(1, d));
    twin.reset(4, 1, bt.view().rows_from(4, d));
    for (int i : {1, 4}) {
      CHECK(same_obs(s, i, bt, i));
      CHECK(s.task_id[i] == bt.task_id[i]);
      CHECK(s.next_task_id[i] == bt.task_id[i]);
      CHECK(s.env_id[i] == i);
      CHECK(s.elapsed_step[i] == 0);
      CHECK(s.reward[i] == 0.0f);
      CHECK(s.terminated[i] == 0);
      CHECK(s.outcome[i] == 0);
      CHECK(s.min_clearance[i] == bt.min_clearance[i]);
      CHECK(s.final_obs[static_cast<std::size_t>(i) * d] == 77.0f);  // no episode ended
      CHECK(s.episode_length[i] == 77);
    }
    // The reseeded env runs what env 0 of a VecEnv of seed 42 runs.
    VecEnv s42(*sc, {1, Split::train, TaskOrder::random, 42, mode});
    StepBuffers f(1, d);
    s42.reset(0, 1, f.view());
    CHECK(same_obs(s, 2, f, 0));
    CHECK(s.task_id[2] == f.task_id[0]);
    CHECK(s.env_id[2] == 2);
    CHECK(env.config().seed == 1);
  }

  SECTION("all keep: nothing written, nothing changes") {
    const std::vector<std::uint8_t> ops(n, 0);
    StepBuffers s(n, d);
    fill_sentinels(s);
    const StepBuffers kept = s;
    env.reset_some(0, n, ops.data(), nullptr, s.view());
    for (int i = 0; i < n; ++i) CHECK(row_bytes(s, i) == row_bytes(kept, i));
    for (int t = 0; t < 50; ++t) {
      env.step(0, n, acts.data(), b.view());
      twin.step(0, n, acts.data(), bt.view());
      for (int i = 0; i < n; ++i) REQUIRE(row_bytes(b, i) == row_bytes(bt, i));
    }
  }
}

TEST_CASE("seed_env gives one env the task stream of env 0 of a VecEnv built with that seed") {
  auto sc = safety();
  const int d = sc->obs_dim();
  VecEnv env(*sc, {4, Split::train, TaskOrder::random, 1});
  StepBuffers b(4, d);
  env.set_next_task(2, 3);  // dropped by the seed
  env.reset(0, 4, b.view());
  env.seed_env(2, 77);
  env.set_next_task(1, 0);
  VecEnv one(*sc, {1, Split::train, TaskOrder::random, 77});
  VecEnv other(*sc, {3, Split::train, TaskOrder::random, 77});  // env 0 of any size
  StepBuffers f(1, d), o(3, d);
  std::vector<int> tasks_env, tasks_one, tasks_env0, tasks_fresh0;
  VecEnv plain(*sc, {4, Split::train, TaskOrder::random, 1});
  StepBuffers p(4, d);
  plain.set_next_task(2, 3);
  plain.reset(0, 4, p.view());
  plain.set_next_task(1, 0);
  for (int r = 0; r < 200; ++r) {
    env.reset(0, 4, b.view());
    one.reset(0, 1, f.view());
    other.reset(0, 3, o.view());
    plain.reset(0, 4, p.view());
    tasks_env.push_back(b.task_id[2]);
    tasks_one.push_back(f.task_id[0]);
    REQUIRE(o.task_id[0] == f.task_id[0]);
    REQUIRE(same_obs(b, 2, f, 0));
    // The other envs keep their own streams.
    REQUIRE(b.task_id[0] == p.task_id[0]);
    REQUIRE(b.task_id[1] == p.task_id[1]);
    REQUIRE(b.task_id[3] == p.task_id[3]);
  }
  CHECK(tasks_env == tasks_one);
  CHECK(std::count(tasks_one.begin(), tasks_one.end(), tasks_one[0]) < 200);  // not constant
  CHECK_THROWS_WITH(env.seed_env(4, 1), Catch::Contains("outside [0, 4)"));
  CHECK_THROWS_WITH(env.seed_env(-1, 1), Catch::Contains("seed_env"));
}

TEST_CASE("autoreset names") {
  for (auto m : {AutoresetMode::same_step, AutoresetMode::next_step, AutoresetMode::disabled})
    CHECK(parse_autoreset(autoreset_name(m)) == m);
  CHECK(std::string(autoreset_name(AutoresetMode::same_step)) == "same-step");
  CHECK(std::string(autoreset_name(AutoresetMode::next_step)) == "next-step");
  CHECK(std::string(autoreset_name(AutoresetMode::disabled)) == "disabled");
  CHECK(VecEnvConfig{}.autoreset == AutoresetMode::same_step);
  for (const char* bad : {"", "next_step", "Same-Step", "same-step ", "none"}) {
    CAPTURE(bad);
    CHECK_THROWS_WITH(parse_autoreset(bad), Catch::Contains(std::string("'") + bad + "'") &&
                                                Catch::Contains("'same-step'") &&
                                                Catch::Contains("'next-step'") &&
                                                Catch::Contains("'disabled'"));
  }
}

TEST_CASE("same-step autoreset never leaves an env ended") {
  auto sc = safety();
  VecEnv env(*sc, {2, Split::train, TaskOrder::ordered, 0});
  StepBuffers b(2, sc->obs_dim());
  env.reset(0, 2, b.view());
  int ends = 0;
  for (int t = 0; t < 600; ++t) {
    env.step(0, 2, kCrash.data(), b.view());
    ends += b.terminated[0] + b.truncated[0] + b.terminated[1] + b.truncated[1];
    REQUIRE_FALSE(env.ended(0));
    REQUIRE_FALSE(env.ended(1));
  }
  CHECK(ends > 1);
}

TEST_CASE("num_envs is refused outside [1, kMaxEnvs]") {
  CHECK(kMaxEnvs == 65536);
  CHECK_NOTHROW(check_num_envs(1));
  CHECK_NOTHROW(check_num_envs(kMaxEnvs));
  CHECK_THROWS_WITH(check_num_envs(0), "num_envs must be >= 1 and <= 65536 (got 0)");
  CHECK_THROWS_WITH(check_num_envs(10000000000LL),
                    "num_envs must be >= 1 and <= 65536 (got 10000000000)");
  const auto sc = safety();
  VecEnvConfig c;
  c.num_envs = kMaxEnvs + 1;
  CHECK_THROWS_WITH(VecEnv(*sc, c), "num_envs must be >= 1 and <= 65536 (got 65537)");
}
