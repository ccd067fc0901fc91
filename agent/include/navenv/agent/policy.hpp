#pragma once
/// @file policy.hpp
/// The Gaussian policy: an Mlp for the action mean, a state-independent log-std (the Mlp's extra
/// parameters) and the observation normaliser. The network acts in [-1, 1]^A; actions are
/// clipped there and mapped affinely to the env's physical bounds [low, high].

#include <vector>

#include "navenv/agent/mlp.hpp"
#include "navenv/agent/normalizer.hpp"

namespace navenv::agent {

class Policy {
 public:
  /// low/high: physical action bounds (A each, low < high). max_batch: largest batch any
  /// forward will see (allocation happens here only).
  Policy(int obs_dim, std::vector<float> low, std::vector<float> high,
         const std::vector<int>& hidden, double init_log_std, bool norm_obs, double obs_clip,
         int max_batch);

  int obs_dim() const { return net.in_dim(); }
  int act_dim() const { return net.out_dim(); }
  const float* log_std() const { return net.extra().data(); }

  /// The deterministic action (the mean), for n <= max_batch raw observations (n x obs_dim);
  /// writes n x A physical actions. The normaliser is read, not updated. Allocates nothing.
  void act_mean(const float* obs, int n, float* actions);
  /// Physical actions from unclipped samples u (n x A): clip to [-1, 1], then affine map.
  void to_env(const float* u, int n, float* actions) const;

  Mlp<float> net;
  ObsNormalizer norm;
  std::vector<float> low, high;
  std::vector<int> hidden;

 private:
  std::vector<float> scratch_;  // normalised observations, max_batch x obs_dim
};

}  // namespace navenv::agent
