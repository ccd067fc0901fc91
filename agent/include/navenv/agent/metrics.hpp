#pragma once
/// @file metrics.hpp
/// The columns of a run's metrics.csv, one table for the header and the rows. A learner in
/// another language writes the same columns in this order with the same printf conversions.

#include <cstdint>
#include <optional>
#include <string>

namespace navenv::agent {

/// The columns of metrics.csv, in order: X(name, kind, printf conversion, timing, meaning).
/// kind is integer (std::int64_t, printed as long long) or real (double). timing: the value
/// depends on the machine's speed, not only on the seed (left out when runs are compared);
/// seeded: it does not. MetricsRow and kMetricsColumns are made from this table.
#define NAVENV_METRICS_COLUMNS(X)                                                                \
  X(iteration, integer, "%lld", seeded, "iterations completed")                                  \
  X(env_steps, integer, "%lld", seeded, "env steps so far (all envs of all ranks)")              \
  X(wall_time_s, real, "%.3f", timing, "since training (this process) started")                  \
  X(steps_per_s, real, "%.1f", timing, "batch (of all ranks) / (rollout + update seconds)")      \
  X(rollout_steps_per_s, real, "%.1f", timing, "batch / rollout seconds")                        \
  X(rollout_s, real, "%.4f", timing, "seconds of the rollout")                                   \
  X(update_s, real, "%.4f", timing, "seconds of the update")                                     \
  X(episodes, integer, "%lld", seeded, "episodes that ended during the iteration (on any rank)") \
  X(mean_return, real, "%.4f", seeded,                                                           \
    "mean return of those episodes (nan if none; so are the means below)")                       \
  X(mean_episode_cost, real, "%.4f", seeded, "mean episode cost")                                \
  X(mean_episode_length, real, "%.2f", seeded, "mean episode length [steps]")                    \
  X(success_rate, real, "%.2f", seeded, "percent of those episodes that succeeded")              \
  X(collision_rate, real, "%.2f", seeded, "percent that collided")                               \
  X(timeout_rate, real, "%.2f", seeded, "percent that timed out")                                \
  X(mean_min_clearance, real, "%.4f", seeded, "mean of their smallest clearance [m]")            \
  X(lambda, real, "%.6f", seeded, "the Lagrange multiplier after the update")                    \
  X(learning_rate, real, "%.3e", seeded, "the update's learning rate")                           \
  X(pg_loss, real, "%.6f", seeded, "policy-gradient loss")                                       \
  X(v_loss, real, "%.6f", seeded, "value loss")                                                  \
  X(c_loss, real, "%.6f", seeded, "cost-value loss")                                             \
  X(entropy, real, "%.5f", seeded, "policy entropy")                                             \
  X(approx_kl, real, "%.6f", seeded, "approximate KL of the update")                             \
  X(clipfrac, real, "%.5f", seeded, "fraction of ratios clipped")                                \
  X(explained_variance, real, "%.4f", seeded, "of the returns by the value net")                 \
  X(epochs, integer, "%lld", seeded, "epochs the update ran")                                    \
  X(update_samples_per_s, real, "%.1f", timing, "samples per second per epoch of the update")    \
  X(world_size, integer, "%lld", seeded, "learner ranks (mpirun -np R)")                         \
  X(rank_steps_per_s_min, real, "%.1f", timing,                                                  \
    "the slowest rank's own batch / its iteration seconds")                                      \
  X(rank_steps_per_s_max, real, "%.1f", timing,                                                  \
    "the fastest rank's own batch / its iteration seconds")

namespace metrics_detail {
using integer = std::int64_t;
using real = double;
constexpr bool timing = true, seeded = false;
}  // namespace metrics_detail

/// One row of metrics.csv: one training iteration. The fields are named like their columns.
struct MetricsRow {
#define NAVENV_X(name, kind, format, timing, meaning) metrics_detail::kind name = 0;
  NAVENV_METRICS_COLUMNS(NAVENV_X)
#undef NAVENV_X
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
  const char* meaning = "";
};

namespace metrics_detail {
constexpr MetricsColumn column(const char* name, const char* format, std::int64_t MetricsRow::*f,
                               bool is_timing, const char* meaning) {
  return {name, format, nullptr, f, is_timing, meaning};
}
constexpr MetricsColumn column(const char* name, const char* format, double MetricsRow::*f,
                               bool is_timing, const char* meaning) {
  return {name, format, f, nullptr, is_timing, meaning};
}
}  // namespace metrics_detail

/// The columns of metrics.csv, in order.
inline constexpr MetricsColumn kMetricsColumns[] = {
#define NAVENV_X(name, kind, format, timing, meaning) \
  metrics_detail::column(#name, format, &MetricsRow::name, metrics_detail::timing, meaning),
    NAVENV_METRICS_COLUMNS(NAVENV_X)
#undef NAVENV_X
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
