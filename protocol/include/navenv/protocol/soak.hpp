#pragma once
/// @file soak.hpp
/// A long run of navenv-server and one client, to show that nothing leaks or is lost
/// (navenv-soak). It starts a server child, drives it with uniform random actions (autoresets,
/// a fresh client every reconnect_every steps), samples both processes' RSS and open fds, and
/// accounts for every request (the header's completed counter and the server's own per-session
/// counts) and every episode (outcome field, done flags, episode lengths).
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace navenv::protocol {

/// navenv-soak's options (its --help says each).
struct SoakOptions {
  std::string dataset, config;
  long long steps = 100'000'000;
  long long reconnect_every = 10'000'000;
  long long sample_every = 0;  // 0: steps / 50
  int num_envs = 64, groups = 2, server_cpu = -1, client_cpu = -1, spin_us = 100;
  std::uint64_t seed = 0;
  double max_rss_growth_mb = 20.0;
  bool json = false;
};

/// Runs the soak. Returns its figures and samples (navenv-soak --json's object) and fills
/// `problems` with what grew or was lost (empty: the soak passed). Throws std::runtime_error if
/// the server or its client cannot be started.
nlohmann::json run_soak(const SoakOptions& o, std::vector<std::string>& problems);

}  // namespace navenv::protocol
