// Tests of agent/src/losses.cpp: values against hand computation, gradients against finite
// differences (in the clipped and unclipped regions of the surrogate).
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "navenv/agent/losses.hpp"
#include "navenv/util/rng.hpp"

using namespace navenv::agent;

TEST_CASE("Gaussian log-prob and entropy match the closed form", "[losses]") {
  const double mean[2] = {0.5, -1.0}, log_std[2] = {0.0, std::log(2.0)}, a[2] = {1.5, 0.0};
  // N(1.5; 0.5, 1) * N(0; -1, 2): -0.5*1 - 0.5 log 2pi + (-0.5*0.25 - log 2 - 0.5 log 2pi)
  const double want = -0.5 - 0.125 - std::log(2.0) - std::log(2 * M_PI);
  CHECK(gaussian_log_prob(mean, log_std, a, 2) == Approx(want).epsilon(1e-12));
  CHECK(gaussian_entropy(log_std, 2) ==
        Approx(1.0 + std::log(2 * M_PI) + std::log(2.0)).epsilon(1e-12));
}

TEST_CASE("PPO policy loss: value and finite-difference gradients", "[losses]") {
  const int A = 2, B = 6;
  const double clip = 0.2, ent = GENERATE(0.0, 0.01);
  navenv::Rng rng(21);
  std::vector<double> mean(A * B), act(A * B), old_logp(B), adv(B), log_std{-0.3, 0.2};
  for (double& v : mean) v = 0.5 * rng.normal();
  for (double& v : act) v = rng.normal();
  for (int b = 0; b < B; ++b) {
    adv[static_cast<std::size_t>(b)] = rng.normal();
    // Spread the ratios over [0.5, 1.6] so some samples are clipped and some are not.
    const double lp = gaussian_log_prob(mean.data() + A * b, log_std.data(), act.data() + A * b, A);
    old_logp[static_cast<std::size_t>(b)] = lp - std::log(0.5 + 0.22 * b);
  }
  std::vector<double> dmean(A * B), dls(A);
  const auto st = ppo_policy_loss(mean.data(), log_std.data(), act.data(), old_logp.data(),
                                  adv.data(), A, B, clip, ent, dmean.data(), dls.data());
  // Hand value of the surrogate.
  double pg = 0;
  for (int b = 0; b < B; ++b) {
    const double r = 0.5 + 0.22 * b, ad = adv[static_cast<std::size_t>(b)];
    pg -= std::min(r * ad, std::clamp(r, 1 - clip, 1 + clip) * ad);
  }
  CHECK(st.pg_loss == Approx(pg / B).epsilon(1e-9));
  CHECK(st.loss == Approx(pg / B - ent * gaussian_entropy(log_std.data(), A)).epsilon(1e-9));
  CHECK(st.clipfrac == Approx(4.0 / 6.0));  // r = 0.5, 0.72, 1.38, 1.6 outside [0.8, 1.2]

  auto loss = [&](const std::vector<double>& m, const std::vector<double>& ls) {
    std::vector<double> dm(A * B), dl(A);
    return ppo_policy_loss(m.data(), ls.data(), act.data(), old_logp.data(), adv.data(), A, B, clip,
                           ent, dm.data(), dl.data())
        .loss;
  };
  const double h = 1e-6;
  for (std::size_t i = 0; i < mean.size(); ++i) {
    auto mp = mean, mm = mean;
    mp[i] += h;
    mm[i] -= h;
    INFO("mean " << i);
    CHECK(dmean[i] ==
          Approx((loss(mp, log_std) - loss(mm, log_std)) / (2 * h)).margin(1e-8).epsilon(1e-5));
  }
  for (std::size_t k = 0; k < log_std.size(); ++k) {
    auto lp = log_std, lm = log_std;
    lp[k] += h;
    lm[k] -= h;
    INFO("log_std " << k);
    CHECK(dls[k] == Approx((loss(mean, lp) - loss(mean, lm)) / (2 * h)).margin(1e-8).epsilon(1e-5));
  }
}

TEST_CASE("PPO policy loss at ratio 1: -mean(adv), zero KL, no clipping", "[losses]") {
  const double mean[4] = {0.1, 0.2, -0.3, 0.4}, ls[2] = {0.0, 0.0}, a[4] = {0.0, 0.0, 0.0, 0.0};
  const double old[2] = {gaussian_log_prob(mean, ls, a, 2),
                         gaussian_log_prob(mean + 2, ls, a + 2, 2)};
  const double adv[2] = {1.0, 3.0};
  double dm[4], dl[2];
  const auto st = ppo_policy_loss(mean, ls, a, old, adv, 2, 2, 0.2, 0.0, dm, dl);
  CHECK(st.pg_loss == Approx(-2.0));
  CHECK(st.approx_kl == 0.0);
  CHECK(st.clipfrac == 0.0);
  CHECK(st.ratio_min == 1.0);
  CHECK(st.ratio_max == 1.0);
}

