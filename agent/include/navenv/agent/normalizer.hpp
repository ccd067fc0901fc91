#pragma once
/// @file normalizer.hpp
/// Running statistics for the learner's inputs: observation normalisation (saved with the
/// policy, so evaluation sees what training saw) and reward scaling by the running std of the
/// discounted return (CleanRL's NormalizeObservation / NormalizeReward). Welford/Chan merging in
/// double; no allocation after construction.

#include <cstdint>
#include <vector>

namespace navenv::agent {

/// Per-dimension running mean and variance (Chan et al.'s parallel form of Welford's update).
/// Starts as mean 0, var 1 with a tiny prior count, like CleanRL, so the first batch dominates.
struct RunningMeanStd {
  explicit RunningMeanStd(int dim = 0);
  /// Merges `n` samples, row-major n x dim (one sample per row) with sample stride `stride`.
  void update(const float* x, int n, int stride);
  /// Merges n scalars (dim must be 1).
  void update_scalars(const double* x, int n);
  /// Merges the statistics of n samples given by their per-dimension mean and (biased) variance,
  /// e.g. another rank's (Chan's formula; n = 0 changes nothing).
  void merge_moments(double n, const double* mean, const double* var);
  /// No samples yet: count, mean and var 0 (a delta to merge later, not a prior).
  void clear();

  int dim = 0;
  double count = 1e-4;
  std::vector<double> mean, var;
  std::vector<double> scratch_mean, scratch_m2;  // per-batch moments (no allocation in update)
};

/// Observation normaliser: clip((x - mean) / sqrt(var + 1e-8), +-clip).
struct ObsNormalizer {
  ObsNormalizer(int dim = 0, bool enabled = true, double clip = 10.0);
  /// Merges n observations (n x dim, contiguous rows) into the statistics (if enabled).
  void update(const float* obs, int n);
  /// Writes n normalised observations; identity when disabled.
  template <class T>
  void normalize(const float* obs, int n, T* out) const;

  bool enabled = true;
  double clip = 10.0;
  RunningMeanStd rms;
};

/// Reward scaling: r / sqrt(var(G) + 1e-8) clipped, where G is each env's running discounted
/// return (reset at episode ends).
struct RewardScaler {
  RewardScaler(int num_envs = 0, bool enabled = true, double gamma = 0.99, double clip = 10.0);
  /// Scales rewards of envs [first, first + n) in place in `out` (from `reward`), then resets the
  /// returns of envs whose episode ended (done[i] != 0). The returns also go into `delta` when
  /// given (a data-parallel learner's statistics since the ranks last merged them).
  void scale(int first, int n, const float* reward, const std::uint8_t* done, float* out,
             RunningMeanStd* delta = nullptr);

  bool enabled = true;
  double gamma = 0.99, clip = 10.0;
  std::vector<double> returns;
  RunningMeanStd rms{1};
};

}  // namespace navenv::agent
