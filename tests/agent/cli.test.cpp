// navenv-train and navenv-eval end to end on bad input: configs out of bounds, a reused --out,
// two trainers on one --out, a checkpoint that cannot be written, a run that diverges (the last
// finite checkpoint is kept), a policy whose actions are NaN, an unknown NAVENV_KERNEL.
#include <catch2/catch.hpp>

#include <signal.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "../env/cli_util.hpp"
#include "navenv/agent/checkpoint.hpp"
#include "navenv/agent/learner.hpp"
#include "navenv/util/child_process.hpp"
#include "navenv/util/run_lock.hpp"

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

// The iteration column of a metrics.csv, after its header.
std::vector<std::string> iterations(const fs::path& csv) {
  std::vector<std::string> its;
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) its.push_back(line.substr(0, line.find(',')));
  return its;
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
  CHECK_THAT(steps.out,
             Catch::Contains("--steps: expected a whole number") && Catch::Contains("got 'nan'"));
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

TEST_CASE(
    "a second trainer on a run folder in use is refused, naming the first; a killed one "
    "leaves no lock") {
  TempDir tmp("train-lock");
  write_tiny_config(tmp.path / "c.json");
  write_tiny_config(tmp.path / "long.json");
  const fs::path out = tmp.path / "run";
  navenv::SpawnOptions so;
  so.log_file = (tmp.path / "first.log").string();
  navenv::ChildProcess first = navenv::ChildProcess::spawn(
      std::string(NAVENV_BIN_DIR) + "/navenv-train",
      {"--config", (tmp.path / "long.json").string(), "--in-process", "--dataset", kDataset,
       "--out", out.string(), "--quiet", "--steps", "100000000"},
      so);
  for (int i = 0; i < 3000 && !fs::exists(out / "checkpoint.json"); ++i)  // up to 30 s
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  REQUIRE(fs::exists(out / "checkpoint.json"));
  const std::string holder = "is in use by another trainer (pid " + std::to_string(first.pid());
  // Neither a fresh start, --overwrite (which would delete the first's files) nor --resume.
  for (const std::string& more : {std::string(), std::string("--overwrite"),
                                  "--resume " + (out / "checkpoint.json").string()}) {
    const Run r = run(train(tmp.path / "c.json", out, more));
    CHECK(r.code == 1);
    CHECK_THAT(r.out,
               Catch::Contains("navenv-train: error: --out " + out.string() + " " + holder) &&
                   Catch::Contains("navenv-train --config " + (tmp.path / "long.json").string()));
  }
  CHECK(first.running());
  CHECK(fs::exists(out / "checkpoint.json"));  // --overwrite removed nothing
  // The lock file is not a run file: the folder's listing and --overwrite do not see it.
  CHECK(fs::exists(out / navenv::RunLock::kFileName));
  first.signal(SIGKILL);
  first.wait();
  // The kernel released the dead trainer's lock: the run resumes.
  const Run resumed = run(train(tmp.path / "c.json", out,
                                "--steps 100000 --resume " + (out / "checkpoint.json").string()));
  CHECK(resumed.code == 0);
  CHECK_THAT(resumed.out, !Catch::Contains("in use"));
}

TEST_CASE("a checkpoint that cannot be written leaves metrics.csv at the checkpoint's iteration") {
  TempDir tmp("train-full");
  write_tiny_config(tmp.path / "c.json");
  const fs::path out = tmp.path / "run";
  REQUIRE(run(train(tmp.path / "c.json", out, "--steps 128")).code == 0);
  REQUIRE(iterations(out / "metrics.csv") == std::vector<std::string>{"1"});
  // A full disk at iteration 2: checkpoint.json becomes a link to /dev/full.
  const fs::path first = tmp.path / "iter1.json";
  fs::copy_file(out / "checkpoint.json", first);
  fs::remove(out / "checkpoint.json");
  fs::create_symlink("/dev/full", out / "checkpoint.json");
  const Run full = run(train(tmp.path / "c.json", out, "--steps 512 --resume " + first.string()));
  CHECK(full.code == 1);
  CHECK_THAT(full.out, Catch::Contains("iteration 2 not saved: /dev/full: write failed") &&
                           Catch::Contains("(" + (out / "checkpoint.json").string() + " and " +
                                           (out / "metrics.csv").string() + " keep iteration 1)"));
  CHECK(iterations(out / "metrics.csv") == std::vector<std::string>{"1"});
  CHECK_FALSE(fs::exists(out / "checkpoints" / "iter_000002.json"));
  // The disk has room again: resuming gives each iteration once.
  fs::remove(out / "checkpoint.json");
  fs::copy_file(first, out / "checkpoint.json");
  REQUIRE(run(train(tmp.path / "c.json", out,
                    "--steps 512 --resume " + (out / "checkpoint.json").string()))
              .code == 0);
  CHECK(iterations(out / "metrics.csv") == std::vector<std::string>{"1", "2", "3", "4"});
  // A row whose checkpoint was never written (a trainer killed between the two) goes on resume.
  std::string rows = read_file(out / "metrics.csv");
  const std::string row4 = rows.substr(rows.rfind('\n', rows.size() - 2) + 1);
  std::ofstream(out / "metrics.csv", std::ios::app) << "5" << row4.substr(1) << "6,1";  // 6: cut
  REQUIRE(run(train(tmp.path / "c.json", out,
                    "--steps 640 --resume " + (out / "checkpoint.json").string()))
              .code == 0);
  CHECK(iterations(out / "metrics.csv") == std::vector<std::string>{"1", "2", "3", "4", "5"});
  CHECK(read_file(out / "metrics.csv").rfind(rows, 0) == 0);  // rows 1-4 byte for byte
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
  ::setenv("NAVENV_KERNEL", "avx1024", 1);
  const Run bad = run(eval);
  ::setenv("NAVENV_KERNEL", "generic", 1);
  const Run generic = run(eval);
  ::unsetenv("NAVENV_KERNEL");
  CHECK(bad.code == 1);
  CHECK_THAT(bad.out,
             Catch::Contains("NAVENV_KERNEL=avx1024: expected auto, avx512, avx2-fma or generic"));
  CHECK(generic.code == 0);
  CHECK_THAT(generic.out, Catch::Contains("\"success_rate\""));
}
