// Tests of agent/src/learner.cpp on the synthetic task (synthetic.hpp): exact ratio 1 on the
// first minibatch, learning, LPPO lowering the cost, determinism, checkpoints.
#include <catch2/catch.hpp>

#include <cstdint>
#include <cstdio>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "navenv/agent/checkpoint.hpp"
#include "navenv/agent/learner.hpp"
#include "synthetic.hpp"

using namespace navenv::agent;
using navenv::read_json_file;
using navenv::write_json_atomic;

namespace {
Learner make(const AgentConfig& c) { return Learner(c, SyntheticEnv::obs_dim, {-2.0f}, {2.0f}); }

// The log std of the first action after 20 iterations on the synthetic task.
double log_std_after_20(const AgentConfig& c) {
  Learner l = make(c);
  SyntheticEnv env(c.num_envs, 3);
  for (int it = 0; it < 20; ++it) iterate(l, env);
  return static_cast<double>(l.policy.log_std()[0]);
}
}  // namespace

TEST_CASE("the PPO ratio is exactly 1 on the first minibatch of every update", "[learner]") {
  auto c = synthetic_config();
  c.lagrangian = GENERATE(Lagrangian::none, Lagrangian::pid);
  Learner l = make(c);
  SyntheticEnv env(c.num_envs, 1);
  for (int it = 0; it < 3; ++it) {
    const auto st = iterate(l, env);
    CHECK(st.first_ratio_min == 1.0);
    CHECK(st.first_ratio_max == 1.0);
    CHECK(st.minibatches == c.num_minibatches * c.update_epochs);
  }
}

TEST_CASE("PPO learns the synthetic task", "[learner]") {
  const auto c = synthetic_config();
  Learner l = make(c);
  SyntheticEnv env(c.num_envs, 2);
  const double before = evaluate(l).first;
  while (l.global_step() < c.total_steps) iterate(l, env);
  const double after = evaluate(l).first;
  INFO("mean |a - 1.5 t| before " << before << " after " << after);
  CHECK(before > 0.5);
  CHECK(after < 0.15);
  CHECK(l.lambda() == 0.0);
}

TEST_CASE("the entropy bonus grows the log std up to log_std_max and no further", "[learner]") {
  // Clipped actions hide a wide std from the surrogate, so a strong bonus drives the log std up.
  auto c = synthetic_config();
  c.ent_coef = 0.5;
  c.init_log_std = -1.0;
  const double free = log_std_after_20(c);
  c.log_std_max = -0.5;
  const double held = log_std_after_20(c);
  INFO("log std after 20 iterations: no ceiling " << free << ", ceiling -0.5 " << held);
  CHECK(free > -0.3);
  CHECK(held == static_cast<double>(-0.5f));
}

TEST_CASE("without a bonus the log std shrinks, down to log_std_min and no further", "[learner]") {
  auto c = synthetic_config();  // ent_coef 0: the surrogate alone narrows the policy
  const double free = log_std_after_20(c);
  c.log_std_min = -0.1;
  const double held = log_std_after_20(c);
  INFO("log std after 20 iterations: no floor " << free << ", floor -0.1 " << held);
  CHECK(free < -0.3);
  CHECK(held == static_cast<double>(-0.1f));
}

TEST_CASE("LPPO lowers the cost below PPO's on the synthetic task", "[learner]") {
  auto c = synthetic_config();
  Learner ppo = make(c);
  c.lagrangian = GENERATE(Lagrangian::gradient, Lagrangian::pid);
  c.cost_limit = 0.5;  // per 5-step episode; PPO's optimum costs about 5 * 0.375
  c.lambda_lr = 0.2;
  c.pid_ki = 0.05;
  Learner lppo = make(c);
  SyntheticEnv e1(c.num_envs, 3), e2(c.num_envs, 3);
  while (ppo.global_step() < c.total_steps) iterate(ppo, e1);
  double max_lambda = 0;
  while (lppo.global_step() < c.total_steps) {
    iterate(lppo, e2);
    max_lambda = std::max(max_lambda, lppo.lambda());
  }
  const auto [ppo_err, ppo_cost] = evaluate(ppo);
  const auto [lppo_err, lppo_cost] = evaluate(lppo);
  INFO(to_string(c.lagrangian) << ": PPO cost/step " << ppo_cost << " err " << ppo_err
                               << "; LPPO cost/step " << lppo_cost << " err " << lppo_err
                               << " max lambda " << max_lambda);
  CHECK(max_lambda > 0.1);
  CHECK(lppo_cost < 0.6 * ppo_cost);
}

