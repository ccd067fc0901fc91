#include "navenv/train/checkpoints.hpp"

#include <cstdio>
#include <string>

#include "navenv/agent/checkpoint.hpp"
#include "navenv/util/json_file.hpp"

namespace navenv::train {

std::filesystem::path numbered_checkpoint_path(const std::filesystem::path& out,
                                               std::int64_t iteration) {
  char name[64];
  std::snprintf(name, sizeof name, "iter_%06lld.json", static_cast<long long>(iteration));
  return out / "checkpoints" / name;
}

void Checkpoints::save_checkpoint(const agent::Learner& learner) const {
  write_json_atomic(agent::checkpoint_to_json(learner, meta), checkpoint_path().string());
}

void Checkpoints::save_copies(const agent::Learner& learner, bool final_save) const {
  write_json_atomic(agent::policy_to_json(learner, meta), policy_path().string());
  if (!final_save && numbered_checkpoint_due(learner.iteration(), every))
    write_json_atomic(agent::checkpoint_to_json(learner, meta),
                      numbered_path(learner.iteration()).string());
}

void Checkpoints::save(const agent::Learner& learner, bool final_save) const {
  save_checkpoint(learner);
  save_copies(learner, final_save);
}

void commit(const agent::Learner& learner, const agent::MetricsRow& row,
            const Checkpoints& checkpoints, agent::MetricsFile& csv, std::int64_t& committed) {
  const std::string keeps =
      " (" + checkpoints.checkpoint_path().string() + " and " + csv.path() + " keep iteration ";
  try {
    csv.append(agent::metrics_csv_row(row));
    try {
      checkpoints.save_checkpoint(learner);
    } catch (...) {
      csv.retract();
      throw;
    }
  } catch (const std::exception& e) {
    throw SaveFailed("iteration " + std::to_string(learner.iteration()) +
                     " not saved: " + e.what() + keeps + std::to_string(committed) + ")");
  }
  committed = learner.iteration();
  try {
    checkpoints.save_copies(learner, false);
  } catch (const std::exception& e) {
    throw SaveFailed(e.what() + keeps + std::to_string(committed) + ")");
  }
}

}  // namespace navenv::train
