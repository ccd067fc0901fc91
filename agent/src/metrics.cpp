#include "navenv/agent/metrics.hpp"

#include <cstdio>

namespace navenv::agent {

std::string metrics_csv_header() {
  std::string s;
  for (const MetricsColumn& c : kMetricsColumns) {
    if (!s.empty()) s += ',';
    s += c.name;
  }
  return s;
}

std::string metrics_csv_row(const MetricsRow& row) {
  std::string s;
  char buf[512];  // the longest %.6f of a double is about 320 characters
  for (const MetricsColumn& c : kMetricsColumns) {
    if (&c != kMetricsColumns) s += ',';
    // Each column printed on its own gives the bytes of one snprintf over the whole row.
    const int n =
        c.real ? std::snprintf(buf, sizeof buf, c.format, row.*c.real)
               : std::snprintf(buf, sizeof buf, c.format, static_cast<long long>(row.*c.integer));
    s.append(buf, static_cast<std::size_t>(n));
  }
  return s;
}

}  // namespace navenv::agent
