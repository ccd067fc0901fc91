// navenv._train: the training harness of navenv::train (train/) for learners in Python, so that a
// Python learner sums episodes, claims its run folder, schedules its checkpoints and builds its
// metrics rows with the code navenv-train runs. navenv/train.py wraps it; C++ errors come out as
// ValueError with their message.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cstdint>
#include <iterator>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>

#include "navenv/agent/metrics.hpp"
#include "navenv/env/episode_stats.hpp"
#include "navenv/train/checkpoints.hpp"
#include "navenv/train/metrics_row.hpp"
#include "navenv/train/run_folder.hpp"
#include "navenv/util/json_file.hpp"

#include "guarded.hpp"

namespace py = pybind11;
using navenv::EpisodeStats;

namespace {

using navenv::python::guarded;

template <class T>
using Array = py::array_t<T, py::array::c_style | py::array::forcecast>;

// The rows of a step where mask (all rows without one) and an outcome say an episode ended.
void add_rows(EpisodeStats& s, const Array<std::uint8_t>& outcome,
              const Array<std::int32_t>& length, const Array<float>& ret, const Array<float>& cost,
              const Array<float>& min_clearance, const std::optional<Array<bool>>& mask) {
  const py::ssize_t n = outcome.size();
  for (const py::ssize_t size : {length.size(), ret.size(), cost.size(), min_clearance.size()})
    if (size != n)
      throw py::value_error("EpisodeStats.add: the arrays differ in length (" + std::to_string(n) +
                            " outcomes, " + std::to_string(size) + " values)");
  if (mask && mask->size() != n)
    throw py::value_error("EpisodeStats.add: mask has " + std::to_string(mask->size()) +
                          " rows, the arrays " + std::to_string(n));
  for (py::ssize_t i = 0; i < n; ++i) {
    if (mask && !mask->data()[i]) continue;
    const std::uint8_t o = outcome.data()[i];
    if (o > static_cast<std::uint8_t>(navenv::Outcome::timeout))
      throw py::value_error("EpisodeStats.add: outcome " + std::to_string(o) + " in row " +
                            std::to_string(i) + " is none of 0..3");
    if (o == static_cast<std::uint8_t>(navenv::Outcome::none)) continue;
    s.add(navenv::Episode{static_cast<navenv::Outcome>(o), length.data()[i], ret.data()[i],
                          cost.data()[i], min_clearance.data()[i]});
  }
}

// An update's figures from a dict of agent::UpdateStats's fields by name (NAVENV_UPDATE_STATS):
// every field that metrics_row reads, maybe the others, and no other key.
navenv::agent::UpdateStats update_of(const py::dict& d) {
  // The fields metrics.csv has no column for: accepted and left out.
  static constexpr std::string_view kNotInMetrics[] = {"minibatches", "kl_stop", "first_ratio_min",
                                                       "first_ratio_max"};
  navenv::agent::UpdateStats u;
  std::size_t found = 0;
  auto field = [&](const char* name, auto& member) {
    if (d.contains(name)) {
      member = d[name].cast<std::remove_reference_t<decltype(member)>>();
      ++found;
    } else if (std::find(std::begin(kNotInMetrics), std::end(kNotInMetrics), name) ==
               std::end(kNotInMetrics)) {
      throw py::value_error(std::string("update: missing '") + name + "'");
    }
  };
#define NAVENV_X(type, name, meaning) field(#name, u.name);
  NAVENV_UPDATE_STATS(NAVENV_X)
#undef NAVENV_X
  if (found != d.size())
    for (const auto& kv : d) {
      const std::string k = py::str(kv.first);
      bool known = false;
#define NAVENV_X(type, name, meaning) known = known || k == #name;
      NAVENV_UPDATE_STATS(NAVENV_X)
#undef NAVENV_X
      if (!known) throw py::value_error("update: unknown key '" + k + "'");
    }
  return u;
}

py::dict row_dict(const navenv::agent::MetricsRow& r) {
  py::dict d;
  for (const navenv::agent::MetricsColumn& c : navenv::agent::kMetricsColumns) {
    if (c.real)
      d[c.name] = r.*c.real;
    else
      d[c.name] = r.*c.integer;
  }
  return d;
}

navenv::train::EarlierRun earlier_of(const std::string& s) {
  if (s == "refuse") return navenv::train::EarlierRun::refuse;
  if (s == "resume") return navenv::train::EarlierRun::resume;
  if (s == "overwrite") return navenv::train::EarlierRun::overwrite;
  throw py::value_error("earlier must be 'refuse', 'resume' or 'overwrite' (got '" + s + "')");
}

}  // namespace

