#include "navenv/env/vector_env.hpp"

#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "navenv/env/action_check.hpp"

namespace navenv {

namespace {
template <class T, class V>
inline void put(T* p, int i, V v) {
  if (p) p[i] = static_cast<T>(v);
}

// Row i of the outputs that a StepResult fills: its table's fields and the outcome.
inline void put_result(const StepOutputs& out, int i, const StepResult& r) {
#define NAVENV_X(name, type) put(out.name, i, r.name);
  NAVENV_STEP_RESULT_FIELDS(NAVENV_X)
#undef NAVENV_X
  put(out.outcome, i, static_cast<std::uint8_t>(r.outcome));
}
}  // namespace

const char* autoreset_name(AutoresetMode m) {
  switch (m) {
    case AutoresetMode::next_step: return "next-step";
    case AutoresetMode::disabled: return "disabled";
    case AutoresetMode::same_step: break;
  }
  return "same-step";
}

AutoresetMode parse_autoreset(std::string_view name) {
  for (auto m : {AutoresetMode::same_step, AutoresetMode::next_step, AutoresetMode::disabled})
    if (name == autoreset_name(m)) return m;
  throw std::invalid_argument("autoreset mode '" + std::string(name) +
                              "': expected 'next-step', 'same-step' or 'disabled'");
}

void check_num_envs(long long num_envs) {
  if (num_envs < 1 || num_envs > kMaxEnvs)
    throw std::invalid_argument("num_envs must be >= 1 and <= " + std::to_string(kMaxEnvs) +
                                " (got " + std::to_string(num_envs) + ")");
}

VecEnv::VecEnv(const Scenario& sc, VecEnvConfig cfg) : sc_(sc), cfg_(cfg) {
  check_num_envs(cfg_.num_envs);
  if (sc_.dataset().tasks(cfg_.split).empty())
    throw std::invalid_argument("dataset '" + sc_.dataset().name + "': split " +
                                split_name(cfg_.split) + " is empty");
  states_.reserve(cfg_.num_envs);
  rngs_.reserve(cfg_.num_envs);
  for (int i = 0; i < cfg_.num_envs; ++i) {
    states_.push_back(make_env_state(sc_));
    rngs_.emplace_back(cfg_.seed, static_cast<std::uint64_t>(i));
  }
  episodes_.assign(cfg_.num_envs, 0);
  forced_task_.assign(cfg_.num_envs, -1);
  ended_.assign(cfg_.num_envs, 0);
}

void VecEnv::check_range(int first, int count, const char* what) const {
  if (first < 0 || count < 0 || first + count > cfg_.num_envs)
    throw std::invalid_argument(std::string(what) + ": env range [" + std::to_string(first) + ", " +
                                std::to_string(first + count) + ") outside [0, " +
                                std::to_string(cfg_.num_envs) + ")");
}

int VecEnv::draw_task(int env) {
  const auto n = static_cast<std::int64_t>(sc_.dataset().tasks(cfg_.split).size());
  int task;
  if (forced_task_[env] >= 0) {
    task = forced_task_[env];
    forced_task_[env] = -1;
  } else if (cfg_.order == TaskOrder::random) {
    task = static_cast<int>(rngs_[env].below(static_cast<std::uint64_t>(n)));
  } else {
    task = static_cast<int>((env + episodes_[env] * cfg_.num_envs) % n);
  }
  ++episodes_[env];
  return task;
}

void VecEnv::set_next_task(int env, int task) {
  check_range(env, 1, "set_next_task");
  if (task < 0 || task >= static_cast<int>(sc_.dataset().tasks(cfg_.split).size()))
    throw std::invalid_argument("task " + std::to_string(task) + " outside split " +
                                split_name(cfg_.split));
  forced_task_[env] = task;
}

void VecEnv::reseed(int first, int count, std::uint64_t seed) {
  check_range(first, count, "reseed");
  for (int e = first; e < first + count; ++e) {
    rngs_[e] = Rng(seed, static_cast<std::uint64_t>(e));
    episodes_[e] = 0;
    forced_task_[e] = -1;
  }
}

void VecEnv::seed_env(int env, std::uint64_t seed) {
  check_range(env, 1, "seed_env");
  rngs_[env] = Rng(seed, 0);
  episodes_[env] = 0;
  forced_task_[env] = -1;
}

// A new episode in env e, written to row i of `out`.
void VecEnv::reset_one(int i, int e, const StepOutputs& out) {
  EnvState& st = states_[e];
  const int task = draw_task(e);
  const double mc =
      reset_env(sc_, st, cfg_.split, task, out.obs + static_cast<std::ptrdiff_t>(i) * obs_dim());
  ended_[e] = 0;
  StepResult r;  // a reset reports nothing but the clearance at the start pose
  r.min_clearance = mc;
  put_result(out, i, r);
  put(out.env_id, i, e);
  put(out.task_id, i, task);
  put(out.next_task_id, i, task);
  put(out.elapsed_step, i, 0);
}

void VecEnv::reset(int first, int count, const StepOutputs& out) {
  check_range(first, count, "reset");
  for (int i = 0; i < count; ++i) reset_one(i, first + i, out);
}

void VecEnv::reset_some(int first, int count, const std::uint8_t* ops, const std::uint64_t* seeds,
                        const StepOutputs& out) {
  check_range(first, count, "reset_some");
  for (int i = 0; i < count; ++i) {
    if (ops[i] > static_cast<std::uint8_t>(ResetOp::reseed))
      throw std::invalid_argument("env " + std::to_string(first + i) + ": reset op " +
                                  std::to_string(ops[i]) +
                                  " is not 0 (keep), 1 (reset) or 2 (reseed); reset refused");
    if (ops[i] == static_cast<std::uint8_t>(ResetOp::reseed) && !seeds)
      throw std::invalid_argument("reset_some: env " + std::to_string(first + i) +
                                  " is to be reseeded but no seeds were given");
  }
  for (int i = 0; i < count; ++i) {
    // One read per op: were `ops` memory someone rewrites meanwhile, a value changed since the
    // check above would still do one of the three things (the server passes its own copy).
    const std::uint8_t op = ops[i];
    if (op == static_cast<std::uint8_t>(ResetOp::keep)) continue;
    if (op == static_cast<std::uint8_t>(ResetOp::reseed)) seed_env(first + i, seeds[i]);
    reset_one(i, first + i, out);
  }
}

void VecEnv::check_actions(int first, int count, const float* actions) const {
  check_range(first, count, "step");
  for (int i = 0; i < count; ++i) {
    // Env by env, each with all its checks: the first env at fault is the one named.
    check_finite_actions(first + i, 1, actions + action_dim * i, action_dim);
    if (states_[first + i].task < 0)
      throw std::invalid_argument("env " + std::to_string(first + i) + ": step before reset");
    if (ended_[first + i] && cfg_.autoreset == AutoresetMode::disabled)
      throw std::invalid_argument("env " + std::to_string(first + i) +
                                  ": its episode has ended and autoreset is disabled; reset it "
                                  "first (reset_mask); step refused");
  }
}

void VecEnv::step(int first, int count, const float* actions, const StepOutputs& out) {
  check_actions(first, count, actions);
  const int d = obs_dim();
  for (int i = 0; i < count; ++i) {
    const int e = first + i;
    if (ended_[e]) {  // next_step: this step starts the next episode instead
      reset_one(i, e, out);
      continue;
    }
    EnvState& st = states_[e];
    float* obs = out.obs + static_cast<std::ptrdiff_t>(i) * d;
    const StepResult r = step_env(sc_, st, cfg_.split, actions[2 * i], actions[2 * i + 1], obs);
    put_result(out, i, r);
    put(out.env_id, i, e);
    put(out.task_id, i, st.task);
    put(out.elapsed_step, i, st.elapsed);
    if (!(r.terminated || r.truncated)) {
      put(out.next_task_id, i, st.task);
      continue;
    }
    if (r.nonfinite) {
      ++nonfinite_;
      std::fprintf(stderr,
                   "navenv: env %d task %d: state became non-finite at step %d; truncated\n", e,
                   st.task, st.elapsed);
    }
    if (out.final_obs)
      std::memcpy(out.final_obs + static_cast<std::ptrdiff_t>(i) * d, obs, sizeof(float) * d);
    put(out.episode_return, i, st.episode_return);
    put(out.episode_cost, i, st.episode_cost);
    put(out.episode_length, i, st.elapsed);
    put(out.episode_min_clearance, i, st.episode_min_clearance);
    if (cfg_.autoreset != AutoresetMode::same_step) {
      ended_[e] = 1;  // obs stays the last observation; the reset comes later
      put(out.next_task_id, i, st.task);
      continue;
    }
    // Same-step autoreset: the slot now holds the first observation of the next episode.
    const int next = draw_task(e);
    reset_env(sc_, st, cfg_.split, next, obs);
    put(out.next_task_id, i, next);
  }
}

}  // namespace navenv