TEST_CASE("same seed, same bytes; another seed, other bytes", "[learner]") {
  const auto c = synthetic_config();
  auto run = [&](std::uint64_t seed) {
    auto cc = c;
    cc.seed = seed;
    Learner l = make(cc);
    SyntheticEnv env(cc.num_envs, 4);
    iterate(l, env);
    iterate(l, env);
    return std::vector<float>(l.policy.net.params().begin(), l.policy.net.params().end());
  };
  CHECK(run(1) == run(1));
  CHECK(run(1) != run(2));
}

TEST_CASE("two update threads (a minibatch half each) give the same bytes as one thread",
          "[learner][threads]") {
  auto c = synthetic_config();
  c.lagrangian = GENERATE(Lagrangian::none, Lagrangian::pid);
  // Minibatches of 64, of 15 (unequal halves, 7 and 8) and of 1 (the first half empty).
  const auto [rollout, minibatches] =
      GENERATE(std::pair{32, 4}, std::pair{30, 16}, std::pair{32, 256});
  c.rollout_steps = rollout;
  c.num_minibatches = minibatches;
  c.total_steps = static_cast<std::int64_t>(c.num_envs) * rollout * 60;
  INFO("minibatch " << c.minibatch_size());
  auto run = [&](int threads) {
    auto cc = c;
    cc.update_threads = threads;
    Learner l = make(cc);
    SyntheticEnv env(cc.num_envs, 6);
    UpdateStats st;
    for (int it = 0; it < 3; ++it) st = iterate(l, env);
    std::vector<float> all(l.policy.net.params().begin(), l.policy.net.params().end());
    all.insert(all.end(), l.critic.params().begin(), l.critic.params().end());
    all.insert(all.end(), l.cost_critic.params().begin(), l.cost_critic.params().end());
    all.push_back(static_cast<float>(st.v_loss));
    all.push_back(static_cast<float>(st.c_loss));
    all.push_back(static_cast<float>(st.lambda));
    return all;
  };
  const auto one = run(1), two = run(2);
  CHECK(one == two);
  // A copy (as load_checkpoint makes) gets its own helper thread and trains the same.
  auto cc = c;
  cc.update_threads = 2;
  Learner a = make(cc);
  SyntheticEnv env(cc.num_envs, 6);
  iterate(a, env);
  Learner b = a;
  SyntheticEnv env_b = env;
  iterate(a, env);
  iterate(b, env_b);
  CHECK(std::vector<float>(a.critic.params().begin(), a.critic.params().end()) ==
        std::vector<float>(b.critic.params().begin(), b.critic.params().end()));
}

TEST_CASE("a checkpoint restores the learner exactly", "[learner][checkpoint]") {
  auto c = synthetic_config();
  c.lagrangian = Lagrangian::pid;
  Learner a = make(c);
  SyntheticEnv env_a(c.num_envs, 5);
  iterate(a, env_a);
  iterate(a, env_a);
  const std::string path = "test_agent_checkpoint.json";
  write_json_atomic(checkpoint_to_json(a), path);

  Learner b = make(c);
  load_checkpoint(b, read_json_file(path), path);
  CHECK(b.global_step() == a.global_step());
  CHECK(b.iteration() == a.iteration());
  CHECK(b.lambda() == a.lambda());
  SyntheticEnv env_b = env_a;  // same env state for both from here
  iterate(a, env_a);
  iterate(b, env_b);
  const std::vector<float> pa(a.policy.net.params().begin(), a.policy.net.params().end());
  const std::vector<float> pb(b.policy.net.params().begin(), b.policy.net.params().end());
  CHECK(pa == pb);
  CHECK(std::vector<float>(a.critic.params().begin(), a.critic.params().end()) ==
        std::vector<float>(b.critic.params().begin(), b.critic.params().end()));

  SECTION("the policy file alone reproduces the deterministic actions") {
    const std::string ppath = "test_agent_policy.json";
    write_json_atomic(policy_to_json(a), ppath);
    auto lp = load_policy(ppath, 4);
    const float o[3] = {0.3f, 1.0f, -0.05f};
    float x = 0, y = 0;
    a.policy.act_mean(o, 1, &x);
    lp.policy->act_mean(o, 1, &y);
    CHECK(x == y);
    CHECK_THROWS_WITH(load_checkpoint(b, read_json_file(ppath), ppath),
                      Catch::Contains("policy file, not a full checkpoint"));
    std::remove(ppath.c_str());
  }
  SECTION("mismatched sizes are refused and leave the learner untouched") {
    auto c2 = c;
    c2.actor_hidden = {8};
    Learner d = make(c2);
    const auto before =
        std::vector<float>(d.policy.net.params().begin(), d.policy.net.params().end());
    CHECK_THROWS_WITH(load_checkpoint(d, read_json_file(path), path),
                      Catch::Contains("actor.sizes"));
    CHECK(std::vector<float>(d.policy.net.params().begin(), d.policy.net.params().end()) == before);
  }
  std::remove(path.c_str());
}

