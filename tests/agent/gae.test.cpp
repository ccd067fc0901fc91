// Tests of agent/src/gae.cpp against hand-computed values (gamma 0.9, lambda 0.8, so
// gamma * lambda = 0.72), with running, terminated and truncated episodes.
#include <catch2/catch.hpp>

#include <cstdint>
#include <vector>

#include "navenv/agent/gae.hpp"

using navenv::agent::compute_gae;

namespace {
struct Out {
  std::vector<float> adv, ret;
};
Out run(int T, int n, std::vector<float> r, std::vector<float> v, std::vector<float> fv,
        std::vector<std::uint8_t> term, std::vector<std::uint8_t> trunc, double gamma = 0.9,
        double lam = 0.8) {
  Out o{std::vector<float>(r.size()), std::vector<float>(r.size())};
  compute_gae(T, n, r.data(), v.data(), fv.data(), term.data(), trunc.data(), gamma, lam,
              o.adv.data(), o.ret.data());
  return o;
}
}  // namespace

// One env, T = 3, rewards 1, 2, 3, values 0.5, 1.0, 1.5 and bootstrap value 2.0.
TEST_CASE("GAE of a running episode bootstraps from the value after the last step", "[gae]") {
  const auto o = run(3, 1, {1, 2, 3}, {0.5f, 1.0f, 1.5f, 2.0f}, {0, 0, 0}, {0, 0, 0}, {0, 0, 0});
  // delta = 1.4, 2.35, 3.3;  A2 = 3.3, A1 = 2.35 + 0.72 * 3.3, A0 = 1.4 + 0.72 * A1
  CHECK(o.adv[2] == Approx(3.3));
  CHECK(o.adv[1] == Approx(4.726));
  CHECK(o.adv[0] == Approx(4.80272));
  CHECK(o.ret[0] == Approx(4.80272 + 0.5));
  CHECK(o.ret[2] == Approx(3.3 + 1.5));
}

TEST_CASE("GAE does not bootstrap a terminated episode and stops the recursion there", "[gae]") {
  // The episode terminates at t = 1; values[2] = 1.5 belongs to the next episode.
  const auto o = run(3, 1, {1, 2, 3}, {0.5f, 1.0f, 1.5f, 2.0f}, {0, 99, 0}, {0, 1, 0}, {0, 0, 0});
  CHECK(o.adv[1] == Approx(1.0));         // 2 + 0 - 1.0
  CHECK(o.adv[0] == Approx(1.4 + 0.72));  // 1.4 + 0.72 * 1.0
  CHECK(o.adv[2] == Approx(3.3));         // the next episode, unaffected
  SECTION("terminated and truncated together count as terminated") {
    const auto b = run(3, 1, {1, 2, 3}, {0.5f, 1.0f, 1.5f, 2.0f}, {0, 99, 0}, {0, 1, 0}, {0, 1, 0});
    CHECK(b.adv[1] == Approx(1.0));
  }
}

TEST_CASE("GAE bootstraps a truncated episode from its final observation's value", "[gae]") {
  const auto o = run(3, 1, {1, 2, 3}, {0.5f, 1.0f, 1.5f, 2.0f}, {0, 10, 0}, {0, 0, 0}, {0, 1, 0});
  CHECK(o.adv[1] == Approx(10.0));       // 2 + 0.9 * 10 - 1.0, no carry from t = 2
  CHECK(o.adv[0] == Approx(1.4 + 7.2));  // 1.4 + 0.72 * 10
  CHECK(o.adv[2] == Approx(3.3));
  CHECK(o.ret[1] == Approx(11.0));
}

TEST_CASE("GAE keeps envs apart in the time-major layout", "[gae]") {
  // Env 0 runs through; env 1 terminates at t = 1. Entry t * 2 + i.
  const auto o = run(3, 2, {1, 1, 2, 2, 3, 3}, {0.5f, 0.5f, 1.0f, 1.0f, 1.5f, 1.5f, 2.0f, 2.0f},
                     {0, 0, 0, 0, 0, 0}, {0, 0, 0, 1, 0, 0}, {0, 0, 0, 0, 0, 0});
  CHECK(o.adv[0] == Approx(4.80272));
  CHECK(o.adv[1] == Approx(2.12));
  CHECK(o.adv[3] == Approx(1.0));
  CHECK(o.adv[4] == Approx(3.3));
  CHECK(o.adv[5] == Approx(3.3));
}

TEST_CASE("GAE with lambda = 1 and gamma = 1 gives Monte Carlo returns", "[gae]") {
  const auto o =
      run(4, 1, {1, 1, 1, 5}, {9, 9, 9, 9, 9}, {0, 0, 0, 0}, {0, 0, 0, 1}, {0, 0, 0, 0}, 1.0, 1.0);
  CHECK(o.ret[0] == Approx(8.0));
  CHECK(o.ret[2] == Approx(6.0));
  CHECK(o.ret[3] == Approx(5.0));
}
