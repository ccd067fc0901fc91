#pragma once
/// @file collective.hpp
/// What data-parallel training needs from the other learner ranks, as an interface: the learner
/// calls it and never MPI itself. SingleProcess (one rank) does nothing, so a plain run and a
/// one-rank run go through the same code with the same bytes; navenv-train's MPI implementation
/// (agent/src/mpi_collective.hpp) backs it with Open MPI. Every call is collective: all ranks
/// make the same calls in the same order, from the thread that initialised MPI.

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace navenv::agent {

class Collective {
 public:
  virtual ~Collective() = default;
  /// This process's rank in [0, size()).
  virtual int rank() const = 0;
  /// Ranks taking part (1 for a single process).
  virtual int size() const = 0;
  /// Replaces data[0, n) by its mean over the ranks (a sum then a division by size()).
  virtual void average(float* data, std::size_t n) = 0;
  /// Replaces data[0, n) by its sum over the ranks.
  virtual void sum(double* data, std::size_t n) = 0;
  /// Every rank's data[0, n), rank after rank: size() * n values.
  virtual std::vector<double> allgather(const double* data, std::size_t n) = 0;
  /// Every rank's value, in rank order.
  virtual std::vector<std::uint64_t> allgather(std::uint64_t value) = 0;
  /// Rank 0's bytes on every rank.
  virtual void broadcast(std::string& bytes) = 0;
  /// Where this rank runs ("host", or "host rank r" under MPI), for messages.
  virtual std::string where() const = 0;
};

/// One process, no peers: sums and means are the data itself.
class SingleProcess final : public Collective {
 public:
  int rank() const override { return 0; }
  int size() const override { return 1; }
  void average(float*, std::size_t) override {}
  void sum(double*, std::size_t) override {}
  std::vector<double> allgather(const double* data, std::size_t n) override {
    return {data, data + n};
  }
  std::vector<std::uint64_t> allgather(std::uint64_t value) override { return {value}; }
  void broadcast(std::string&) override {}
  std::string where() const override { return "rank 0"; }
};

/// The process-wide single-process collective (the learner's default).
Collective& single_process();

/// The ranks must train with the same settings: compares an FNV-1a 64 hash of each rank's
/// `settings` (canonical JSON: nlohmann's sorted keys) with one allgather. If they differ, the
/// values are compared key by key (a hash per flattened key, e.g. "gamma", "env.reward.w_goal")
/// and every rank throws SettingsDiffer: rank 0 names each differing rank with its values
/// beside rank 0's (gathered, as rank 0's error may end the job before the others print), a
/// differing rank its own. `settings` holds only what must agree, not
/// what may differ per rank (server names, CPUs, the update threads). Nothing to do for one rank.
void check_same_settings(Collective& comm, const nlohmann::json& settings);

/// check_same_settings' error, on every rank alike.
struct SettingsDiffer : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// The seed of rank r's envs and action noise: the config's seed on rank 0 (so one rank is a
/// plain run), an unrelated stream on the others.
std::uint64_t rank_seed(std::uint64_t seed, int rank);

}  // namespace navenv::agent
