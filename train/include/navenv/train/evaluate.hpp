#pragma once
/// @file evaluate.hpp
/// navenv-eval's run: the deterministic policy (the action mean) on every task of a split, once
/// each, in this process or on a running navenv-server; the paper's metrics (spec section 9:
/// SR, CR, timeout rate, MMC, mean episode cost) over the split and per map.
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "navenv/env/episode_stats.hpp"

namespace navenv::train {

/// navenv-eval's options (its --help says each).
struct EvalOptions {
  std::string policy;   ///< checkpoint or policy file
  std::string dataset;  ///< required in-process; checked against a server's
  std::string split = "val";
  std::string config;        ///< env config (default: the policy's); in-process only
  std::string trajectories;  ///< folder for <split>_task<NNN>.jsonl; in-process only
  std::string server;        ///< evaluate on this running server
};

/// One task's episode.
struct TaskResult {
  int task = 0;
  Episode episode;
  int map = -1;  ///< the task's map, -1 if the dataset is not known
  /// 1 if a step of the episode overlapped an obstacle exactly (StepResult::contact), 0 if
  /// none did, -1 if not known (through a server).
  int contact = -1;
  /// 1 if the episode ended in a collision with a moving obstacle, 0 if not, -1 if not known
  /// (through a server).
  int moving_collision = -1;
  /// Smallest car-to-moving-obstacle distance over the episode [m]; infinity on a task
  /// without them, nan if not known.
  double min_moving_distance = std::nan("");
};

/// The results of an evaluation.
struct Evaluation {
  std::vector<TaskResult> tasks;  ///< in task order
  std::string source;             ///< the dataset (and the server it came through)
  std::string dataset_hash;
  std::int64_t trained_steps = 0;  ///< the policy's
  bool maps_known = false;         ///< TaskResult::map is set
  /// The env ends episodes by the reference's beam test (CollisionTest::polamp_beams), so an
  /// exact contact can differ from a collision; known in-process only.
  bool beam_collisions = false;
  /// Percent of the tasks whose episode had an exact contact; nan unless every task's is known.
  double contact_rate() const;
  /// Some task of the split has moving obstacles, and the figures below are known (in-process).
  bool moving_known = false;
  /// Percent of the tasks that ended in a collision with a moving obstacle (the rest of the
  /// collision rate is with the map's).
  double moving_collision_rate() const;
  /// Over the successful episodes of tasks with moving obstacles: the mean of their smallest
  /// distance to one (nan without such an episode); the tasks counted.
  double mean_min_moving_distance(int* count = nullptr) const;
  EpisodeStats all() const;
  /// One EpisodeStats per map, in map order (maps without a task of the split are left out).
  std::vector<std::pair<int, EpisodeStats>> per_map() const;
};

/// Runs the evaluation. Throws std::runtime_error (std::invalid_argument for a non-finite
/// action) naming the file, server, task or option at fault.
Evaluation evaluate(const EvalOptions& o);

/// navenv-eval --json's object: policy, dataset, split, the figures, per_map, per_task.
nlohmann::ordered_json evaluation_json(const Evaluation& e, const EvalOptions& o);

/// navenv-eval's table: a row per task, per map (several maps), then the split's figures.
void print_evaluation(const Evaluation& e, const EvalOptions& o);

}  // namespace navenv::train
