// navenv-train and navenv-eval end to end on bad input: configs out of bounds, a reused --out,
// a run that diverges (the last finite checkpoint is kept), a policy whose actions are NaN, an
// unknown NAVENV_KERNEL.
#include <catch2/catch.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "../env/cli_util.hpp"
#include "navenv/agent/checkpoint.hpp"
#include "navenv/agent/learner.hpp"

using namespace navenv::test;
using namespace navenv::agent;
namespace fs = std::filesystem;

namespace {

const std::string kDataset = std::string(NAVENV_SOURCE_DIR) + "/datasets/safety.json";

// A run small enough for a test: 3 iterations of 4 envs x 32 steps.
void write_tiny_config(const fs::path& p, const std::string& extra = "") {
  std::ofstream(p) << R"({"num_envs": 4, "groups": 2, "rollout_steps": 32, "num_minibatches": 2,
    "update_epochs": 2, "total_steps": 384, "checkpoint_every": 1)"
                   << extra << "}";
}

std::string train(const fs::path& config, const fs::path& out, const std::string& more = "") {
  return "navenv-train --config " + config.string() + " --in-process --dataset " + kDataset +
         " --out " + out.string() + " --quiet " + more;
}

// The learner of a full checkpoint file.
Learner learner_of(const fs::path& checkpoint, nlohmann::json& j) {
  j = navenv::read_json_file(checkpoint.string());
  Learner l(agent_config_from_json(j.at("config"), "config"), j.at("obs_dim").get<int>(),
            j.at("act_low").get<std::vector<float>>(), j.at("act_high").get<std::vector<float>>());
  load_checkpoint(l, j, checkpoint.string());
  return l;
}

// Every normalised observation at +obs_clip: a huge negative running mean with a huge count.
void saturate_observations(Learner& l) {
  for (double& m : l.policy.norm.rms.mean) m = -1e6;
  l.policy.norm.rms.count = 1e12;
}

}  // namespace

TEST_CASE("navenv-train refuses config values that can only be mistakes") {
  TempDir tmp("train-bounds");
  write_tiny_config(tmp.path / "lr.json", R"(, "learning_rate": 1e300)");
  const Run r = run(train(tmp.path / "lr.json", tmp.path / "run"));
  CHECK(r.code == 1);
  CHECK_THAT(r.out, Catch::Contains("lr.json: learning_rate: must be in (0, 1]"));
  CHECK_FALSE(fs::exists(tmp.path / "run"));
  write_tiny_config(tmp.path / "std.json", R"(, "init_log_std": 1000)");
  CHECK_THAT(run(train(tmp.path / "std.json", tmp.path / "run")).out,
             Catch::Contains("init_log_std: must be in [-5, 5]"));
  write_tiny_config(tmp.path / "dup.json", R"(, "num_envs": 8)");
  CHECK_THAT(run(train(tmp.path / "dup.json", tmp.path / "run")).out,
             Catch::Contains("dup.json: num_envs: duplicate key"));
  // Usage errors exit 2, a negative seed among them.
  write_tiny_config(tmp.path / "ok.json");
  const Run seed = run(train(tmp.path / "ok.json", tmp.path / "run", "--seed -1"));
  CHECK(seed.code == 2);
  CHECK_THAT(seed.out, Catch::Contains("--seed") && Catch::Contains("expected a whole number"));
  const Run steps = run(train(tmp.path / "ok.json", tmp.path / "run", "--steps nan"));
  CHECK(steps.code == 2);
  CHECK_THAT(steps.out, Catch::Contains("expected a finite number > 0, got 'nan'"));
  CHECK(run("navenv-train --config").code == 2);
  CHECK(run("navenv-eval --no-such-flag").code == 2);
  CHECK_FALSE(fs::exists(tmp.path / "run"));
}

TEST_CASE("navenv-train refuses an --out that holds a run unless --resume or --overwrite") {
  TempDir tmp("train-out");
  write_tiny_config(tmp.path / "c.json");
  const fs::path out = tmp.path / "run";
  REQUIRE(run(train(tmp.path / "c.json", out)).code == 0);
  const std::string metrics = read_file(out / "metrics.csv");
  const Run again = run(train(tmp.path / "c.json", out));
  CHECK(again.code == 1);
  CHECK_THAT(again.out, Catch::Contains("--out " + out.string() + " holds an earlier run") &&
                            Catch::Contains("--overwrite"));
  CHECK(read_file(out / "metrics.csv") == metrics);
  CHECK(fs::exists(out / "checkpoints" / "iter_000003.json"));
  // --overwrite starts afresh: the earlier run's files go.
  REQUIRE(run(train(tmp.path / "c.json", out, "--steps 128 --overwrite")).code == 0);
  CHECK_FALSE(fs::exists(out / "checkpoints" / "iter_000003.json"));
  CHECK(fs::exists(out / "checkpoints" / "iter_000001.json"));
  // --resume continues it.
  CHECK(run(train(tmp.path / "c.json", out,
                  "--steps 256 --resume " + (out / "checkpoint.json").string()))
            .code == 0);
  CHECK(fs::exists(out / "checkpoints" / "iter_000002.json"));
}

