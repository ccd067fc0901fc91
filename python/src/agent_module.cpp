// navenv._agent: the C++ learner's tables and files for learners in Python, so that they read the
// configs, write metrics.csv and the policy files through the one implementation navenv-train and
// navenv-eval use (agent/src/config.cpp, metrics.hpp, checkpoint.cpp). JSON crosses the boundary
// as text (navenv/agent.py parses it); every C++ error comes out as ValueError with its message
// ("<file>: <key>: <what>"). A few pure functions (GAE, the multiplier, the running moments) are
// bound as references the Python learner's tests compare against.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <cstdint>
#include <new>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "navenv/agent/checkpoint.hpp"
#include "navenv/agent/config.hpp"
#include "navenv/agent/gae.hpp"
#include "navenv/agent/lagrange.hpp"
#include "navenv/agent/learner.hpp"
#include "navenv/agent/losses.hpp"
#include "navenv/agent/metrics.hpp"
#include "navenv/agent/normalizer.hpp"
#include "navenv/env/config.hpp"
#include "navenv/util/json_file.hpp"
#include "navenv/util/run_lock.hpp"

#include "guarded.hpp"

namespace py = pybind11;
using namespace navenv::agent;

namespace {

using navenv::python::guarded;

using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;
using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
using U8Array = py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>;
using RowMajor = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

[[noreturn]] void fail(const std::string& what) { throw std::runtime_error(what); }

AgentConfig config_of(const std::string& text, const std::string& source) {
  return agent_config_from_json(navenv::parse_json_text(text, source), source);
}

// ---- configs -------------------------------------------------------------------------------

// The file as navenv-train reads it: the agent's keys, and its optional "env" object.
std::string load_config(const std::string& path) {
  nlohmann::json j = navenv::read_json_file(path, "agent config");
  if (!j.is_object()) fail(path + ": expected a JSON object");
  const navenv::EnvConfig env = navenv::env_config_of_agent_file(j, path);
  j.erase("env");
  const AgentConfig agent = agent_config_from_json(j, path);
  return nlohmann::json{{"agent", to_json(agent)}, {"env", to_json(env)}}.dump();
}

// ---- metrics.csv ---------------------------------------------------------------------------

py::list metrics_columns() {
  py::list out;
  for (const MetricsColumn& c : kMetricsColumns)
    out.append(py::make_tuple(c.name, c.format, c.real ? "real" : "integer", c.timing));
  return out;
}

// A row from a dict holding exactly the columns.
std::string metrics_row(const py::dict& values) {
  MetricsRow row;
  std::size_t found = 0;
  for (const MetricsColumn& c : kMetricsColumns) {
    if (!values.contains(c.name)) fail(std::string("metrics row: missing column '") + c.name + "'");
    const py::handle v = values[c.name];
    try {
      if (c.real)
        row.*c.real = v.cast<double>();
      else
        row.*c.integer = v.cast<std::int64_t>();
    } catch (const py::cast_error&) {
      fail(std::string("metrics row: column '") + c.name + "': expected " +
           (c.real ? "a number" : "an integer") + ", got " +
           py::str(py::repr(v)).cast<std::string>());
    }
    ++found;
  }
  if (found != values.size())
    for (const auto& kv : values) {
      const std::string key = py::str(kv.first).cast<std::string>();
      bool known = false;
      for (const MetricsColumn& c : kMetricsColumns) known = known || key == c.name;
      if (!known) fail("metrics row: unknown column '" + key + "'");
    }
  return metrics_csv_row(row);
}

// ---- policy files --------------------------------------------------------------------------

std::string shape_of(const py::array& a) {
  std::string s = "(";
  // Appended piecewise: `", " + std::to_string(...)` trips GCC 12's -Wstringop-overflow at LTO.
  for (py::ssize_t k = 0; k < a.ndim(); ++k) {
    if (k) s += ", ";
    s += std::to_string(a.shape(k));
  }
  return s + (a.ndim() == 1 ? ",)" : ")");
}

std::vector<float> vector_of(const FloatArray& a, const char* name, std::size_t n) {
  if (a.ndim() != 1 || static_cast<std::size_t>(a.shape(0)) != n)
    fail(std::string("write_policy: ") + name + ": expected shape (" + std::to_string(n) +
         ",), got " + shape_of(a));
  return {a.data(), a.data() + n};
}

// Another learner's actor in the file navenv-eval reads. layers[l] = (W (out, in), b (out,)),
// torch.nn.Linear's layout; the normaliser's moments are float64 as the C++ keeps them.
void write_policy(const std::string& path, const std::string& config_json,
                  const std::vector<std::pair<FloatArray, FloatArray>>& layers,
                  const FloatArray& log_std, const DoubleArray& obs_mean,
                  const DoubleArray& obs_var, double obs_count, const FloatArray& act_low,
                  const FloatArray& act_high, std::int64_t global_step, std::int64_t iteration,
                  const std::string& meta_json) {
  const AgentConfig cfg = config_of(config_json, "write_policy: config");
  const nlohmann::json meta = navenv::parse_json_text(meta_json, "write_policy: meta");
  if (layers.size() != cfg.actor_hidden.size() + 1)
    fail("write_policy: " + std::to_string(layers.size()) +
         " layers, but config.actor_hidden has " + std::to_string(cfg.actor_hidden.size()) +
         " hidden layers (expected " + std::to_string(cfg.actor_hidden.size() + 1) + ")");
  const auto& w0 = layers.front().first;
  if (w0.ndim() != 2) fail("write_policy: layer 0 weight: expected 2 dimensions");
  const int obs_dim = static_cast<int>(w0.shape(1));
  const auto act_dim = static_cast<std::size_t>(layers.back().first.shape(0));
  std::vector<int> sizes{obs_dim};
  sizes.insert(sizes.end(), cfg.actor_hidden.begin(), cfg.actor_hidden.end());
  sizes.push_back(static_cast<int>(act_dim));
  for (std::size_t l = 0; l < layers.size(); ++l) {
    const auto& [w, b] = layers[l];
    const std::string want_w =
        "(" + std::to_string(sizes[l + 1]) + ", " + std::to_string(sizes[l]) + ")";
    if (w.ndim() != 2 || w.shape(0) != sizes[l + 1] || w.shape(1) != sizes[l])
      fail("write_policy: layer " + std::to_string(l) + " weight: expected shape " + want_w +
           " (out, in), got " + shape_of(w));
    if (b.ndim() != 1 || b.shape(0) != sizes[l + 1])
      fail("write_policy: layer " + std::to_string(l) + " bias: expected shape (" +
           std::to_string(sizes[l + 1]) + ",), got " + shape_of(b));
  }
  Policy p(obs_dim, vector_of(act_low, "act_low", act_dim),
           vector_of(act_high, "act_high", act_dim), cfg.actor_hidden, cfg.init_log_std,
           cfg.norm_obs, cfg.obs_clip, 1);
  for (std::size_t l = 0; l < layers.size(); ++l) {
    const int li = static_cast<int>(l);
    const auto& [w, b] = layers[l];
    p.net.weight(li) = Eigen::Map<const RowMajor>(w.data(), w.shape(0), w.shape(1));
    p.net.bias(li) = Eigen::Map<const Eigen::VectorXf>(b.data(), b.shape(0));
  }
  const std::vector<float> ls = vector_of(log_std, "log_std", act_dim);
  std::copy(ls.begin(), ls.end(), p.net.extra().begin());
  const auto d = static_cast<py::ssize_t>(obs_dim);
  if (obs_mean.ndim() != 1 || obs_mean.shape(0) != d)
    fail("write_policy: obs_mean: expected shape (" + std::to_string(d) + ",), got " +
         shape_of(obs_mean));
  if (obs_var.ndim() != 1 || obs_var.shape(0) != d)
    fail("write_policy: obs_var: expected shape (" + std::to_string(d) + ",), got " +
         shape_of(obs_var));
  p.norm.rms.mean.assign(obs_mean.data(), obs_mean.data() + d);
  p.norm.rms.var.assign(obs_var.data(), obs_var.data() + d);
  p.norm.rms.count = obs_count;
  const nlohmann::json j = [&] {
    try {
      return policy_to_json(p, cfg, global_step, iteration, meta);
    } catch (const std::exception& e) {
      throw std::runtime_error(std::string("write_policy: ") + e.what());
    }
  }();
  navenv::write_json_atomic(j, path);
}

// layers[l] = (W (out, in), b (out,)) of a network, as copies.
py::list layers_of(Mlp<float>& net) {
  py::list out;
  for (int l = 0; l < net.num_layers(); ++l) {
    const RowMajor w = net.weight(l);
    py::array_t<float> wa({w.rows(), w.cols()});
    std::copy(w.data(), w.data() + w.size(), wa.mutable_data());
    const auto b = net.bias(l);
    py::array_t<float> ba(b.rows());
    std::copy(b.data(), b.data() + b.rows(), ba.mutable_data());
    out.append(py::make_tuple(wa, ba));
  }
  return out;
}

// A policy or checkpoint file through the C++ loader (what navenv-eval runs).
class PolicyFile {
 public:
  static constexpr int kMaxBatch = 256;
  explicit PolicyFile(const std::string& path) : lp_(load_policy(path, kMaxBatch)) {}

