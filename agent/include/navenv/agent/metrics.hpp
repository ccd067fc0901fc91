#pragma once
/// @file metrics.hpp
/// The columns of a run's metrics.csv, one table for the header and the rows. A learner in
/// another language writes the same columns in this order with the same printf conversions.

#include <cstdint>
#include <optional>
#include <string>

namespace navenv::agent {

/// One row of metrics.csv: one training iteration. The fields are named like their columns.
struct MetricsRow {
  std::int64_t iteration = 0;      ///< iterations completed
  std::int64_t env_steps = 0;      ///< env steps so far (all envs of all ranks)
  double wall_time_s = 0;          ///< since training (this process) started
  double steps_per_s = 0;          ///< batch (of all ranks) / (rollout + update seconds)
  double rollout_steps_per_s = 0;  ///< batch / rollout seconds
  double rollout_s = 0;
  double update_s = 0;
  std::int64_t episodes = 0;  ///< episodes that ended during the iteration (on any rank)
  double mean_return = 0;     ///< means over those episodes (nan if none)
  double mean_episode_cost = 0;
  double mean_episode_length = 0;
  double success_rate = 0;  ///< percent of those episodes
  double collision_rate = 0;
  double timeout_rate = 0;
  double mean_min_clearance = 0;
  double lambda = 0;  ///< the update's (UpdateStats)
  double learning_rate = 0;
  double pg_loss = 0;
  double v_loss = 0;
  double c_loss = 0;
  double entropy = 0;
  double approx_kl = 0;
  double clipfrac = 0;
  double explained_variance = 0;
  std::int64_t epochs = 0;
  double update_samples_per_s = 0;
  std::int64_t world_size = 1;      ///< learner ranks (mpirun -np R)
  double rank_steps_per_s_min = 0;  ///< the slowest rank's own batch / its iteration seconds
  double rank_steps_per_s_max = 0;  ///< the fastest rank's
};

/// One column: its name in the header, the printf conversion of its value, and its field
/// (exactly one of `real` and `integer` is set; integers are printed as long long).
struct MetricsColumn {
  const char* name;
  const char* format;
  double MetricsRow::*real = nullptr;
  std::int64_t MetricsRow::*integer = nullptr;
  /// Depends on the machine's speed, not only on the seed (left out when runs are compared).
  bool timing = false;
};

namespace metrics_detail {
constexpr MetricsColumn integer(const char* name, std::int64_t MetricsRow::*f) {
  return {name, "%lld", nullptr, f, false};
}
constexpr MetricsColumn real(const char* name, const char* format, double MetricsRow::*f,
                             bool timing = false) {
  return {name, format, f, nullptr, timing};
}
}  // namespace metrics_detail

/// The columns of metrics.csv, in order.
inline constexpr MetricsColumn kMetricsColumns[] = {
    metrics_detail::integer("iteration", &MetricsRow::iteration),
    metrics_detail::integer("env_steps", &MetricsRow::env_steps),
    metrics_detail::real("wall_time_s", "%.3f", &MetricsRow::wall_time_s, true),
    metrics_detail::real("steps_per_s", "%.1f", &MetricsRow::steps_per_s, true),
    metrics_detail::real("rollout_steps_per_s", "%.1f", &MetricsRow::rollout_steps_per_s, true),
    metrics_detail::real("rollout_s", "%.4f", &MetricsRow::rollout_s, true),
    metrics_detail::real("update_s", "%.4f", &MetricsRow::update_s, true),
    metrics_detail::integer("episodes", &MetricsRow::episodes),
    metrics_detail::real("mean_return", "%.4f", &MetricsRow::mean_return),
    metrics_detail::real("mean_episode_cost", "%.4f", &MetricsRow::mean_episode_cost),
    metrics_detail::real("mean_episode_length", "%.2f", &MetricsRow::mean_episode_length),
    metrics_detail::real("success_rate", "%.2f", &MetricsRow::success_rate),
    metrics_detail::real("collision_rate", "%.2f", &MetricsRow::collision_rate),
    metrics_detail::real("timeout_rate", "%.2f", &MetricsRow::timeout_rate),
    metrics_detail::real("mean_min_clearance", "%.4f", &MetricsRow::mean_min_clearance),
    metrics_detail::real("lambda", "%.6f", &MetricsRow::lambda),
    metrics_detail::real("learning_rate", "%.3e", &MetricsRow::learning_rate),
    metrics_detail::real("pg_loss", "%.6f", &MetricsRow::pg_loss),
    metrics_detail::real("v_loss", "%.6f", &MetricsRow::v_loss),
    metrics_detail::real("c_loss", "%.6f", &MetricsRow::c_loss),
    metrics_detail::real("entropy", "%.5f", &MetricsRow::entropy),
    metrics_detail::real("approx_kl", "%.6f", &MetricsRow::approx_kl),
    metrics_detail::real("clipfrac", "%.5f", &MetricsRow::clipfrac),
    metrics_detail::real("explained_variance", "%.4f", &MetricsRow::explained_variance),
    metrics_detail::integer("epochs", &MetricsRow::epochs),
    metrics_detail::real("update_samples_per_s", "%.1f", &MetricsRow::update_samples_per_s, true),
    metrics_detail::integer("world_size", &MetricsRow::world_size),
    metrics_detail::real("rank_steps_per_s_min", "%.1f", &MetricsRow::rank_steps_per_s_min, true),
    metrics_detail::real("rank_steps_per_s_max", "%.1f", &MetricsRow::rank_steps_per_s_max, true),
};

/// The header line: the column names joined by commas (no newline).
std::string metrics_csv_header();

/// One row: each column's value in its format, joined by commas (no newline).
std::string metrics_csv_row(const MetricsRow& row);

/// A run's metrics.csv as a trainer writes it: the header, then one row per iteration, each in
/// the file only while the iteration's checkpoint is too. A trainer appends an iteration's row,
/// then writes its checkpoint, and takes the row back (retract) if that fails; a resumed run
/// drops the rows after its checkpoint's iteration (a row whose checkpoint was never written,
/// say after a SIGKILL between the two). So after any failure the file holds exactly the
/// iterations of the checkpoint. Move-only; the file is closed on destruction.
class MetricsFile {
 public:
  /// Creates or replaces `path` with the header line. With `resume_iteration` K, an existing
  /// file keeps its header and the rows of iterations up to K (in their order), and rows are
  /// appended after them; a missing one is created with the header. Throws std::runtime_error
  /// naming `path` if it cannot be read or written.
  explicit MetricsFile(std::string path, std::optional<std::int64_t> resume_iteration = {});
  MetricsFile(MetricsFile&& o) noexcept;
  MetricsFile& operator=(MetricsFile&& o) noexcept;
  MetricsFile(const MetricsFile&) = delete;
  MetricsFile& operator=(const MetricsFile&) = delete;
  ~MetricsFile();

  /// Appends `line` and a newline (flushed to the OS). If that fails the file is cut back to
  /// its earlier rows and std::runtime_error names the path and the error.
  void append(const std::string& line);
  /// Takes back the row of the last append (its checkpoint could not be written); nothing if
  /// there is none.
  void retract();
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  int fd_ = -1;
  long long size_ = 0;       // bytes in the file
  long long last_row_ = -1;  // where the last appended row starts; -1: none to take back
};

}  // namespace navenv::agent
