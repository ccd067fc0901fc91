// navenv._agent: the learner's tables for learners in Python (the metrics.csv columns), so that
// they write what navenv-train writes without a second copy of the list.
#include <pybind11/pybind11.h>

#include "navenv/agent/metrics.hpp"

namespace py = pybind11;

PYBIND11_MODULE(_agent, m) {
  m.doc() = "navenv's C++ learner tables (use navenv.agent, not this module)";
  m.def("metrics_csv_header", &navenv::agent::metrics_csv_header);
}