  Policy& policy() { return *lp_.policy; }
  const LoadedPolicy& loaded() const { return lp_; }

  // The deterministic action of n observations (n, obs_dim), in physical units (n, act_dim).
  py::array_t<float> act_mean(const FloatArray& obs) {
    const int D = policy().obs_dim(), A = policy().act_dim();
    if (obs.ndim() != 2 || obs.shape(1) != D)
      fail("act_mean: expected observations of shape (n, " + std::to_string(D) + "), got " +
           shape_of(obs));
    const auto n = obs.shape(0);
    py::array_t<float> out({n, static_cast<py::ssize_t>(A)});
    for (py::ssize_t i = 0; i < n; i += kMaxBatch) {
      const int m = static_cast<int>(std::min<py::ssize_t>(kMaxBatch, n - i));
      policy().act_mean(obs.data() + i * D, m, out.mutable_data() + i * A);
    }
    return out;
  }

  py::list layers() { return layers_of(policy().net); }

 private:
  LoadedPolicy lp_;
};

// ---- the C++ learner -----------------------------------------------------------------------

// The C++ learner over envs the caller steps (all of them in one group): act, record, bootstrap,
// update, as agent/include/navenv/agent/learner.hpp; the learned state and the stored rollout as
// numpy copies, for a Python driver and for the tests that hold another learner against it.
class CppLearner {
 public:
  CppLearner(const std::string& config_json, int obs_dim, std::vector<float> low,
             std::vector<float> high)
      : l_(config_of(config_json, "Learner: config"), obs_dim, std::move(low), std::move(high)) {}

