// navenv._env: the env side of the Python package (VecEnv in this process, protocol::Client for
// a server). The step fields come from NAVENV_STEP_FIELDS, never listed here.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>
#include <vector>

#include "navenv/env/step_fields.hpp"
#include "navenv/protocol/layout.hpp"

namespace py = pybind11;

PYBIND11_MODULE(_env, m) {
  m.doc() = "navenv's C++ env and protocol client (use the navenv package, not this module)";
  m.attr("protocol_version") = navenv::protocol::kProtocolVersion;
  m.def("layout_hash", &navenv::protocol::layout_hash, "fingerprint of the shared-memory layout");
  m.def("step_field_names", [] {
    std::vector<std::string> names;
#define NAVENV_X(name, type, width, meaning) names.emplace_back(#name);
    NAVENV_STEP_FIELDS(NAVENV_X)
#undef NAVENV_X
    return names;
  });
}
