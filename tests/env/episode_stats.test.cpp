// EpisodeStats: counts, means, rates and the paper's MMC, computed by hand.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <vector>

#include "navenv/env/episode_stats.hpp"

using namespace navenv;

TEST_CASE("no episode gives nan means and rates", "[episode_stats]") {
  const EpisodeStats s;
  CHECK(s.episodes == 0);
  CHECK(std::isnan(s.mean_return()));
  CHECK(std::isnan(s.success_rate()));
  CHECK(std::isnan(s.mmc()));
}

TEST_CASE("means, rates and MMC over hand-made episodes", "[episode_stats]") {
  EpisodeStats s;
  s.add(Episode{Outcome::success, 10, 5.0f, 1.0f, 0.5f});
  s.add(Episode{Outcome::collision, 4, -3.0f, 2.0f, 0.0f});
  s.add(Episode{Outcome::success, 20, 7.0f, 0.0f, 0.75f});
  s.add(Episode{Outcome::timeout, 30, 1.0f, 3.0f, 1.25f});
  CHECK(s.episodes == 4);
  CHECK(s.success == 2);
  CHECK(s.collision == 1);
  CHECK(s.timeout == 1);
  CHECK(s.mean_return() == 2.5);           // (5 - 3 + 7 + 1) / 4
  CHECK(s.mean_cost() == 1.5);             // 6 / 4
  CHECK(s.mean_length() == 16.0);          // 64 / 4
  CHECK(s.mean_min_clearance() == 0.625);  // 2.5 / 4, over all episodes
  CHECK(s.mmc() == 0.625);                 // (0.5 + 0.75) / 2, over the successes only
  CHECK(s.success_rate() == 50.0);
  CHECK(s.collision_rate() == 25.0);
  CHECK(s.timeout_rate() == 25.0);
}

TEST_CASE("a group's step adds exactly the rows whose episode ended", "[episode_stats]") {
  std::vector<std::uint8_t> outcome{0, 1, 0, 2};
  std::vector<std::int32_t> length{0, 12, 0, 3};
  std::vector<float> ret{9, 4, 9, -1}, cost{9, 0.5f, 9, 1}, clearance{9, 0.25f, 9, 0};
  GroupArrays g;
  g.count = 4;
  g.out.outcome = outcome.data();
  g.out.episode_length = length.data();
  g.out.episode_return = ret.data();
  g.out.episode_cost = cost.data();
  g.out.episode_min_clearance = clearance.data();
  EpisodeStats s;
  s.add(g);
  CHECK(s.episodes == 2);
  CHECK(s.success == 1);
  CHECK(s.collision == 1);
  CHECK(s.ret == 3.0);
  CHECK(s.length == 15.0);
  CHECK(s.mmc() == 0.25);
}
