// navenv-env-bench: the vector env stepped in-process on one core with random actions (drawn
// before timing, cycled); median steps/s over repeats, as JSON with --json.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "navenv/env/config.hpp"
#include "navenv/env/dataset.hpp"
#include "navenv/env/vector_env.hpp"
#include "navenv/util/affinity.hpp"
#include "navenv/util/cli.hpp"
#include "navenv/util/rng.hpp"
#include "navenv/util/stats.hpp"

namespace {

struct EnvBenchOptions {
  std::string dataset;
  std::string config;
  int num_envs = 1;
  double seconds = 5.0;
  int repeats = 5;
  std::uint64_t seed = 0;
  int cpu = -1;
  std::int64_t steps = 0;  // fixed env steps per repeat instead of a time budget (profiling)
  bool json = false;
};

int run_env_bench(const EnvBenchOptions& o) {
  navenv::pin_this_thread(o.cpu);
  const navenv::EnvConfig cfg =
      o.config.empty() ? navenv::EnvConfig{} : navenv::load_env_config(o.config);
  navenv::Scenario sc(navenv::load_dataset(o.dataset, cfg.vehicle), cfg);
  navenv::VecEnv env(sc, {o.num_envs, navenv::Split::train, navenv::TaskOrder::random, o.seed});
  navenv::StepBuffers buf(o.num_envs, sc.obs_dim());
  const navenv::StepOutputs out = buf.view();

  // Random actions drawn before timing (uniform over the action box), cycled.
  constexpr int kTable = 1024;
  navenv::Rng rng(o.seed, 0xBE7C4);
  std::vector<float> actions(static_cast<std::size_t>(kTable) * o.num_envs * 2);
  for (std::size_t i = 0; i < actions.size(); i += 2) {
    actions[i] = static_cast<float>(rng.uniform(-cfg.vehicle.a_max, cfg.vehicle.a_max));
    actions[i + 1] = static_cast<float>(rng.uniform(-cfg.vehicle.omega_max, cfg.vehicle.omega_max));
  }
  env.reset(0, o.num_envs, out);

  using clock = std::chrono::steady_clock;
  std::vector<double> rates;
  std::int64_t episodes = 0;
  const double per_repeat = o.seconds / o.repeats;
  std::size_t row = 0;
  for (int rep = 0; rep < o.repeats; ++rep) {
    std::int64_t steps = 0;
    const auto t0 = clock::now();
    double elapsed = 0;
    while (o.steps > 0 ? steps < o.steps : elapsed < per_repeat) {
      for (int b = 0; b < 64; ++b) {  // check the clock every 64 vector steps
        env.step(0, o.num_envs, actions.data() + row * o.num_envs * 2, out);
        for (int i = 0; i < o.num_envs; ++i) episodes += buf.outcome[i] != 0;
        row = (row + 1) % kTable;
      }
      steps += 64LL * o.num_envs;
      elapsed = std::chrono::duration<double>(clock::now() - t0).count();
    }
    rates.push_back(static_cast<double>(steps) / elapsed);
    if (!o.json)
      std::fprintf(stderr, "repeat %d/%d: %.0f steps/s\n", rep + 1, o.repeats, rates.back());
  }
  const double median = navenv::median_of(rates);
  // Moving obstacles per training task: what a dynamic dataset adds to each step.
  double moving = 0;
  for (const navenv::Task& t : sc.dataset().train) moving += static_cast<double>(t.moving.size());
  moving /= static_cast<double>(sc.dataset().train.size());
  nlohmann::json j{{"bench", "env"},
                   {"dataset", sc.dataset().name},
                   {"num_envs", o.num_envs},
                   {"moving_per_task", moving},
                   {"repeats", o.repeats},
                   {"seconds", o.seconds},
                   {"steps_per_second", median},
                   {"us_per_step", 1e6 / median},
                   {"repeat_steps_per_second", rates},
                   {"episodes", episodes}};
  if (o.json)
    std::cout << j.dump() << '\n';
  else
    std::printf("env %s, %d envs: %.0f steps/s (median of %d), %.3f us/step\n",
                sc.dataset().name.c_str(), o.num_envs, median, o.repeats, 1e6 / median);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"navenv-env-bench: the vector env stepped in-process, random actions, one core"};
  EnvBenchOptions eo;
  app.add_option("--dataset", eo.dataset, "dataset JSON")
      ->required()
      ->check(navenv::cli::non_empty_path());
  app.add_option("--config", eo.config, "env config JSON")->check(navenv::cli::non_empty_path());
  app.add_option("--num-envs", eo.num_envs, "envs in the vector")
      ->check(navenv::cli::integer(1, 1 << 20));
  app.add_option("--seconds", eo.seconds, "total measuring time")->check(navenv::cli::positive());
  app.add_option("--repeats", eo.repeats, "repeats (the median is reported)")
      ->check(navenv::cli::integer(1, 1000));
  app.add_option("--seed", eo.seed, "seed of tasks and actions")
      ->check(navenv::cli::unsigned_integer());
  app.add_option("--cpu", eo.cpu, "pin to this CPU")->check(navenv::cli::cpu(false));
  app.add_option("--steps", eo.steps,
                 "fixed env steps per repeat instead of --seconds (for instruction counts under "
                 "callgrind)")
      ->check(navenv::cli::integer<std::int64_t>(0, std::int64_t{1} << 50));
  app.add_flag("--json", eo.json, "print one JSON object");
  NAVENV_CLI_PARSE(app, argc, argv);
  try {
    return run_env_bench(eo);
  } catch (const std::exception& e) {
    std::cerr << "navenv-env-bench: " << e.what() << '\n';
    return 1;
  }
}
