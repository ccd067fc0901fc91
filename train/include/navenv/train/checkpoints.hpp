#pragma once
/// @file checkpoints.hpp
/// The checkpoint schedule of a run folder and the commit of an iteration: checkpoint.json (what
/// --resume reads) and policy.json after every iteration, checkpoints/iter_N.json every
/// `every` iterations, and the iteration's metrics row kept only with its checkpoint.
#include <cstdint>
#include <filesystem>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "navenv/agent/learner.hpp"
#include "navenv/agent/metrics.hpp"

namespace navenv::train {

/// An iteration's files could not be written; checkpoint.json and metrics.csv keep the last
/// iteration they both hold (the message says which).
struct SaveFailed : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// checkpoints/iter_NNNNNN.json of `iteration` in run folder `out`.
std::filesystem::path numbered_checkpoint_path(const std::filesystem::path& out,
                                               std::int64_t iteration);
/// True when iteration gets a numbered checkpoint: every `every` iterations.
inline bool numbered_checkpoint_due(std::int64_t iteration, int every) {
  return every > 0 && iteration % every == 0;
}

/// Where and how often a run saves its learner.
struct Checkpoints {
  std::filesystem::path out;  ///< the run folder
  nlohmann::json meta;  ///< stored with every checkpoint and policy (env_config, dataset, ...)
  int every = 1;        ///< iterations between checkpoints/iter_N.json

  std::filesystem::path checkpoint_path() const { return out / "checkpoint.json"; }
  std::filesystem::path policy_path() const { return out / "policy.json"; }
  /// checkpoints/iter_NNNNNN.json of iteration `iteration`.
  std::filesystem::path numbered_path(std::int64_t iteration) const {
    return numbered_checkpoint_path(out, iteration);
  }

  /// checkpoint.json.
  void save_checkpoint(const agent::Learner& learner) const;
  /// policy.json and, on the schedule and unless `final_save`, checkpoints/iter_N.json.
  void save_copies(const agent::Learner& learner, bool final_save) const;
  /// Both.
  void save(const agent::Learner& learner, bool final_save) const;
};

/// Writes the iteration's metrics row and its checkpoint: the row stays only if checkpoint.json
/// holds its iteration, so that a resumed run neither repeats nor skips one. `committed` is the
/// last iteration both hold, updated on success. Throws SaveFailed.
void commit(const agent::Learner& learner, const agent::MetricsRow& row,
            const Checkpoints& checkpoints, agent::MetricsFile& csv, std::int64_t& committed);

}  // namespace navenv::train
