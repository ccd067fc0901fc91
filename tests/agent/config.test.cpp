// Tests of agent/src/config.cpp: defaults, the shipped configs, clear errors naming the field.
#include <catch2/catch.hpp>

#include <fstream>

#include "navenv/agent/checkpoint.hpp"
#include "navenv/agent/config.hpp"

using namespace navenv::agent;
using navenv::read_json_file;

TEST_CASE("an empty object gives the defaults, and to_json round-trips", "[config]") {
  const auto c = agent_config_from_json(nlohmann::json::object(), "x.json");
  CHECK(c.lagrangian == "none");
  CHECK(!c.uses_cost());
  const auto back = agent_config_from_json(to_json(c), "x.json");
  CHECK(to_json(back) == to_json(c));
}

TEST_CASE("the shipped configs parse: PPO holds lambda at 0, LPPO uses a rule", "[config]") {
  const std::string dir = std::string(NAVENV_SOURCE_DIR) + "/agent/configs/";
  auto load = [&](const char* name) {
    auto j = read_json_file(dir + name);
    j.erase("env");  // the env part belongs to navenv-train
    return agent_config_from_json(j, name);
  };
  const auto ppo = load("ppo.json");
  const auto lppo = load("lppo.json");
  CHECK(ppo.lagrangian == "none");
  CHECK(lppo.uses_cost());
  CHECK(ppo.num_envs == lppo.num_envs);
  CHECK(ppo.total_steps == lppo.total_steps);
}

TEST_CASE("bad config values name the file and the field", "[config]") {
  CHECK_THROWS_WITH(agent_config_from_json({{"gama", 0.9}}, "a.json"), "a.json: gama: unknown key");
  CHECK_THROWS_WITH(agent_config_from_json({{"gamma", "0.9"}}, "a.json"),
                    "a.json: gamma: expected a number");
  CHECK_THROWS_WITH(agent_config_from_json({{"gamma", 1.5}}, "a.json"),
                    Catch::Contains("gamma: must be in (0, 1]"));
  CHECK_THROWS_WITH(agent_config_from_json({{"num_envs", 10}, {"groups", 3}}, "a.json"),
                    Catch::Contains("groups"));
  CHECK_THROWS_WITH(agent_config_from_json({{"lagrangian", "lag"}}, "a.json"),
                    Catch::Contains("lagrangian"));
  CHECK_THROWS_WITH(agent_config_from_json({{"seed", -1}}, "a.json"),
                    Catch::Contains("seed: expected a non-negative"));
  CHECK_THROWS_WITH(agent_config_from_json({{"actor_hidden", {64, 0}}}, "a.json"),
                    Catch::Contains("actor_hidden"));
  CHECK_THROWS_WITH(agent_config_from_json({{"num_minibatches", 7}}, "a.json"),
                    Catch::Contains("num_minibatches"));
}