  int num_envs() const { return l_.config().num_envs; }

  // Physical actions (N, A) for the raw observations (N, D) of every env.
  py::array_t<float> act(const FloatArray& obs) {
    need_rows(obs, "act: obs", l_.obs_dim());
    // The C++ learner trusts its caller's order (it writes where the step count points).
    if (acted_) fail("act: called twice without record");
    if (t_ == l_.config().rollout_steps)
      fail("act: the rollout is full (rollout_steps steps): bootstrap and update first");
    py::array_t<float> out(
        {static_cast<py::ssize_t>(num_envs()), static_cast<py::ssize_t>(l_.act_dim())});
    l_.act(0, num_envs(), obs.data(), out.mutable_data());
    acted_ = true;
    return out;
  }

  void record(const FloatArray& reward, const FloatArray& cost, const U8Array& terminated,
              const U8Array& truncated, const FloatArray& final_obs) {
    need_rows(reward, "record: reward", 0);
    need_rows(cost, "record: cost", 0);
    need_rows(terminated, "record: terminated", 0);
    need_rows(truncated, "record: truncated", 0);
    need_rows(final_obs, "record: final_obs", l_.obs_dim());
    if (!acted_) fail("record: no act before it");
    l_.record(0, num_envs(), reward.data(), cost.data(), terminated.data(), truncated.data(),
              final_obs.data());
    acted_ = false;
    ++t_;
  }

