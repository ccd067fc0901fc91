#pragma once
/// @file stats.hpp
/// The order statistics the benchmarks report: medians of repeats, percentiles of samples.
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace navenv {

/// The median (the mean of the two middle values of an even count). Throws on no value.
inline double median_of(std::vector<double> v) {
  if (v.empty()) throw std::invalid_argument("median of no value");
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

/// The sample at rank floor(p * n) of the sorted samples (the largest for p = 1). Throws on no
/// sample.
inline double percentile(std::vector<double> v, double p) {
  if (v.empty()) throw std::invalid_argument("percentile of no sample");
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(std::min<double>(
      static_cast<double>(v.size() - 1), std::floor(p * static_cast<double>(v.size()))));
  return v[i];
}

}  // namespace navenv