TEST_CASE("bad checkpoint files give clear errors", "[checkpoint]") {
  const std::string path = "test_agent_bad.json";
  write_json_atomic(nlohmann::json{{"format", "something-else"}}, path);
  CHECK_THROWS_WITH(load_policy(path, 1), Catch::Contains("not a navenv agent checkpoint"));
  write_json_atomic(nlohmann::json{{"format", kCheckpointFormat}, {"format_version", 99}}, path);
  CHECK_THROWS_WITH(load_policy(path, 1), Catch::Contains("format_version 99"));
  std::remove(path.c_str());
  CHECK_THROWS_WITH(load_policy("no/such/file.json", 1), Catch::Contains("cannot open"));
}

TEST_CASE("a diverged update stops with the iteration named", "[learner]") {
  auto c = synthetic_config();
  Learner l = make(c);
  SyntheticEnv env(c.num_envs, 7);
  iterate(l, env);
  // A weight that became infinite (as a too-high learning rate does) poisons the next update.
  SECTION("actor") { l.policy.net.params()[3] = std::numeric_limits<float>::infinity(); }
  SECTION("critic") { l.critic.params()[0] = std::numeric_limits<float>::quiet_NaN(); }
  std::string error = "(no error)";
  try {
    iterate(l, env);
  } catch (const NonFiniteError& e) {
    error = e.what();
  }
  CHECK_THAT(error, Catch::StartsWith("iteration 2: training diverged, non-finite "));
  CHECK(l.iteration() == 1);  // the diverged update did not count
}

TEST_CASE("checkpoints with non-finite weights or an unknown kind are refused", "[checkpoint]") {
  auto c = synthetic_config();
  Learner a = make(c);
  SyntheticEnv env(c.num_envs, 9);
  iterate(a, env);
  const std::string path = "test_agent_nonfinite.json";
  SECTION("NaN actor weight, full checkpoint and policy file") {
    a.policy.net.params()[5] = std::numeric_limits<float>::quiet_NaN();
    write_json_atomic(checkpoint_to_json(a), path);
    Learner b = make(c);
    const auto before =
        std::vector<float>(b.policy.net.params().begin(), b.policy.net.params().end());
    CHECK_THROWS_WITH(load_checkpoint(b, read_json_file(path), path),
                      path + ": actor.params: non-finite value nan at index 5");
    CHECK(std::vector<float>(b.policy.net.params().begin(), b.policy.net.params().end()) == before);
    write_json_atomic(policy_to_json(a), path);
    CHECK_THROWS_WITH(load_policy(path, 1),
                      path + ": actor.params: non-finite value nan at index 5");
  }
  SECTION("infinite critic weight") {
    a.critic.params()[2] = -std::numeric_limits<float>::infinity();
    write_json_atomic(checkpoint_to_json(a), path);
    Learner b = make(c);
    CHECK_THROWS_WITH(load_checkpoint(b, read_json_file(path), path),
                      path + ": critic.params: non-finite value -inf at index 2");
  }
  SECTION("unknown kind") {
    auto j = checkpoint_to_json(a);
    j["kind"] = "partial";
    write_json_atomic(j, path);
    Learner b = make(c);
    const std::string want =
        path + ": kind: unknown checkpoint kind \"partial\" (expected \"full\" or \"policy\")";
    CHECK_THROWS_WITH(load_checkpoint(b, read_json_file(path), path), want);
    CHECK_THROWS_WITH(load_policy(path, 1), want);
  }
  SECTION("a multiplier state the PID rule cannot run from") {
    auto j = checkpoint_to_json(a);
    j["lagrange"]["cost_ds"] = nlohmann::json::array();
    write_json_atomic(j, path);
    Learner b = make(c);
    CHECK_THROWS_WITH(load_checkpoint(b, read_json_file(path), path),
                      path + ": lagrange.cost_ds: expected 1 to 10 values");
  }
  SECTION("absurd env sizes in a policy file") {
    auto j = policy_to_json(a);
    j["obs_dim"] = 2000000000;
    write_json_atomic(j, path);
    CHECK_THROWS_WITH(load_policy(path, 1), path + ": obs_dim: 2000000000 outside [1, 1048576]");
    j = policy_to_json(a);
    j["act_high"] = {-3.0};
    write_json_atomic(j, path);
    CHECK_THROWS_WITH(load_policy(path, 1),
                      path + ": act_low[0], act_high[0]: expected finite bounds with low < high");
  }
  std::remove(path.c_str());
}