  void bootstrap(const FloatArray& obs) {
    need_rows(obs, "bootstrap: obs", l_.obs_dim());
    if (t_ != l_.config().rollout_steps || bootstrapped_)
      fail("bootstrap: expected once, after rollout_steps (" +
           std::to_string(l_.config().rollout_steps) + ") act/record pairs; " + std::to_string(t_) +
           " so far");
    l_.bootstrap(0, num_envs(), obs.data());
    bootstrapped_ = true;
  }

  py::dict update(std::optional<double> mean_episode_cost) {
    if (!l_.rollout_complete())
      fail("update: the rollout is not complete (rollout_steps act/record pairs and a bootstrap)");
    const UpdateStats st = l_.update(mean_episode_cost);
    t_ = 0;
    bootstrapped_ = false;
    py::dict d;
#define NAVENV_X(type, name, meaning) d[#name] = st.name;
    NAVENV_UPDATE_STATS(NAVENV_X)
#undef NAVENV_X
    return d;
  }

  // The stored rollout, (T, N, ...) copies; values have T + 1 rows (the bootstrap last).
  py::dict rollout() const {
    const Learner::RolloutView v = l_.rollout_view();
    const auto T = static_cast<py::ssize_t>(l_.config().rollout_steps);
    const auto N = static_cast<py::ssize_t>(num_envs());
    auto arr = [](std::span<const float> s, std::vector<py::ssize_t> shape) {
      py::array_t<float> a(shape);
      std::copy(s.begin(), s.end(), a.mutable_data());
      return a;
    };
    py::dict d;
    d["obs_normalized"] = arr(v.obs_normalized, {T, N, l_.obs_dim()});
    d["actions_unclipped"] = arr(v.actions_unclipped, {T, N, l_.act_dim()});
    d["logprob"] = arr(v.logprob, {T, N});
    d["values"] = arr(v.values, {T + 1, N});
    d["cost_values"] = arr(v.cost_values, {T + 1, N});
    d["rewards"] = arr(v.rewards, {T, N});
    return d;
  }

  // layers[l] = (W (out, in), b (out,)) of "actor", "critic" or "cost_critic".
  py::list layers(const std::string& net) {
    if (net == "actor") return layers_of(l_.policy.net);
    if (net == "critic") return layers_of(l_.critic);
    if (net == "cost_critic") return layers_of(l_.cost_critic);
    fail("layers: expected 'actor', 'critic' or 'cost_critic', got '" + net + "'");
  }

  Learner& learner() { return l_; }

 private:
  // (N,) or, with width > 0, (N, width).
  void need_rows(const py::array& a, const char* name, int width) const {
    const auto N = static_cast<py::ssize_t>(num_envs());
    const bool ok = width > 0 ? a.ndim() == 2 && a.shape(0) == N && a.shape(1) == width
                              : a.ndim() == 1 && a.shape(0) == N;
    if (!ok)
      fail(std::string(name) + ": expected shape (" + std::to_string(N) +
           (width > 0 ? ", " + std::to_string(width) + ")" : ",)") + ", got " + shape_of(a));
  }

