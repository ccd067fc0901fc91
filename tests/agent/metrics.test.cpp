// metrics.csv: the header and a row from the one column table (the bytes navenv-train wrote
// before the table existed).
#include <catch2/catch.hpp>

#include <cmath>
#include <string>

#include "navenv/agent/metrics.hpp"

using namespace navenv::agent;

namespace {

std::size_t count_fields(const std::string& line) {
  std::size_t n = 1;
  for (char ch : line) n += ch == ',';
  return n;
}

}  // namespace

TEST_CASE("the metrics header has the 29 columns in order", "[metrics]") {
  const std::string header = metrics_csv_header();
  CHECK(count_fields(header) == 29);
  CHECK(std::size(kMetricsColumns) == 29);
  CHECK(header ==
        "iteration,env_steps,wall_time_s,steps_per_s,rollout_steps_per_s,rollout_s,update_s,"
        "episodes,mean_return,mean_episode_cost,mean_episode_length,success_rate,collision_rate,"
        "timeout_rate,mean_min_clearance,lambda,learning_rate,pg_loss,v_loss,c_loss,entropy,"
        "approx_kl,clipfrac,explained_variance,epochs,update_samples_per_s,world_size,"
        "rank_steps_per_s_min,rank_steps_per_s_max");
  std::string timing;
  for (const MetricsColumn& c : kMetricsColumns) {
    CHECK((c.real == nullptr) != (c.integer == nullptr));
    if (c.timing) timing += std::string(timing.empty() ? "" : ",") + c.name;
  }
  CHECK(timing ==
        "wall_time_s,steps_per_s,rollout_steps_per_s,rollout_s,update_s,update_samples_per_s,"
        "rank_steps_per_s_min,rank_steps_per_s_max");
}

TEST_CASE("a metrics row prints each column in its format", "[metrics]") {
  MetricsRow r;
  r.iteration = 1;
  r.env_steps = 16384;
  r.wall_time_s = 1.01649;
  r.steps_per_s = 16162.44;
  r.rollout_steps_per_s = 206302.88;
  r.rollout_s = 0.079449;
  r.update_s = 0.93426;
  r.episodes = 137;
  r.mean_return = -85.99314;
  r.mean_episode_cost = 10.54631;
  r.mean_episode_length = 88.2044;
  r.success_rate = 1.459854;
  r.collision_rate = 98.540146;
  r.timeout_rate = 0;
  r.mean_min_clearance = -0.02951;
  r.lambda = 0;
  r.learning_rate = 3e-4;
  r.pg_loss = -0.0054741;
  r.v_loss = 0.9851553;
  r.c_loss = 0;
  r.entropy = 2.850251;
  r.approx_kl = 0.0042811;
  r.clipfrac = 0.047301;
  r.explained_variance = -0.03941;
  r.epochs = 10;
  r.update_samples_per_s = 175363.14;
  r.world_size = 2;
  r.rank_steps_per_s_min = 8040.26;
  r.rank_steps_per_s_max = 8122.18;
  const std::string row = metrics_csv_row(r);
  CHECK(row ==
        "1,16384,1.016,16162.4,206302.9,0.0794,0.9343,137,-85.9931,10.5463,88.20,1.46,98.54,0.00,"
        "-0.0295,0.000000,3.000e-04,-0.005474,0.985155,0.000000,2.85025,0.004281,0.04730,-0.0394,"
        "10,175363.1,2,8040.3,8122.2");
  CHECK(count_fields(row) == 29);

  // An iteration in which no episode ended: the episode means are nan.
  r.episodes = 0;
  r.mean_return = r.mean_episode_cost = r.mean_episode_length = std::nan("");
  r.success_rate = r.collision_rate = r.timeout_rate = r.mean_min_clearance = std::nan("");
  CHECK(
      metrics_csv_row(r) ==
      "1,16384,1.016,16162.4,206302.9,0.0794,0.9343,0,nan,nan,nan,nan,nan,nan,nan,0.000000,"
      "3.000e-04,-0.005474,0.985155,0.000000,2.85025,0.004281,0.04730,-0.0394,10,175363.1,2,8040.3,"
      "8122.2");
}