PYBIND11_MODULE(_train, m) {
  m.doc() = "navenv's C++ training harness (use navenv.train, not this module)";

  py::class_<EpisodeStats>(m, "EpisodeStats")
      .def(py::init<>())
      .def("add", &add_rows, py::arg("outcome"), py::arg("length"), py::arg("ret"), py::arg("cost"),
           py::arg("min_clearance"), py::arg("mask") = py::none(),
           "adds the rows whose outcome is not none (and, given a mask, where it is true)")
      .def_readonly("episodes", &EpisodeStats::episodes)
      .def_readonly("success", &EpisodeStats::success)
      .def_readonly("collision", &EpisodeStats::collision)
      .def_readonly("timeout", &EpisodeStats::timeout)
      .def_readonly("ret", &EpisodeStats::ret)
      .def_readonly("cost", &EpisodeStats::cost)
      .def_readonly("length", &EpisodeStats::length)
      .def_readonly("min_clearance", &EpisodeStats::min_clearance)
      .def_readonly("success_min_clearance", &EpisodeStats::success_min_clearance)
      .def("mean_return", &EpisodeStats::mean_return)
      .def("mean_cost", &EpisodeStats::mean_cost)
      .def("mean_length", &EpisodeStats::mean_length)
      .def("mean_min_clearance", &EpisodeStats::mean_min_clearance)
      .def("mmc", &EpisodeStats::mmc)
      .def("success_rate", &EpisodeStats::success_rate)
      .def("collision_rate", &EpisodeStats::collision_rate)
      .def("timeout_rate", &EpisodeStats::timeout_rate);

  m.def(
      "metrics_row",
      [](const EpisodeStats& episodes, const py::dict& update, std::int64_t iteration,
         std::int64_t env_steps, std::int64_t batch, double rollout_s, double iteration_s,
         double wall_s) {
        const navenv::agent::UpdateStats u = update_of(update);
        navenv::train::IterationTimes t;
        t.rollout = rollout_s;
        t.iteration = iteration_s;
        t.wall = wall_s;
        return row_dict(navenv::train::metrics_row({iteration, env_steps, batch}, episodes, u, t,
                                                   navenv::agent::single_process()));
      },
      py::arg("episodes"), py::arg("update"), py::kw_only(), py::arg("iteration"),
      py::arg("env_steps"), py::arg("batch"), py::arg("rollout_s"), py::arg("iteration_s"),
      py::arg("wall_s"), "the metrics.csv row (a dict of every column) of one process's iteration");

  py::class_<navenv::train::RunFolder>(m, "RunFolder")
      .def(py::init([](const std::string& out, const std::string& earlier,
                       const std::string& env_config_json, const std::string& option,
                       bool resumable) {
             return guarded([&] {
               return std::make_unique<navenv::train::RunFolder>(
                   out, earlier_of(earlier), navenv::parse_json_text(env_config_json, "env config"),
                   option, resumable);
             });
           }),
           py::arg("out"), py::arg("earlier"), py::arg("env_config_json"),
           py::arg("option") = "--out", py::arg("resumable") = false)
      .def_property_readonly("path",
                             [](const navenv::train::RunFolder& f) { return f.path().string(); })
      .def("release", [](navenv::train::RunFolder& f) { f = navenv::train::RunFolder(); });

  m.def(
      "numbered_checkpoint_path",
      [](const std::string& out, std::int64_t iteration) {
        return navenv::train::numbered_checkpoint_path(out, iteration).string();
      },
      py::arg("out"), py::arg("iteration"));
  m.def("numbered_checkpoint_due", &navenv::train::numbered_checkpoint_due, py::arg("iteration"),
        py::arg("every"));
}
