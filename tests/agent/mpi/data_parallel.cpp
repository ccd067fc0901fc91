// Data-parallel learner over Open MPI (run by mpiexec -n 2): the averaged gradient equals one
// learner's on the union of the ranks' minibatches, the merged normaliser statistics equal the
// pooled data's, and after updates every rank holds the same state and multiplier.
#include <mpi.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "mpi_collective.hpp"
#include "navenv/agent/checkpoint.hpp"
#include "navenv/agent/learner.hpp"

namespace navenv::agent {
struct LearnerTestAccess {
  static std::vector<float>& actions(Learner& l) { return l.act_unclipped_; }
  static std::vector<float>& logp(Learner& l) { return l.logprob_; }
};
}  // namespace navenv::agent

using namespace navenv::agent;

namespace {

MpiCollective& world() {
  static MpiCollective w;
  return w;
}

// Deterministic data of global env e at step t, independent of the actions, so a learner of
// all envs sees what the ranks saw together. Episodes are truncated every 5 steps.
constexpr int kObs = 4;
void obs_of(int e, int t, float* o) {
  for (int k = 0; k < kObs; ++k)
    o[k] = static_cast<float>(std::sin(0.7 * e + 1.3 * t + k) * (1 + 0.5 * k) + 0.2 * k);
}
float reward_of(int e, int t) { return static_cast<float>(std::cos(0.3 * e * t + e)); }
float cost_of(int e, int t) { return (e + t) % 3 == 0 ? 1.0f : 0.0f; }
bool truncated_at(int t) { return (t + 1) % 5 == 0; }

AgentConfig base_config() {
  AgentConfig c;
  c.num_envs = 8;
  c.groups = 2;
  c.rollout_steps = 16;
  c.num_minibatches = 1;
  c.update_epochs = 1;
  c.learning_rate = 1e-3;
  c.total_steps = 1 << 20;
  c.actor_hidden = {16};
  c.critic_hidden = {16};
  c.lagrangian = Lagrangian::pid;
  c.cost_limit = 0.1;
  c.lambda_init = 0.5;
  c.target_kl = 0;
  return c;
}

struct Episodes {
  double cost_sum = 0, count = 0;
};

// One rollout of envs [env0, env0 + num_envs) of the global numbering, at iteration `it`;
// `step_hook(t, first, count)` sees each group step. Returns the finished episodes' costs.
Episodes rollout(Learner& l, int env0, int it) {
  const AgentConfig& c = l.config();
  const int g = c.num_envs / c.groups, T = c.rollout_steps;
  std::vector<float> obs(static_cast<std::size_t>(g * kObs)), fin(obs.size()), act(2 * g);
  std::vector<float> rew(g), cost(g);
  std::vector<std::uint8_t> term(g, 0), trunc(g, 0);
  Episodes ep;
  static std::vector<double> acc(1024, 0.0);
  for (int s = 0; s < T; ++s) {
    const int t = it * T + s;
    for (int first = 0; first < c.num_envs; first += g) {
      for (int j = 0; j < g; ++j) obs_of(env0 + first + j, t, obs.data() + j * kObs);
      l.act(first, g, obs.data(), act.data());
      for (int j = 0; j < g; ++j) {
        const int e = env0 + first + j;
        rew[j] = reward_of(e, t);
        cost[j] = cost_of(e, t);
        trunc[j] = truncated_at(t);
        obs_of(e, t + 1000, fin.data() + j * kObs);
        acc[e] += cost[j];
        if (trunc[j]) {
          ep.cost_sum += acc[e];
          ep.count += 1;
          acc[e] = 0;
        }
      }
      l.record(first, g, rew.data(), cost.data(), term.data(), trunc.data(), fin.data());
    }
  }
  for (int first = 0; first < c.num_envs; first += g) {
    for (int j = 0; j < g; ++j) obs_of(env0 + first + j, it * T + T, obs.data() + j * kObs);
    l.bootstrap(first, g, obs.data());
  }
  return ep;
}

std::optional<double> global_mean_cost(Episodes ep) {
  double v[] = {ep.cost_sum, ep.count};
  world().sum(v, 2);
  if (v[1] == 0) return std::nullopt;
  return v[0] / v[1];
}

double max_abs(std::span<const float> v) {
  double m = 0;
  for (float x : v) m = std::max(m, static_cast<double>(std::abs(x)));
  return m;
}
double max_diff(std::span<const float> a, std::span<const float> b) {
  REQUIRE(a.size() == b.size());
  double m = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    m = std::max(m, static_cast<double>(std::abs(a[i] - b[i])));
  return m;
}

Learner make(const AgentConfig& c) { return Learner(c, kObs, {-1.f, -2.f}, {1.f, 2.f}); }

}  // namespace