TEST_CASE("a run that diverges stops naming the iteration and keeps its last finite checkpoint") {
  TempDir tmp("train-diverge");
  write_tiny_config(tmp.path / "c.json");
  const fs::path out = tmp.path / "run";
  REQUIRE(run(train(tmp.path / "c.json", out)).code == 0);
  // Finite but huge critic weights on saturated inputs: the values overflow to inf, the
  // advantages become NaN in the next update.
  nlohmann::json j;
  Learner l = learner_of(out / "checkpoint.json", j);
  saturate_observations(l);
  for (float& w : l.critic.params()) w = 3e38f;
  const fs::path bad = tmp.path / "huge.json";
  navenv::write_json_atomic(checkpoint_to_json(l, j.at("meta")), bad.string());
  const std::string checkpoint = read_file(out / "checkpoint.json");
  const std::string policy = read_file(out / "policy.json");
  const Run r = run(train(tmp.path / "c.json", out, "--steps 768 --resume " + bad.string()));
  CHECK(r.code == 1);
  CHECK_THAT(r.out, Catch::Contains("iteration 4: training diverged, non-finite") &&
                        Catch::Contains("not saved, " + (out / "checkpoint.json").string() +
                                        " keeps iteration 3"));
  CHECK(read_file(out / "checkpoint.json") == checkpoint);
  CHECK(read_file(out / "policy.json") == policy);
  CHECK_FALSE(fs::exists(out / "checkpoints" / "iter_000004.json"));
}

TEST_CASE("navenv-eval in-process refuses a policy whose actions are not finite") {
  TempDir tmp("eval-nan");
  write_tiny_config(tmp.path / "c.json");
  const fs::path out = tmp.path / "run";
  REQUIRE(run(train(tmp.path / "c.json", out)).code == 0);
  nlohmann::json j;
  Learner l = learner_of(out / "checkpoint.json", j);
  saturate_observations(l);
  // Finite weights whose products overflow with both signs in every row: inf - inf is NaN.
  const auto p = l.policy.net.params();
  for (std::size_t i = 0; i < p.size(); ++i) p[i] = i % 3 == 1 ? -3e38f : 3e38f;
  const fs::path nan_policy = tmp.path / "nan_actions.json";
  navenv::write_json_atomic(policy_to_json(l, j.at("meta")), nan_policy.string());
  // On the generic kernel: with FMA (avx2-fma) a sum that reached inf stays inf, since
  // fma(a, b, inf) is inf for finite a and b, so finite weights cannot make a NaN there.
  ::setenv("NAVENV_KERNEL", "generic", 1);
  const Run r = run("navenv-eval --policy " + nan_policy.string() + " --dataset " + kDataset +
                    " --split val --json");
  ::unsetenv("NAVENV_KERNEL");
  CHECK(r.code == 1);
  // (The sign of a NaN printed with %g depends on how it was made.)
  CHECK_THAT(r.out, Catch::Contains("navenv-eval: error: env 0 (val task 0, step 1): non-finite "
                                    "action (") &&
                        Catch::Contains("nan); step refused"));
  // A file with a NaN weight is refused when it is loaded, naming the file and the parameter.
  for (float& w : l.policy.net.params()) w = std::numeric_limits<float>::quiet_NaN();
  const fs::path nan_weights = tmp.path / "nan_weights.json";
  navenv::write_json_atomic(policy_to_json(l, j.at("meta")), nan_weights.string());
  const Run w = run("navenv-eval --policy " + nan_weights.string() + " --dataset " + kDataset);
  CHECK(w.code == 1);
  CHECK_THAT(w.out, Catch::Contains(nan_weights.string() +
                                    ": actor.params: non-finite value nan at index 0"));
}

TEST_CASE("NAVENV_KERNEL picks the matrix kernel; an unknown name is refused with the choices") {
  const std::string policy = std::string(NAVENV_SOURCE_DIR) + "/agent/policies/ppo-safety.json";
  const std::string eval =
      "navenv-eval --policy " + policy + " --dataset " + kDataset + " --split val --json";
  ::setenv("NAVENV_KERNEL", "avx512", 1);
  const Run bad = run(eval);
  ::setenv("NAVENV_KERNEL", "generic", 1);
  const Run generic = run(eval);
  ::unsetenv("NAVENV_KERNEL");
  CHECK(bad.code == 1);
  CHECK_THAT(bad.out, Catch::Contains("NAVENV_KERNEL=avx512: expected auto, avx2-fma or generic"));
  CHECK(generic.code == 0);
  CHECK_THAT(generic.out, Catch::Contains("\"success_rate\""));
}
