#include "navenv/agent/config.hpp"

#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string_view>

#include "navenv/util/json_file.hpp"

namespace navenv::agent {
namespace {

// The field list, once: parse, write and the unknown-key check all use it.
// clang-format off
#define NAVENV_AGENT_FIELDS(X) \
  X(seed) X(total_steps) X(num_envs) X(groups) X(rollout_steps) X(checkpoint_every) \
  X(update_threads) X(actor_hidden) X(critic_hidden) X(init_log_std) X(log_std_min) \
  X(log_std_max) X(noise_correlation) \
  X(learning_rate) X(anneal_lr) \
  X(gamma) X(gae_lambda) X(num_minibatches) X(update_epochs) X(clip_coef) X(clip_vloss) \
  X(ent_coef) X(max_grad_norm) X(target_kl) X(norm_adv) X(norm_obs) X(obs_clip) \
  X(norm_reward) X(reward_clip) X(lagrangian) X(cost_limit) X(cost_gamma) X(norm_cost_adv) \
  X(lambda_init) X(lambda_lr) X(lambda_max) X(pid_kp) X(pid_ki) X(pid_kd) \
  X(pid_d_delay) X(pid_delta_p_ema_alpha) X(pid_delta_d_ema_alpha)
// clang-format on

#define X(name) #name,
constexpr std::string_view kKeys[] = {NAVENV_AGENT_FIELDS(X)};
#undef X

constexpr Lagrangian kLagrangians[] = {Lagrangian::none, Lagrangian::gradient, Lagrangian::pid};
// What an unknown name reads as: validate() refuses it in its turn, so that a config with
// several faults names the same one first as the other fields' checks would.
constexpr auto kUnknownLagrangian = static_cast<Lagrangian>(0xFF);

bool known(Lagrangian rule) {
  for (Lagrangian r : kLagrangians)
    if (rule == r) return true;
  return false;
}

void read(const nlohmann::json& v, double& out, const std::string& src, const char* key) {
  if (!v.is_number()) json_fail(src, key, "expected a number");
  out = v.get<double>();
  if (!std::isfinite(out)) json_fail(src, key, "expected a finite number");
}
void read(const nlohmann::json& v, bool& out, const std::string& src, const char* key) {
  if (!v.is_boolean()) json_fail(src, key, "expected true or false");
  out = v.get<bool>();
}
void read(const nlohmann::json& v, std::string& out, const std::string& src, const char* key) {
  if (!v.is_string()) json_fail(src, key, "expected a string");
  out = v.get<std::string>();
}
void read(const nlohmann::json& v, Lagrangian& out, const std::string& src, const char* key) {
  std::string name;
  read(v, name, src, key);
  out = kUnknownLagrangian;
  for (Lagrangian r : kLagrangians)
    if (name == to_string(r)) out = r;
}
template <class I>
requires std::is_integral_v<I>
void read(const nlohmann::json& v, I& out, const std::string& src, const char* key) {
  if (!v.is_number_integer() && !v.is_number_unsigned()) json_fail(src, key, "expected an integer");
  if constexpr (std::is_unsigned_v<I>) {
    if (!v.is_number_unsigned() && v.get<std::int64_t>() < 0)
      json_fail(src, key, "expected a non-negative integer");
  } else {
    // get<I>() would wrap 1e10 into some int; a value that does not fit is named instead.
    const bool fits =
        v.is_number_unsigned()
            ? v.get<std::uint64_t>() <= static_cast<std::uint64_t>(std::numeric_limits<I>::max())
            : v.get<std::int64_t>() >= std::numeric_limits<I>::min() &&
                  v.get<std::int64_t>() <= std::numeric_limits<I>::max();
    if (!fits) json_fail(src, key, "integer " + v.dump() + " out of range");
  }
  out = v.get<I>();
}
void read(const nlohmann::json& v, std::vector<int>& out, const std::string& src, const char* key) {
  if (!v.is_array()) json_fail(src, key, "expected an array of layer sizes");
  out.clear();
  for (const auto& e : v) {
    if (!e.is_number_integer() || e.get<std::int64_t>() < 1 ||
        e.get<std::int64_t>() > kMaxLayerWidth)
      json_fail(src, key, "expected integers in [1, 65536]");
    out.push_back(e.get<int>());
  }
}

// A field as JSON: the rule by its name, the others as they are.
template <class T>
const T& json_value(const T& v) {
  return v;
}
std::string json_value(Lagrangian rule) { return to_string(rule); }

}  // namespace

const char* to_string(Lagrangian rule) {
  switch (rule) {
    case Lagrangian::none: return "none";
    case Lagrangian::gradient: return "gradient";
    case Lagrangian::pid: return "pid";
  }
  return "unknown";
}

void validate(const AgentConfig& c, const std::string& src) {
  auto need = [&](bool ok, const char* key, const char* what) {
    if (!ok) json_fail(src, key, what);
  };
  // Upper bounds: values past them can only be mistakes (a typo'd exponent), and they end in
  // NaN weights or an allocation of terabytes rather than in a run.
  need(c.total_steps > 0, "total_steps", "must be > 0");
  need(c.num_envs >= 1 && c.num_envs <= kMaxNumEnvs, "num_envs", "must be in [1, 65536]");
  need(c.groups >= 1 && c.num_envs % c.groups == 0, "groups", "must be >= 1 and divide num_envs");
  need(c.rollout_steps >= 1 && c.rollout_steps <= kMaxRolloutSteps, "rollout_steps",
       "must be in [1, 1048576]");
  const std::int64_t batch = static_cast<std::int64_t>(c.num_envs) * c.rollout_steps;
  if (batch > kMaxBatch)
    json_fail(src, "rollout_steps",
              "num_envs * rollout_steps = " + std::to_string(batch) +
                  " samples per rollout, more than the largest batch of " +
                  std::to_string(kMaxBatch) + " (at least " +
                  std::to_string(batch * 17 * 4 / (1 << 30)) +
                  " GiB of rollout storage at 17 floats per sample)");
  need(c.checkpoint_every >= 1, "checkpoint_every", "must be >= 1");
  need(c.update_threads == 1 || c.update_threads == 2, "update_threads", "must be 1 or 2");
  need(std::abs(c.init_log_std) <= 5, "init_log_std", "must be in [-5, 5]");
  need(std::abs(c.log_std_max) <= 5, "log_std_max", "must be in [-5, 5]");
  need(std::abs(c.log_std_min) <= 5, "log_std_min", "must be in [-5, 5]");
  need(c.init_log_std <= c.log_std_max, "init_log_std", "must be <= log_std_max");
  need(c.init_log_std >= c.log_std_min, "init_log_std", "must be >= log_std_min");
  need(c.noise_correlation >= 0 && c.noise_correlation < 1, "noise_correlation",
       "must be in [0, 1)");
  need(c.learning_rate > 0 && c.learning_rate <= 1, "learning_rate", "must be in (0, 1]");
  need(c.gamma > 0 && c.gamma <= 1, "gamma", "must be in (0, 1]");
  need(c.cost_gamma > 0 && c.cost_gamma <= 1, "cost_gamma", "must be in (0, 1]");
  need(c.gae_lambda >= 0 && c.gae_lambda <= 1, "gae_lambda", "must be in [0, 1]");
  need(c.num_minibatches >= 1 && batch % c.num_minibatches == 0, "num_minibatches",
       "must be >= 1 and divide num_envs * rollout_steps");
  need(c.update_epochs >= 1 && c.update_epochs <= 1000, "update_epochs", "must be in [1, 1000]");
  need(c.clip_coef > 0 && c.clip_coef <= 1, "clip_coef", "must be in (0, 1]");
  need(c.ent_coef >= 0 && c.ent_coef <= 1, "ent_coef", "must be in [0, 1]");
  need(c.max_grad_norm <= 1e6, "max_grad_norm", "must be <= 1e6 (<= 0 turns the clip off)");
  need(c.target_kl <= 1e3, "target_kl", "must be <= 1000 (<= 0 turns the early stop off)");
  need(c.obs_clip > 0 && c.obs_clip <= 1e6, "obs_clip", "must be in (0, 1e6]");
  need(c.reward_clip > 0 && c.reward_clip <= 1e6, "reward_clip", "must be in (0, 1e6]");
  need(known(c.lagrangian), "lagrangian", "must be \"none\", \"gradient\" or \"pid\"");
  need(c.cost_limit >= 0 && c.cost_limit <= 1e6, "cost_limit", "must be in [0, 1e6]");
  need(c.lambda_init >= 0, "lambda_init", "must be >= 0");
  need(c.lambda_max >= c.lambda_init, "lambda_max", "must be >= lambda_init");
  need(c.lambda_max <= 1e6, "lambda_max", "must be <= 1e6");
  need(c.lambda_lr > 0 && c.lambda_lr <= 1, "lambda_lr", "must be in (0, 1]");
  need(c.pid_kp >= 0 && c.pid_kp <= 1e3, "pid_kp", "must be in [0, 1000]");
  need(c.pid_ki >= 0 && c.pid_ki <= 1e3, "pid_ki", "must be in [0, 1000]");
  need(c.pid_kd >= 0 && c.pid_kd <= 1e3, "pid_kd", "must be in [0, 1000]");
  need(c.pid_d_delay >= 1 && c.pid_d_delay <= 1000000, "pid_d_delay", "must be in [1, 1000000]");
  need(c.pid_delta_p_ema_alpha >= 0 && c.pid_delta_p_ema_alpha < 1, "pid_delta_p_ema_alpha",
       "must be in [0, 1)");
  need(c.pid_delta_d_ema_alpha >= 0 && c.pid_delta_d_ema_alpha < 1, "pid_delta_d_ema_alpha",
       "must be in [0, 1)");
  const auto layers_ok = [](const std::vector<int>& h) {
    if (h.empty() || h.size() > 16) return false;
    for (int n : h)
      if (n < 1 || n > kMaxLayerWidth) return false;
    return true;
  };
  need(layers_ok(c.actor_hidden), "actor_hidden",
       "needs 1 to 16 hidden layers of 1 to 65536 units");
  need(layers_ok(c.critic_hidden), "critic_hidden",
       "needs 1 to 16 hidden layers of 1 to 65536 units");
}

AgentConfig agent_config_from_json(const nlohmann::json& j, const std::string& source) {
  if (!j.is_object()) throw std::runtime_error(source + ": expected a JSON object");
  AgentConfig c;
#define X(name) \
  if (j.contains(#name)) read(j.at(#name), c.name, source, #name);
  NAVENV_AGENT_FIELDS(X)
#undef X
  check_keys(j, kKeys, source, "");  // after the fields, as before: a bad value is named first
  validate(c, source);
  return c;
}

nlohmann::json to_json(const AgentConfig& c) {
  nlohmann::json j;
#define X(name) j[#name] = json_value(c.name);
  NAVENV_AGENT_FIELDS(X)
#undef X
  return j;
}

}  // namespace navenv::agent