TEST_CASE("noise_correlation makes each env's exploration noise AR(1) within an episode",
          "[learner]") {
  // Each action's noise e = (a - mean) / std, recovered from the physical action; the synthetic
  // episodes last 5 steps, so pairs of steps within one and across a boundary can be told apart.
  auto c = synthetic_config();
  c.rollout_steps = 600;
  c.init_log_std = -3.0;  // std 0.05: no action reaches the clip
  const double rho = GENERATE(0.0, 0.9);
  c.noise_correlation = rho;
  Learner l = make(c);
  SyntheticEnv env(c.num_envs, 5);
  const int n = c.num_envs;
  std::vector<float> a(static_cast<std::size_t>(n)), mean(static_cast<std::size_t>(n));
  std::vector<std::vector<double>> e(static_cast<std::size_t>(n));
  const double scale = 2.0 * std::exp(static_cast<double>(l.policy.log_std()[0]));
  for (int s = 0; s < c.rollout_steps; ++s) {
    const std::vector<float> obs = env.obs;
    l.act(0, n, obs.data(), a.data());
    l.policy.act_mean(obs.data(), n, mean.data());  // the normaliser act() used
    for (int i = 0; i < n; ++i) e[static_cast<std::size_t>(i)].push_back((a[i] - mean[i]) / scale);
    env.step(0, n, a.data());
    l.record(0, n, env.reward.data(), env.cost.data(), env.term.data(), env.trunc.data(),
             env.final_obs.data());
  }
  // Sample correlation of (e_t, e_t+1) over pairs within an episode and over pairs across one.
  const auto corr = [&](bool within) {
    double sxy = 0, sxx = 0, syy = 0;
    for (const auto& ei : e)
      for (std::size_t t = 0; t + 1 < ei.size(); ++t) {
        if (((t + 1) % SyntheticEnv::episode != 0) != within) continue;
        sxy += ei[t] * ei[t + 1];
        sxx += ei[t] * ei[t];
        syy += ei[t + 1] * ei[t + 1];
      }
    return sxy / std::sqrt(sxx * syy);
  };
  double var = 0;
  for (const auto& ei : e)
    for (double x : ei) var += x * x;
  var /= static_cast<double>(n * c.rollout_steps);
  INFO("rho " << rho << ": within " << corr(true) << ", across " << corr(false) << ", var " << var);
  CHECK(std::abs(corr(true) - rho) < 0.05);  // 3,840 pairs: standard error about 0.02
  CHECK(std::abs(corr(false)) < 0.1);        // 952 pairs: a new episode starts afresh
  CHECK(std::abs(var - 1.0) < 0.1);          // each action is still N(mean, std)
}

TEST_CASE("state_checksum of a fixed learner is pinned", "[learner]") {
  // The values the ranks of a data-parallel run compare: they must not change across versions.
  auto c = synthetic_config();
  c.lagrangian = Lagrangian::pid;
  Learner l = make(c);
  CHECK(l.state_checksum() == 0x877a8d1398862032ULL);
  SyntheticEnv env(c.num_envs, 1);
  iterate(l, env);
  CHECK(l.state_checksum() == 0xa154405da2afe34fULL);
}
