// Tests of agent/src/checkpoint.cpp's policy file from parts (the PyTorch learner's export):
// the same JSON as policy_to_json(Learner), and what it refuses.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "navenv/agent/checkpoint.hpp"
#include "navenv/agent/learner.hpp"
#include "synthetic.hpp"

using namespace navenv::agent;

TEST_CASE("a policy file from a Policy equals the learner's own", "[checkpoint]") {
  const auto c = synthetic_config();
  Learner l(c, SyntheticEnv::obs_dim, {-2.0f}, {2.0f});
  SyntheticEnv env(c.num_envs, 5);
  iterate(l, env);
  iterate(l, env);
  const nlohmann::json meta = {{"dataset", "d.json"}, {"env_config", {{"x", 1}}}};
  const auto want = policy_to_json(l, meta);
  const auto got = policy_to_json(l.policy, l.config(), l.global_step(), l.iteration(), meta);
  CHECK(got.dump() == want.dump());
}

TEST_CASE("a policy file from parts refuses what load_policy would refuse", "[checkpoint]") {
  const auto c = synthetic_config();
  Policy p(SyntheticEnv::obs_dim, {-2.0f}, {2.0f}, c.actor_hidden, 0.0, true, 10.0, 1);
  CHECK_NOTHROW(policy_to_json(p, c, 0, 0));
  SECTION("a NaN weight") {
    p.net.params()[3] = std::numeric_limits<float>::quiet_NaN();
    CHECK_THROWS_WITH(policy_to_json(p, c, 0, 0), Catch::Contains("actor parameter 3"));
  }
  SECTION("a negative variance") {
    p.norm.rms.var[0] = -1;
    CHECK_THROWS_WITH(policy_to_json(p, c, 0, 0),
                      Catch::Contains("obs_rms.var: expected finite values >= 0"));
  }
  SECTION("hidden layers other than the config's") {
    auto c2 = c;
    c2.actor_hidden = {7};
    CHECK_THROWS_WITH(policy_to_json(p, c2, 0, 0), Catch::Contains("actor_hidden"));
  }
  SECTION("an invalid config") {
    auto c2 = c;
    c2.gamma = 2;
    CHECK_THROWS_WITH(policy_to_json(p, c2, 0, 0), Catch::Contains("gamma"));
  }
}

namespace {

// The file format's "f64:" + base64 of the doubles (agent/src/checkpoint.cpp), written here so
// that a test can store what the writer refuses to.
std::string f64_encoded(const std::vector<double>& v) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  const auto* p = reinterpret_cast<const unsigned char*>(v.data());
  const std::size_t n = v.size() * sizeof(double);
  std::string out = "f64:";
  for (std::size_t i = 0; i < n; i += 3) {
    const unsigned a = p[i], b = i + 1 < n ? p[i + 1] : 0, c = i + 2 < n ? p[i + 2] : 0;
    const unsigned w = (a << 16) | (b << 8) | c;
    out += k[(w >> 18) & 63];
    out += k[(w >> 12) & 63];
    out += i + 1 < n ? k[(w >> 6) & 63] : '=';
    out += i + 2 < n ? k[w & 63] : '=';
  }
  return out;
}

}  // namespace

TEST_CASE("the loaders refuse what the writers refuse: the same rules, one function",
          "[checkpoint]") {
  const auto c = synthetic_config();
  Learner l(c, SyntheticEnv::obs_dim, {-2.0f}, {2.0f});
  SyntheticEnv env(c.num_envs, 5);
  iterate(l, env);
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("navenv-test-checkpoint-" + std::to_string(::getpid()) + ".json"))
                               .string();
  const auto loads = [&](const nlohmann::json& j) {
    std::ofstream(path, std::ios::trunc) << j.dump();
    (void)load_policy(path, 1);
  };
  const nlohmann::json policy = policy_to_json(l, nlohmann::json::object());
  const nlohmann::json full = checkpoint_to_json(l, nlohmann::json::object());
  CHECK_NOTHROW(loads(policy));
  CHECK_NOTHROW(load_checkpoint(l, full, "c.json"));
  // Before, a negative variance loaded (a "non-finite action" at step 1 followed) and a
  // negative global_step printed as "trained_steps: -3".
  std::vector<double> var(l.policy.norm.rms.var.begin(), l.policy.norm.rms.var.end());
  REQUIRE(f64_encoded(var) == policy["obs_rms"]["var"]);  // the encoding is the writer's
  var[0] = -1;
  auto p = policy;
  p["obs_rms"]["var"] = f64_encoded(var);
  CHECK_THROWS_WITH(loads(p), Catch::Contains(path + ": obs_rms.var: expected finite values >= 0"));
  auto f = full;
  f["obs_rms"]["var"] = f64_encoded(var);
  CHECK_THROWS_WITH(load_checkpoint(l, f, "c.json"),
                    Catch::Contains("obs_rms.var: expected finite values >= 0"));
  for (const auto& [value, what] : std::vector<std::pair<nlohmann::json, std::string>>{
           {-3, "global_step: expected a whole number >= 0, got -3"},
           {nlohmann::json(18446744073709551615ULL),
            "global_step: expected a whole number in [0, 2^63 - 1]"},
           {3.5, "global_step: expected a whole number in [0, 2^63 - 1], got 3.5"}}) {
    CAPTURE(value);
    p = policy;
    p["global_step"] = value;
    CHECK_THROWS_WITH(loads(p), Catch::Contains(path + ": " + what));
    f = full;
    f["global_step"] = value;
    CHECK_THROWS_WITH(load_checkpoint(l, f, "c.json"), Catch::Contains("c.json: " + what));
  }
  p = policy;
  p["iteration"] = -1;
  CHECK_THROWS_WITH(loads(p), Catch::Contains(path + ": iteration: expected a whole number >= 0"));
  std::filesystem::remove(path);
}
