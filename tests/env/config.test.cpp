// Env config from JSON: defaults, overrides, errors that name the field.
#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include "navenv/env/config.hpp"
#include "special_files.hpp"

using namespace navenv;
using nlohmann::json;

TEST_CASE("defaults are the spec's") {
  const EnvConfig c = env_config_from_json(json::object(), "c.json");
  CHECK(c.vehicle.length == 3.8);
  CHECK(c.vehicle.centre_offset() == Approx(1.25));
  CHECK(c.lidar.n_rays == 39);
  CHECK(c.reward.w_goal == 200.0);
  CHECK(c.episode.max_episode_steps == 250);
  CHECK_FALSE(c.episode.goal_heading_tolerance);
  CHECK(c.obs_dim() == 49);
}

TEST_CASE("overrides and round trip") {
  const EnvConfig c = env_config_from_json(
      json::parse(
          R"({"reward": {"w_goal": 50}, "episode": {"frame_stack": 4, "goal_speed_tolerance": 0.3},
                      "lidar": {"n_rays": 16}})"),
      "c.json");
  CHECK(c.reward.w_goal == 50.0);
  CHECK(c.reward.w_time == 1.0);
  CHECK(c.obs_dim() == 4 * 26);
  REQUIRE(c.episode.goal_speed_tolerance);
  CHECK(*c.episode.goal_speed_tolerance == 0.3);
  const EnvConfig again = env_config_from_json(to_json(c), "again");
  CHECK(to_json(again) == to_json(c));
}

TEST_CASE("config errors name the source and the field") {
  auto err = [](const char* text) {
    try {
      env_config_from_json(json::parse(text), "c.json");
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  CHECK(err(R"({"reward": {"w_gaol": 1}})") == "c.json: reward.w_gaol: unknown key");
  CHECK(err(R"({"vehicle": {"dt": "0.1"}})") ==
        "c.json: vehicle.dt: expected a number, got string");
  CHECK(err(R"({"vehicle": {"dt": -1}})") == "c.json: vehicle.dt: must be > 0");
  CHECK(err(R"({"episode": {"frame_stack": 1.5}})") ==
        "c.json: episode.frame_stack: expected an integer, got number");
  CHECK(err(R"({"lidar": {"n_rays": 0}})") == "c.json: lidar.n_rays: must be in [1, 4096]");
  CHECK(err(R"({"physics": {}})") == "c.json: physics: unknown key");
  // Sizes past 1e6 can only be typos (and would lose the geometry in float32 and Box2D).
  CHECK(err(R"({"vehicle": {"length": 1e300}})") == "c.json: vehicle.length: must be <= 1e6");
  CHECK(err(R"({"lidar": {"range_max": 1e7}})") == "c.json: lidar.range_max: must be <= 1e6");
  CHECK(err(R"({"vehicle": {"v_min": -1e9}})") == "c.json: vehicle.v_min: must be in [-1e6, 1e6]");
  CHECK(err(R"({"episode": {"r_safety": 1e9}})") ==
        "c.json: episode.r_safety: must be in [0, 1e6]");
  CHECK_THROWS_WITH(load_env_config("/nonexistent/c.json"),
                    Catch::Contains("/nonexistent/c.json: cannot open"));
}

TEST_CASE("load_env_config refuses a FIFO or a device at once, not reading it") {
  const test::Fifo fifo("c.json");
  const test::Outcome o = test::call_with_fifo(fifo, [&] { load_env_config(fifo.str()); });
  CHECK(o.returned);
  CHECK(o.error == fifo.str() + ": is a FIFO, not an env config");
  CHECK_THROWS_WITH(load_env_config("/dev/zero"),
                    "/dev/zero: is a character device, not an env config");
}