  Learner l_;
  int t_ = 0;  // act/record pairs of this rollout
  bool acted_ = false, bootstrapped_ = false;
};

// ---- references for the Python learner's tests ---------------------------------------------

// compute_gae over time-major (T, N) arrays; values has T + 1 rows (the bootstrap last).
py::tuple gae(const FloatArray& rewards, const FloatArray& values, const FloatArray& final_values,
              const U8Array& terminated, const U8Array& truncated, double gamma, double lam) {
  if (rewards.ndim() != 2) fail("compute_gae: rewards: expected shape (T, N)");
  const auto T = rewards.shape(0), N = rewards.shape(1);
  auto need = [&](const py::array& a, py::ssize_t rows, const char* name) {
    if (a.ndim() != 2 || a.shape(0) != rows || a.shape(1) != N)
      fail(std::string("compute_gae: ") + name + ": expected shape (" + std::to_string(rows) +
           ", " + std::to_string(N) + "), got " + shape_of(a));
  };
  need(values, T + 1, "values");
  need(final_values, T, "final_values");
  need(terminated, T, "terminated");
  need(truncated, T, "truncated");
  py::array_t<float> adv({T, N}), ret({T, N});
  compute_gae(static_cast<int>(T), static_cast<int>(N), rewards.data(), values.data(),
              final_values.data(), terminated.data(), truncated.data(), gamma, lam,
              adv.mutable_data(), ret.mutable_data());
  return py::make_tuple(adv, ret);
}

// ppo_policy_loss over B samples: (loss, pg_loss, entropy, approx_kl, clipfrac, dL/dmean (B, A),
// dL/dlog_std (A,)).
py::tuple policy_loss(const FloatArray& mean, const FloatArray& log_std, const FloatArray& actions,
                      const FloatArray& old_logp, const FloatArray& adv, double clip, double ent) {
  if (mean.ndim() != 2) fail("ppo_policy_loss: mean: expected shape (B, A)");
  const auto B = mean.shape(0), A = mean.shape(1);
  if (log_std.size() != A || actions.size() != B * A || old_logp.size() != B || adv.size() != B)
    fail("ppo_policy_loss: sizes differ");
  py::array_t<float> dmean({B, A}), dls(A);
  const PolicyLossStats st = ppo_policy_loss(
      mean.data(), log_std.data(), actions.data(), old_logp.data(), adv.data(), static_cast<int>(A),
      static_cast<int>(B), clip, ent, dmean.mutable_data(), dls.mutable_data());
  return py::make_tuple(st.loss, st.pg_loss, st.entropy, st.approx_kl, st.clipfrac, dmean, dls);
}

// The multiplier after each of a sequence of mean episode costs.
std::vector<double> lagrange_trace(const std::string& config_json,
                                   const std::vector<double>& costs) {
  Lagrange g(config_of(config_json, "lagrange_trace: config"));
  std::vector<double> out;
  for (double c : costs) out.push_back(g.update(c));
  return out;
}

// The observation normaliser's moments after merging the batches in turn (each (n, dim)).
py::tuple running_moments(const std::vector<FloatArray>& batches) {
  if (batches.empty()) fail("running_moments: no batches");
  const int dim = static_cast<int>(batches.front().shape(1));
  RunningMeanStd r(dim);
  for (const auto& b : batches) {
    if (b.ndim() != 2 || b.shape(1) != dim) fail("running_moments: batches of different widths");
    r.update(b.data(), static_cast<int>(b.shape(0)), dim);
  }
  return py::make_tuple(r.count, py::array_t<double>(dim, r.mean.data()),
                        py::array_t<double>(dim, r.var.data()));
}

}  // namespace