TEST_CASE("two ranks' averaged gradients equal one learner's on the union of their minibatches",
          "[mpi]") {
  REQUIRE(world().size() == 2);
  const int R = world().size(), r = world().rank();
  AgentConfig c = base_config();
  c.norm_obs = false;  // the statistics are tested below; here each rank's obs must be the union's
  c.norm_reward = false;
  c.update_threads = 2;
  Learner dp = make(c);
  dp.set_collective(world());
  AgentConfig cu = c;
  cu.num_envs = R * c.num_envs;
  cu.groups = R * c.groups;
  cu.update_threads = 1;
  Learner one = make(cu);  // same seed: the same initial weights

  const Episodes ep = rollout(dp, r * c.num_envs, 0);
  rollout(one, 0, 0);
  // The union learner takes the actions the ranks sampled (the rewards do not depend on them).
  const int T = c.rollout_steps, N = c.num_envs, A = 2;
  for (auto [get, width] :
       {std::pair{&LearnerTestAccess::actions, A}, {&LearnerTestAccess::logp, 1}}) {
    const std::vector<float>& mine = get(dp);
    std::vector<float> all(mine.size() * R);
    MPI_Allgather(mine.data(), static_cast<int>(mine.size()), MPI_FLOAT, all.data(),
                  static_cast<int>(mine.size()), MPI_FLOAT, MPI_COMM_WORLD);
    std::vector<float>& u = get(one);
    for (int q = 0; q < R; ++q)
      for (int t = 0; t < T; ++t)
        for (int i = 0; i < N; ++i)
          std::copy_n(all.data() + mine.size() * q + (static_cast<std::size_t>(t) * N + i) * width,
                      width, u.data() + (static_cast<std::size_t>(t) * N * R + q * N + i) * width);
  }
  const std::optional<double> jc = global_mean_cost(ep);
  const UpdateStats a = dp.update(jc), b = one.update(jc);

  // The last minibatch's (averaged, clipped) gradients stay in grads(); float sums in another
  // order differ in the last bits only.
  const struct {
    Mlp<float>& x;
    Mlp<float>& y;
    const char* name;
  } nets[] = {{dp.policy.net, one.policy.net, "actor"},
              {dp.critic, one.critic, "critic"},
              {dp.cost_critic, one.cost_critic, "cost critic"}};
  for (const auto& n : nets) {
    INFO(n.name);
    const double scale = max_abs(n.y.grads());
    CHECK(scale > 1e-3);
    CHECK(max_diff(n.x.grads(), n.y.grads()) <= 1e-5 * scale);
    CHECK(max_diff(n.x.params(), n.y.params()) <= 1e-6);
  }
  CHECK(a.approx_kl == Approx(b.approx_kl).epsilon(1e-4).margin(1e-9));
  CHECK(a.pg_loss == Approx(b.pg_loss).epsilon(1e-4).margin(1e-7));
  CHECK(a.v_loss == Approx(b.v_loss).epsilon(1e-5));
  CHECK(a.lambda == b.lambda);
  CHECK(dp.global_step() == one.global_step());
}

TEST_CASE("the merged normaliser statistics equal those of the pooled data", "[mpi]") {
  const int R = world().size(), r = world().rank();
  AgentConfig c = base_config();
  c.groups = 4;
  Learner dp = make(c);
  dp.set_collective(world());
  // The pooled data: every env of every rank, through one statistics object each.
  RunningMeanStd pooled(kObs);
  RewardScaler pooled_ret(R * c.num_envs, true, c.gamma, c.reward_clip);
  std::vector<float> o(kObs), scaled(1);
  for (int it = 0; it < 2; ++it) {
    global_mean_cost(rollout(dp, r * c.num_envs, it));
    dp.update(std::nullopt);
    for (int s = 0; s < c.rollout_steps; ++s)
      for (int e = 0; e < R * c.num_envs; ++e) {
        const int t = it * c.rollout_steps + s;
        obs_of(e, t, o.data());
        pooled.update(o.data(), 1, kObs);
        const float rw = reward_of(e, t);
        const std::uint8_t done = truncated_at(t);
        pooled_ret.scale(e, 1, &rw, &done, scaled.data());
      }
    const RunningMeanStd& m = dp.policy.norm.rms;
    CHECK(m.count == Approx(pooled.count).epsilon(1e-12));
    for (int k = 0; k < kObs; ++k) {
      CHECK(m.mean[k] == Approx(pooled.mean[k]).epsilon(1e-9));
      CHECK(m.var[k] == Approx(pooled.var[k]).epsilon(1e-9));
    }
    const RunningMeanStd& q = dp.reward_scaler.rms;
    CHECK(q.count == Approx(pooled_ret.rms.count).epsilon(1e-12));
    CHECK(q.mean[0] == Approx(pooled_ret.rms.mean[0]).epsilon(1e-9));
    CHECK(q.var[0] == Approx(pooled_ret.rms.var[0]).epsilon(1e-9));
  }
}

