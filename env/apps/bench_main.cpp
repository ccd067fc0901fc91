// navenv-bench: throughput benchmarks. `env`: the vector env stepped in-process on one core
// with random actions; median steps/s over repeats.
#include <sched.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <vector>

#include "navenv/env/vector_env.hpp"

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

void pin_cpu(int cpu) {
  if (cpu < 0) return;
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  if (sched_setaffinity(0, sizeof set, &set) != 0)
    throw std::runtime_error("--cpu " + std::to_string(cpu) + ": sched_setaffinity failed");
}

int run_env_bench(const EnvBenchOptions& o) {
  pin_cpu(o.cpu);
  const navenv::EnvConfig cfg = o.config.empty() ? navenv::EnvConfig{} : navenv::load_env_config(o.config);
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
  std::vector<double> sorted = rates;
  std::sort(sorted.begin(), sorted.end());
  const double median = sorted.size() % 2 ? sorted[sorted.size() / 2]
                                          : 0.5 * (sorted[sorted.size() / 2 - 1] + sorted[sorted.size() / 2]);
  nlohmann::json j{{"bench", "env"},
                   {"dataset", sc.dataset().name},
                   {"num_envs", o.num_envs},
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
  CLI::App app{"navenv throughput benchmarks"};
  app.require_subcommand(1);
  EnvBenchOptions eo;
  CLI::App* env = app.add_subcommand("env", "vector env stepped in-process, random actions, one core");
  env->add_option("--dataset", eo.dataset, "dataset JSON")->required();
  env->add_option("--config", eo.config, "env config JSON");
  env->add_option("--num-envs", eo.num_envs, "envs in the vector")->check(CLI::Range(1, 1 << 20));
  env->add_option("--seconds", eo.seconds, "total measuring time")->check(CLI::PositiveNumber);
  env->add_option("--repeats", eo.repeats, "repeats (the median is reported)")->check(CLI::Range(1, 1000));
  env->add_option("--seed", eo.seed, "seed of tasks and actions");
  env->add_option("--cpu", eo.cpu, "pin to this CPU");
  env->add_option("--steps", eo.steps,
                  "fixed env steps per repeat instead of --seconds (for instruction counts under "
                  "callgrind)");
  env->add_flag("--json", eo.json, "print one JSON object");
  CLI11_PARSE(app, argc, argv);
  try {
    if (*env) return run_env_bench(eo);
  } catch (const std::exception& e) {
    std::cerr << "navenv-bench: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