PYBIND11_MODULE(_agent, m) {
  m.doc() = "navenv's C++ learner tables and files (use navenv.agent, not this module)";
  m.def(
      "load_config",
      [](const std::string& path) { return guarded([&] { return load_config(path); }); },
      "an agent config file (agent/configs/*.json) as JSON text {agent, env}, defaults filled");
  m.def(
      "resolve_config",
      [](const std::string& text, const std::string& source) {
        return guarded([&] { return to_json(config_of(text, source)).dump(); });
      },
      "agent config JSON text -> every field, validated (errors name `source`)");
  m.def("metrics_columns", &metrics_columns,
        "metrics.csv columns in order: (name, printf format, 'real'|'integer', timing)");
  m.def("metrics_csv_header", &metrics_csv_header);
  m.def(
      "metrics_csv_row",
      [](const py::dict& values) { return guarded([&] { return metrics_row(values); }); },
      "one metrics.csv line (no newline) from a dict of every column");
  py::class_<MetricsFile>(m, "MetricsFile")
      .def(py::init([](const std::string& path, std::optional<std::int64_t> resume_iteration) {
             return guarded([&] { return std::make_unique<MetricsFile>(path, resume_iteration); });
           }),
           py::arg("path"), py::arg("resume_iteration") = py::none())
      .def("append",
           [](MetricsFile& f, const std::string& line) { guarded([&] { f.append(line); }); })
      .def("retract", [](MetricsFile& f) { guarded([&] { f.retract(); }); });
  py::class_<navenv::RunLock>(m, "RunLock")
      .def(py::init([](const std::string& folder, const std::string& option) {
             return guarded([&] { return std::make_unique<navenv::RunLock>(folder, option); });
           }),
           py::arg("folder"), py::arg("option") = "--out")
      .def_property_readonly("path", &navenv::RunLock::path)
      .def("release", [](navenv::RunLock& l) { l = navenv::RunLock(); });
  m.def(
      "write_policy",
      [](const std::string& path, const std::string& config_json,
         const std::vector<std::pair<FloatArray, FloatArray>>& layers, const FloatArray& log_std,
         const DoubleArray& obs_mean, const DoubleArray& obs_var, double obs_count,
         const FloatArray& act_low, const FloatArray& act_high, std::int64_t global_step,
         std::int64_t iteration, const std::string& meta_json) {
        guarded([&] {
          write_policy(path, config_json, layers, log_std, obs_mean, obs_var, obs_count, act_low,
                       act_high, global_step, iteration, meta_json);
        });
      },
      py::arg("path"), py::arg("config_json"), py::arg("layers"), py::arg("log_std"),
      py::arg("obs_mean"), py::arg("obs_var"), py::arg("obs_count"), py::arg("act_low"),
      py::arg("act_high"), py::arg("global_step"), py::arg("iteration"), py::arg("meta_json"));
  py::class_<PolicyFile>(m, "PolicyFile")
      .def(py::init([](const std::string& path) {
             return guarded([&] { return std::make_unique<PolicyFile>(path); });
           }),
           py::arg("path"))
      .def("act_mean",
           [](PolicyFile& p, const FloatArray& obs) {
             return guarded([&] { return p.act_mean(obs); });
           })
      .def("layers", &PolicyFile::layers)
      .def_property_readonly("obs_dim", [](PolicyFile& p) { return p.policy().obs_dim(); })
      .def_property_readonly("act_dim", [](PolicyFile& p) { return p.policy().act_dim(); })
      .def_property_readonly("act_low", [](PolicyFile& p) { return p.policy().low; })
      .def_property_readonly("act_high", [](PolicyFile& p) { return p.policy().high; })
      .def_property_readonly("log_std",
                             [](PolicyFile& p) {
                               const auto e = p.policy().net.extra();
                               return std::vector<float>(e.begin(), e.end());
                             })
      .def_property_readonly("obs_mean", [](PolicyFile& p) { return p.policy().norm.rms.mean; })
      .def_property_readonly("obs_var", [](PolicyFile& p) { return p.policy().norm.rms.var; })
      .def_property_readonly("obs_count", [](PolicyFile& p) { return p.policy().norm.rms.count; })
      .def_property_readonly("config_json",
                             [](PolicyFile& p) { return to_json(p.loaded().config).dump(); })
      .def_property_readonly("meta_json", [](PolicyFile& p) { return p.loaded().meta.dump(); })
      .def_property_readonly("global_step", [](PolicyFile& p) { return p.loaded().global_step; })
      .def_property_readonly("iteration", [](PolicyFile& p) { return p.loaded().iteration; });
  py::class_<CppLearner>(m, "Learner")
      .def(py::init([](const std::string& config_json, int obs_dim, std::vector<float> low,
                       std::vector<float> high) {
             return guarded([&] {
               return std::make_unique<CppLearner>(config_json, obs_dim, std::move(low),
                                                   std::move(high));
             });
           }),
           py::arg("config_json"), py::arg("obs_dim"), py::arg("act_low"), py::arg("act_high"))
      .def("act",
           [](CppLearner& l, const FloatArray& obs) { return guarded([&] { return l.act(obs); }); })
      .def("record", [](CppLearner& l, const FloatArray& r, const FloatArray& c, const U8Array& te,
                        const U8Array& tr,
                        const FloatArray& fo) { guarded([&] { l.record(r, c, te, tr, fo); }); })
      .def("bootstrap",
           [](CppLearner& l, const FloatArray& obs) { guarded([&] { l.bootstrap(obs); }); })
      .def(
          "update",
          [](CppLearner& l, std::optional<double> jc) {
            return guarded([&] { return l.update(jc); });
          },
          py::arg("mean_episode_cost") = py::none())
      .def("rollout", &CppLearner::rollout)
      .def("layers", [](CppLearner& l,
                        const std::string& net) { return guarded([&] { return l.layers(net); }); })
      .def_property_readonly("log_std",
                             [](CppLearner& l) {
                               const auto e = l.learner().policy.net.extra();
                               return std::vector<float>(e.begin(), e.end());
                             })
      .def_property_readonly("obs_mean",
                             [](CppLearner& l) { return l.learner().policy.norm.rms.mean; })
      .def_property_readonly("obs_var",
                             [](CppLearner& l) { return l.learner().policy.norm.rms.var; })
      .def_property_readonly("reward_var",
                             [](CppLearner& l) { return l.learner().reward_scaler.rms.var[0]; })
      .def_property_readonly("lagrange_multiplier",
                             [](CppLearner& l) { return l.learner().lambda(); })
      .def_property_readonly("global_step", [](CppLearner& l) { return l.learner().global_step(); })
      .def_property_readonly("iteration", [](CppLearner& l) { return l.learner().iteration(); });
  m.def(
      "compute_gae",
      [](const FloatArray& r, const FloatArray& v, const FloatArray& fv, const U8Array& te,
         const U8Array& tr, double gamma,
         double lam) { return guarded([&] { return gae(r, v, fv, te, tr, gamma, lam); }); },
      "the C++ GAE over time-major (T, N) arrays -> (advantages, returns)");
  m.def(
      "ppo_policy_loss",
      [](const FloatArray& mean, const FloatArray& ls, const FloatArray& a, const FloatArray& lp,
         const FloatArray& adv, double clip, double ent) {
        return guarded([&] { return policy_loss(mean, ls, a, lp, adv, clip, ent); });
      },
      "the C++ clipped surrogate: (loss, pg_loss, entropy, approx_kl, clipfrac, dmean, dlog_std)");
  m.def(
      "lagrange_trace",
      [](const std::string& cfg, const std::vector<double>& costs) {
        return guarded([&] { return lagrange_trace(cfg, costs); });
      },
      "the C++ multiplier after each mean episode cost");
  m.def(
      "running_moments",
      [](const std::vector<FloatArray>& b) { return guarded([&] { return running_moments(b); }); },
      "the C++ RunningMeanStd (count, mean, var) after merging the batches in turn");
}