TEST_CASE("after updates every rank holds the same parameters and multiplier", "[mpi]") {
  const int r = world().rank();
  AgentConfig c = base_config();
  c.num_minibatches = 4;
  c.update_epochs = 4;
  c.update_threads = 2;
  c.target_kl = 0.01;
  c.lambda_init = 0;
  Learner dp = make(c);
  dp.set_collective(world());
  broadcast_state(dp);
  double local_cost = 0;
  for (int it = 0; it < 3; ++it) {
    const Episodes ep = rollout(dp, r * c.num_envs, it);
    local_cost += ep.cost_sum;
    dp.update(global_mean_cost(ep));
  }
  // The ranks saw different episodes, and still agree.
  const std::vector<double> costs = world().allgather(&local_cost, 1);
  CHECK(costs[0] != costs[1]);
  const double lambda = dp.lambda();
  const std::vector<double> lambdas = world().allgather(&lambda, 1);
  CHECK(lambdas[0] > 0);
  CHECK(lambdas[0] == lambdas[1]);
  const std::vector<std::uint64_t> sums = world().allgather(dp.state_checksum());
  CHECK(sums[0] == sums[1]);
  // The checksum notices one changed weight on one rank.
  if (r == 1) dp.critic.params()[3] += 1e-3f;
  const std::vector<std::uint64_t> after = world().allgather(dp.state_checksum());
  CHECK(after[0] != after[1]);
}

TEST_CASE("rank 0's state reaches every rank exactly", "[mpi]") {
  const int r = world().rank();
  AgentConfig c = base_config();
  c.seed = 7 + static_cast<std::uint64_t>(r);  // different initial weights on each rank
  Learner dp = make(c);
  dp.set_collective(world());
  dp.lagrange.lambda = 0.25 * (r + 1);
  broadcast_state(dp);
  const std::vector<std::uint64_t> sums = world().allgather(dp.state_checksum());
  CHECK(sums[0] == sums[1]);
  CHECK(dp.lambda() == 0.25);
}

TEST_CASE("ranks with other settings are named with the keys that differ", "[mpi]") {
  MpiCollective& c = world();
  REQUIRE(c.size() == 2);
  nlohmann::json s = to_json(base_config());
  s["env"] = {{"reward", {{"w_goal", 1.0}}}};
  CHECK_NOTHROW(check_same_settings(c, s));  // equal: one allgather, no error
  if (c.rank() == 1) {
    s["gamma"] = 0.9;
    s["update_epochs"] = 4;
    s["env"]["reward"]["w_goal"] = 2.0;
  }
  std::string what;
  try {
    check_same_settings(c, s);
  } catch (const std::runtime_error& e) {
    what = e.what();
  }
  if (c.rank() == 0)
    CHECK(what ==
          "the ranks' settings differ from rank 0's: rank 1 has env.reward.w_goal 2.0 (rank 0: "
          "1.0), gamma 0.9 (rank 0: 0.995), update_epochs 4 (rank 0: 1) (every rank must get the "
          "same --config, --seed and --steps); nothing was started");
  else
    CHECK(
        what ==
        "this rank's settings differ from rank 0's: env.reward.w_goal 2.0 (rank 0: 1.0), gamma "
        "0.9 (rank 0: 0.995), update_epochs 4 (rank 0: 1) (every rank must get the same --config, "
        "--seed and --steps); nothing was started");
  // The check is collective to the end: both ranks are still in step.
  CHECK(c.allgather(std::uint64_t{7}) == std::vector<std::uint64_t>{7, 7});
}
