#pragma once
/// @file run_folder.hpp
/// A training run's folder (runs/X): config.json, env_config.json, metrics.csv,
/// checkpoint.json, policy.json, checkpoints/iter_N.json and server.log. One trainer at a time
/// holds it (util/run_lock.hpp); an earlier run in it is continued or replaced, never mixed with
/// a new one.
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "navenv/util/run_lock.hpp"

namespace navenv::train {

/// What to do with an earlier run in the folder.
enum class EarlierRun {
  refuse,    ///< a new run needs an empty folder (the default)
  resume,    ///< --resume: the earlier run continues; its files stay
  overwrite  ///< --overwrite: its files are removed first
};

/// The files of a run in `out` (none when it is new).
std::vector<std::filesystem::path> run_files(const std::filesystem::path& out);

/// A claimed run folder: locked for as long as this object lives.
class RunFolder {
 public:
  RunFolder() = default;
  /// Locks `out` (creating it), applies `earlier` to an earlier run, creates checkpoints/ and
  /// writes env_config.json (a spawned server reads it). `option` names the folder in errors;
  /// `resumable`: the trainer can continue a run (--resume), so the refusal offers it.
  /// Throws std::runtime_error naming the folder and what to do if `earlier` is refuse and an
  /// earlier run is there, or if another trainer holds the lock.
  RunFolder(const std::filesystem::path& out, EarlierRun earlier, const nlohmann::json& env_config,
            const std::string& option = "--out", bool resumable = true);

  const std::filesystem::path& path() const { return out_; }
  std::filesystem::path env_config_path() const { return out_ / "env_config.json"; }
  std::filesystem::path config_path() const { return out_ / "config.json"; }
  std::filesystem::path metrics_path() const { return out_ / "metrics.csv"; }

 private:
  std::filesystem::path out_;
  RunLock lock_;
};

}  // namespace navenv::train
