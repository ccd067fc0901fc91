// Tests of agent/src/config.cpp: defaults, the shipped configs, clear errors naming the field.
#include <catch2/catch.hpp>

#include <fstream>

#include "navenv/agent/checkpoint.hpp"
#include "navenv/agent/config.hpp"

using namespace navenv::agent;
using navenv::read_json_file;

TEST_CASE("an empty object gives the defaults, and to_json round-trips", "[config]") {
  const auto c = agent_config_from_json(nlohmann::json::object(), "x.json");
  CHECK(c.lagrangian == Lagrangian::none);
  CHECK(!c.uses_cost());
  const auto back = agent_config_from_json(to_json(c), "x.json");
  CHECK(to_json(back) == to_json(c));
}

TEST_CASE("lagrangian is an enum read and written as its JSON name", "[config]") {
  for (const char* name : {"none", "gradient", "pid"}) {
    const auto c = agent_config_from_json({{"lagrangian", name}}, "x.json");
    CHECK(std::string(to_string(c.lagrangian)) == name);
    CHECK(to_json(c).at("lagrangian") == name);
  }
  CHECK(agent_config_from_json({{"lagrangian", "pid"}}, "x.json").lagrangian == Lagrangian::pid);
  CHECK_THROWS_WITH(agent_config_from_json({{"lagrangian", "lag"}}, "a.json"),
                    "a.json: lagrangian: must be \"none\", \"gradient\" or \"pid\"");
  CHECK_THROWS_WITH(agent_config_from_json({{"lagrangian", 1}}, "a.json"),
                    "a.json: lagrangian: expected a string");
  // An unknown name is refused in validate's order: the faults checked before it come first.
  CHECK_THROWS_WITH(agent_config_from_json({{"lagrangian", "lag"}, {"gama", 1}}, "a.json"),
                    "a.json: gama: unknown key");
  CHECK_THROWS_WITH(agent_config_from_json({{"lagrangian", "lag"}, {"gamma", 2}}, "a.json"),
                    Catch::Contains("gamma: must be in (0, 1]"));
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
  CHECK(ppo.lagrangian == Lagrangian::none);
  CHECK(lppo.uses_cost());
  CHECK(ppo.num_envs == lppo.num_envs);
  CHECK(ppo.total_steps == lppo.total_steps);
  // The polamp12 pair: the same PPO settings, LPPO adding only its multiplier keys.
  const auto ppo12 = load("ppo-polamp12.json");
  const auto lppo12 = load("lppo-polamp12.json");
  CHECK(ppo12.lagrangian == Lagrangian::none);
  CHECK(lppo12.uses_cost());
  auto j_ppo = to_json(ppo12);
  auto j_lppo = to_json(lppo12);
  for (const char* k : {"lagrangian", "cost_limit", "cost_gamma", "norm_cost_adv", "lambda_init",
                        "lambda_lr", "lambda_max", "pid_kp", "pid_ki", "pid_kd", "pid_d_delay",
                        "pid_delta_p_ema_alpha", "pid_delta_d_ema_alpha"}) {
    j_ppo.erase(k);
    j_lppo.erase(k);
  }
  CHECK(j_ppo == j_lppo);
  CHECK(read_json_file(dir + "ppo-polamp12.json").at("env") ==
        read_json_file(dir + "lppo-polamp12.json").at("env"));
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

TEST_CASE("values that can only be mistakes are refused with their bound", "[config]") {
  const auto err = [](const nlohmann::json& j) -> std::string {
    try {
      agent_config_from_json(j, "a.json");
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "(no error)";
  };
  CHECK(err({{"learning_rate", 1e300}}) == "a.json: learning_rate: must be in (0, 1]");
  CHECK(err({{"init_log_std", 1000}}) == "a.json: init_log_std: must be in [-5, 5]");
  CHECK(err({{"init_log_std", -6}}) == "a.json: init_log_std: must be in [-5, 5]");
  CHECK(err({{"clip_coef", 5}}) == "a.json: clip_coef: must be in (0, 1]");
  CHECK(err({{"ent_coef", 2}}) == "a.json: ent_coef: must be in [0, 1]");
  CHECK(err({{"log_std_max", 6}}) == "a.json: log_std_max: must be in [-5, 5]");
  CHECK(err({{"init_log_std", 0.5}, {"log_std_max", 0}}) ==
        "a.json: init_log_std: must be <= log_std_max");
  CHECK(err({{"log_std_min", -6}}) == "a.json: log_std_min: must be in [-5, 5]");
  CHECK(err({{"init_log_std", -1}, {"log_std_min", -0.5}}) ==
        "a.json: init_log_std: must be >= log_std_min");
  CHECK(err({{"noise_correlation", 1.0}}) == "a.json: noise_correlation: must be in [0, 1)");
  CHECK(err({{"noise_correlation", -0.1}}) == "a.json: noise_correlation: must be in [0, 1)");
  CHECK(err({{"lambda_lr", 10}}) == "a.json: lambda_lr: must be in (0, 1]");
  CHECK(err({{"lambda_max", 1e7}}) == "a.json: lambda_max: must be <= 1e6");
  CHECK(err({{"pid_kp", -1}}) == "a.json: pid_kp: must be in [0, 1000]");
  CHECK(err({{"update_epochs", 100000}}) == "a.json: update_epochs: must be in [1, 1000]");
  CHECK(err({{"obs_clip", 1e9}}) == "a.json: obs_clip: must be in (0, 1e6]");
  CHECK(err({{"actor_hidden", {64, 100000}}}) ==
        "a.json: actor_hidden: expected integers in [1, 65536]");
  // The bounds themselves are allowed.
  CHECK(err({{"learning_rate", 1.0}, {"init_log_std", -5}, {"clip_coef", 1}}) == "(no error)");
}

TEST_CASE("num_envs x rollout_steps that overflows is refused up front, with its size",
          "[config]") {
  const auto err = [](const nlohmann::json& j) -> std::string {
    try {
      agent_config_from_json(j, "a.json");
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "(no error)";
  };
  // 2^16 x 2^20 = 2^36 samples: an int wraps; std::bad_alloc used to follow.
  CHECK(err({{"num_envs", 1 << 16},
             {"groups", 1},
             {"rollout_steps", 1 << 20},
             {"num_minibatches", 1}}) ==
        "a.json: rollout_steps: num_envs * rollout_steps = 68719476736 samples per rollout, "
        "more than the largest batch of 2147483647 (at least 4352 GiB of rollout storage at 17 "
        "floats per sample)");
  // The env's limit (navenv::kMaxEnvs): no vector env runs more.
  CHECK(err({{"num_envs", 65537}}) == "a.json: num_envs: must be in [1, 65536]");
  CHECK(err({{"num_envs", 4000000}}) == "a.json: num_envs: must be in [1, 65536]");
  CHECK(err({{"num_envs", 10000000000LL}}) == "a.json: num_envs: integer 10000000000 out of range");
  CHECK(err({{"rollout_steps", 0}}) == "a.json: rollout_steps: must be in [1, 1048576]");
}

TEST_CASE("the learner refuses a rollout larger than the machine's memory, naming the size",
          "[config]") {
  AgentConfig c;
  c.num_envs = 1 << 15;
  c.groups = 1;
  c.rollout_steps = 1 << 16;  // 2^31 samples would not fit kMaxBatch: one less
  c.rollout_steps -= 1;
  c.num_minibatches = 1;
  c.update_threads = 1;
  // 2^31 samples x (1000 + 2 + 13) floats: about 8 TiB.
  CHECK_THROWS_WITH(Learner(c, 1000, {-1.f, -1.f}, {1.f, 1.f}),
                    Catch::StartsWith("config: num_envs 32768 x rollout_steps 65535 x obs_dim "
                                      "1000 needs ") &&
                        Catch::Contains("GiB of rollout storage, more than this machine's"));
}