TEST_CASE("PPO policy loss refuses an action dimension it has no room for", "[losses]") {
  constexpr int A = kMaxPolicyLossActions + 1;
  std::vector<double> mean(A), ls(A), a(A), dm(A), dl(A);
  const double old = 0.0, adv = 1.0;
  CHECK_THROWS_WITH(ppo_policy_loss(mean.data(), ls.data(), a.data(), &old, &adv, A, 1, 0.2, 0.0,
                                    dm.data(), dl.data()),
                    "ppo_policy_loss: action dimension 17 outside 1..16");
  std::vector<double> ok(kMaxPolicyLossActions);
  CHECK_NOTHROW(ppo_policy_loss(ok.data(), ok.data(), ok.data(), &old, &adv, kMaxPolicyLossActions,
                                1, 0.2, 0.0, dm.data(), dl.data()));
}

TEST_CASE("value loss with and without clipping: value and finite differences", "[losses]") {
  const bool clip = GENERATE(false, true);
  const std::vector<double> old_v{0.0, 1.0, 2.0, -1.0}, ret{1.0, 0.0, 2.5, -3.0};
  std::vector<double> v{0.5, 1.5, 2.1, -1.1};
  std::vector<double> dv(4);
  const double l = value_loss(v.data(), old_v.data(), ret.data(), 4, clip, 0.2, dv.data());
  double want = 0;
  for (std::size_t b = 0; b < 4; ++b) {
    double e = (v[b] - ret[b]) * (v[b] - ret[b]);
    if (clip) {
      const double vc = old_v[b] + std::clamp(v[b] - old_v[b], -0.2, 0.2);
      e = std::max(e, (vc - ret[b]) * (vc - ret[b]));
    }
    want += 0.5 * e;
  }
  CHECK(l == Approx(want / 4));
  const double h = 1e-6;
  for (std::size_t b = 0; b < 4; ++b) {
    auto vp = v, vm = v;
    vp[b] += h;
    vm[b] -= h;
    std::vector<double> tmp(4);
    const double fd = (value_loss(vp.data(), old_v.data(), ret.data(), 4, clip, 0.2, tmp.data()) -
                       value_loss(vm.data(), old_v.data(), ret.data(), 4, clip, 0.2, tmp.data())) /
                      (2 * h);
    INFO("sample " << b);
    CHECK(dv[b] == Approx(fd).margin(1e-8));
  }
}

TEST_CASE("penalised advantage and standardisation", "[losses]") {
  const double ar[3] = {1.0, 2.0, -1.0}, ac[3] = {0.5, -1.0, 2.0};
  double out[3];
  penalized_advantage(ar, ac, 3, 0.0, out);
  CHECK(out[0] == 1.0);  // lambda 0: PPO's advantage unchanged
  CHECK(out[2] == -1.0);
  penalized_advantage(ar, ac, 3, 3.0, out);
  CHECK(out[0] == Approx((1.0 - 1.5) / 4));
  CHECK(out[1] == Approx((2.0 + 3.0) / 4));
  CHECK(out[2] == Approx((-1.0 - 6.0) / 4));

  double x[4] = {1.0, 2.0, 3.0, 6.0};  // mean 3, unbiased std sqrt(14/3)
  standardize(x, 4, true);
  CHECK(x[0] == Approx(-2.0 / std::sqrt(14.0 / 3.0)));
  CHECK(x[3] == Approx(3.0 / std::sqrt(14.0 / 3.0)));
  double y[2] = {1.0, 5.0};
  standardize(y, 2, false);
  CHECK(y[0] == -2.0);
  CHECK(y[1] == 2.0);
}

TEST_CASE("explained variance: 1 - Var(ret - v) / Var(ret)", "[losses]") {
  const double ret[4] = {1.0, 2.0, 3.0, 4.0};  // mean 2.5, population variance 1.25
  const double exact[4] = {1.0, 2.0, 3.0, 4.0}, offset[4] = {-9.0, -8.0, -7.0, -6.0};
  const double zero[4] = {0.0, 0.0, 0.0, 0.0}, near[4] = {2.0, 2.0, 3.0, 3.0};
  const double reversed[4] = {4.0, 3.0, 2.0, 1.0};
  CHECK(explained_variance(exact, ret, 4) == 1.0);
  CHECK(explained_variance(offset, ret, 4) == 1.0);  // a constant bias is not penalised
  CHECK(explained_variance(zero, ret, 4) == 0.0);
  CHECK(explained_variance(near, ret, 4) == Approx(1.0 - 0.5 / 1.25));      // residual -1, 0, 0, 1
  CHECK(explained_variance(reversed, ret, 4) == Approx(1.0 - 5.0 / 1.25));  // -3, -1, 1, 3
  const double flat[3] = {2.0, 2.0, 2.0}, any[3] = {1.0, 2.0, 3.0};
  CHECK(explained_variance(any, flat, 3) == 0.0);  // Var(ret) = 0
  const float retf[4] = {1.f, 2.f, 3.f, 4.f}, nearf[4] = {2.f, 2.f, 3.f, 3.f};
  CHECK(explained_variance(nearf, retf, 4) == Approx(0.6));
}
