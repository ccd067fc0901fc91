// navenv._train: the training harness of navenv::train (train/) for learners in Python, so that a
// Python learner sums episodes, claims its run folder, schedules its checkpoints and builds its
// metrics rows with the code navenv-train runs. navenv/train.py wraps it; C++ errors come out as
// ValueError with their message.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>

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

// The fields of agent::UpdateStats that metrics_row reads, by the name a Python learner gives.
struct UpdateField {
  const char* name;
  double navenv::agent::UpdateStats::*real;
  int navenv::agent::UpdateStats::*integer;
};
constexpr UpdateField kUpdateFields[] = {
    {"lambda", &navenv::agent::UpdateStats::lambda, nullptr},
    {"learning_rate", &navenv::agent::UpdateStats::learning_rate, nullptr},
    {"pg_loss", &navenv::agent::UpdateStats::pg_loss, nullptr},
    {"v_loss", &navenv::agent::UpdateStats::v_loss, nullptr},
    {"c_loss", &navenv::agent::UpdateStats::c_loss, nullptr},
    {"entropy", &navenv::agent::UpdateStats::entropy, nullptr},
    {"approx_kl", &navenv::agent::UpdateStats::approx_kl, nullptr},
    {"clipfrac", &navenv::agent::UpdateStats::clipfrac, nullptr},
    {"explained_variance", &navenv::agent::UpdateStats::explained_variance, nullptr},
    {"seconds", &navenv::agent::UpdateStats::seconds, nullptr},
    {"samples_per_second", &navenv::agent::UpdateStats::samples_per_second, nullptr},
    {"epochs", nullptr, &navenv::agent::UpdateStats::epochs},
    // Known, not in metrics.csv: accepted and left out.
    {"minibatches", nullptr, nullptr},
    {"kl_stop", nullptr, nullptr},
    {"first_ratio_min", nullptr, nullptr},
    {"first_ratio_max", nullptr, nullptr},
};

// An update's figures: a dict with every field of kUpdateFields that metrics.csv reads, and
// maybe the others; no other key.
navenv::agent::UpdateStats update_of(const py::dict& d) {
  navenv::agent::UpdateStats u;
  for (const UpdateField& f : kUpdateFields) {
    if (!f.real && !f.integer) continue;
    if (!d.contains(f.name)) throw py::value_error(std::string("update: missing '") + f.name + "'");
    if (f.real)
      u.*f.real = d[f.name].cast<double>();
    else
      u.*f.integer = d[f.name].cast<int>();
  }
  for (const auto& kv : d) {
    const std::string k = py::str(kv.first);
    bool known = false;
    for (const UpdateField& f : kUpdateFields) known = known || k == f.name;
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
