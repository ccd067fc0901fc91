// navenv-agent-bench: learner speed without envs (synthetic rollouts of the real sizes).
// Prints one JSON object: update throughput (samples per second per epoch) and the FLOP rate it
// means against the kernel's measured peak on one and on all threads, act() per step of a group,
// and the deterministic policy's per-observation inference; medians over repeats.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <thread>
#include <vector>

#include "navenv/agent/checkpoint.hpp"
#include "navenv/agent/learner.hpp"
#include "navenv/util/cli.hpp"
#include "navenv/util/rng.hpp"

using namespace navenv::agent;
using Clock = std::chrono::steady_clock;

namespace {
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}
double secs(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}
// Multiply-adds of one sample through a network {in, hidden..., out} in the update: forward
// (W a), weight gradient (dz a^T) and, above the first layer, the input gradient (W^T dz).
double update_flops(const std::vector<int>& sizes) {
  double f = 0;
  for (std::size_t l = 0; l + 1 < sizes.size(); ++l) {
    const double io = static_cast<double>(sizes[l]) * sizes[l + 1];
    f += 2 * io + 2 * io + (l > 0 ? 2 * io : 0);
  }
  return f;
}
// A kernel's peak with `threads` threads at once (each on whichever CPU the mask gives it).
double peak(const char* kernel, int threads, double seconds) {
  std::vector<double> each(static_cast<std::size_t>(threads));
  std::vector<std::thread> ts;
  for (int i = 0; i < threads; ++i)
    ts.emplace_back(
        [&, i] { each[static_cast<std::size_t>(i)] = mlp_kernel_peak_flops(seconds, kernel); });
  for (auto& t : ts) t.join();
  double sum = 0;
  for (double x : each) sum += x;
  return sum;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"navenv-agent-bench: learner update and inference speed (JSON on stdout)"};
  std::string config_path;
  int repeats = 5, obs_dim = 49;
  double peak_seconds = 0.5;
  app.add_option("--config", config_path, "agent config JSON (default: the built-in defaults)")
      ->check(navenv::cli::non_empty_path())
      ->check(CLI::ExistingFile);
  app.add_option("--repeats", repeats, "updates to time (median reported)")
      ->check(navenv::cli::integer(1, 1000))
      ->capture_default_str();
  app.add_option("--obs-dim", obs_dim, "observation size")
      ->check(navenv::cli::integer(1, 100000))
      ->capture_default_str();
  app.add_option("--peak-seconds", peak_seconds, "duration of each peak measurement (0: skip it)")
      ->check(navenv::cli::range(0.0, 60.0))
      ->capture_default_str();
  NAVENV_CLI_PARSE(app, argc, argv);
  try {
    AgentConfig cfg;
    if (!config_path.empty()) {
      auto j = navenv::read_json_file(config_path, "agent config");
      j.erase("env");
      cfg = agent_config_from_json(j, config_path);
    }
    cfg.total_steps = static_cast<std::int64_t>(cfg.batch_size()) * (repeats + 2);
    Learner l(cfg, obs_dim, {-5.0f, -0.2617994f}, {5.0f, 0.2617994f});
    const int N = cfg.num_envs, G = cfg.groups, g = N / G, T = cfg.rollout_steps;
    navenv::Rng rng(1);
    std::vector<float> obs(static_cast<std::size_t>(N) * obs_dim),
        act(static_cast<std::size_t>(N) * 2), rew(static_cast<std::size_t>(N)),
        cost(static_cast<std::size_t>(N));
    std::vector<std::uint8_t> term(static_cast<std::size_t>(N)), trunc(static_cast<std::size_t>(N));
    std::vector<double> update_sps, act_us, act_mean_us;
    for (int r = 0; r < repeats + 1; ++r) {  // the first round warms up and is not counted
      double t_act = 0;
      for (int t = 0; t < T; ++t)
        for (int first = 0; first < N; first += g) {
          for (auto& x : obs) x = static_cast<float>(5.0 * rng.uniform());
          for (int i = 0; i < g; ++i) {
            rew[static_cast<std::size_t>(first + i)] = static_cast<float>(rng.normal());
            cost[static_cast<std::size_t>(first + i)] = static_cast<float>(rng.uniform());
            term[static_cast<std::size_t>(first + i)] = rng.uniform() < 0.01;
            trunc[static_cast<std::size_t>(first + i)] = rng.uniform() < 0.004;
          }
          const auto a = Clock::now();
          l.act(first, g, obs.data() + static_cast<std::ptrdiff_t>(first) * obs_dim,
                act.data() + 2 * first);
          t_act += secs(a, Clock::now());
          l.record(first, g, rew.data() + first, cost.data() + first, term.data() + first,
                   trunc.data() + first, obs.data() + static_cast<std::ptrdiff_t>(first) * obs_dim);
        }
      for (int first = 0; first < N; first += g)
        l.bootstrap(first, g, obs.data() + static_cast<std::ptrdiff_t>(first) * obs_dim);
      const UpdateStats st = l.update(5.0);
      if (r == 0) continue;
      update_sps.push_back(st.samples_per_second);
      act_us.push_back(1e6 * t_act / (T * G));
      const auto a = Clock::now();
      for (int k = 0; k < 1000; ++k) l.policy.act_mean(obs.data(), 1, act.data());
      act_mean_us.push_back(1e6 * secs(a, Clock::now()) / 1000);
    }
    nlohmann::ordered_json out;
    out["benchmark"] = "navenv-agent-bench";
    out["config"] = config_path.empty() ? "defaults" : config_path;
    out["algorithm"] = cfg.uses_cost() ? "lppo" : "ppo";
    out["obs_dim"] = obs_dim;
    out["num_envs"] = N;
    out["groups"] = G;
    out["batch"] = cfg.batch_size();
    out["minibatch"] = cfg.minibatch_size();
    out["epochs"] = cfg.update_epochs;
    out["actor_hidden"] = cfg.actor_hidden;
    out["critic_hidden"] = cfg.critic_hidden;
    out["update_threads"] = cfg.update_threads;
    out["kernel"] = mlp_kernel();
    out["repeats"] = repeats;
    out["update_samples_per_s_median"] = median(update_sps);
    std::vector<int> actor{obs_dim}, critic{obs_dim};
    actor.insert(actor.end(), cfg.actor_hidden.begin(), cfg.actor_hidden.end());
    actor.push_back(2);
    critic.insert(critic.end(), cfg.critic_hidden.begin(), cfg.critic_hidden.end());
    critic.push_back(1);
    const double fps = update_flops(actor) + update_flops(critic) * (cfg.uses_cost() ? 2 : 1);
    out["update_flops_per_sample"] = fps;
    out["update_gflops"] = fps * median(update_sps) / 1e9;
    if (peak_seconds > 0) {
      // The kernel in use, then the AVX2 and AVX-512 FMA peaks, so one run gives the fraction
      // of both (each 0 where the CPU lacks it).
      const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
      const double rate = fps * median(update_sps);
      const int used = cfg.update_threads > 1 ? hw : 1;
      const double p1 = peak(nullptr, 1, peak_seconds), pn = peak(nullptr, hw, peak_seconds);
      out["peak_gflops_1_thread"] = p1 / 1e9;
      out["peak_threads"] = hw;
      out["peak_gflops_all_threads"] = pn / 1e9;
      out["update_fraction_of_peak"] = rate / (used > 1 ? pn : p1);
      for (const char* k : {"avx2-fma", "avx512"}) {
        const double pk = peak(k, used, peak_seconds);
        const std::string key = std::string(k) == "avx512" ? "avx512" : "avx2";
        out["peak_gflops_" + key + "_update_threads"] = pk / 1e9;
        out["update_fraction_of_" + key + "_peak"] = pk > 0 ? rate / pk : 0.0;
      }
    }
    out["update_seconds_per_epoch_median"] = cfg.batch_size() / median(update_sps);
    out["act_group_us_median"] = median(act_us);
    out["act_per_env_us_median"] = median(act_us) / g;
    out["act_mean_single_obs_us_median"] = median(act_mean_us);
    std::cout << out.dump() << '\n';
  } catch (const std::exception& e) {
    std::fprintf(stderr, "navenv-agent-bench: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
