#include "navenv/agent/checkpoint.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>

namespace navenv::agent {

static_assert(std::endian::native == std::endian::little, "checkpoints store little-endian arrays");

namespace {

constexpr char kB64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

std::string b64_encode(const unsigned char* p, std::size_t n) {
  std::string out;
  out.reserve((n + 2) / 3 * 4);
  for (std::size_t i = 0; i < n; i += 3) {
    const unsigned v = (unsigned(p[i]) << 16) | (i + 1 < n ? unsigned(p[i + 1]) << 8 : 0u) |
                       (i + 2 < n ? unsigned(p[i + 2]) : 0u);
    out += kB64[(v >> 18) & 63];
    out += kB64[(v >> 12) & 63];
    out += i + 1 < n ? kB64[(v >> 6) & 63] : '=';
    out += i + 2 < n ? kB64[v & 63] : '=';
  }
  return out;
}

std::vector<unsigned char> b64_decode(const std::string& s, const std::string& what) {
  auto val = [&](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    throw std::runtime_error(what + ": invalid base64");
  };
  if (s.size() % 4 != 0) throw std::runtime_error(what + ": invalid base64 length");
  std::vector<unsigned char> out;
  for (std::size_t i = 0; i < s.size(); i += 4) {
    const int a = val(s[i]), b = val(s[i + 1]);
    const int c = s[i + 2] == '=' ? 0 : val(s[i + 2]);
    const int d = s[i + 3] == '=' ? 0 : val(s[i + 3]);
    const unsigned v = (unsigned(a) << 18) | (unsigned(b) << 12) | (unsigned(c) << 6) | unsigned(d);
    out.push_back(static_cast<unsigned char>(v >> 16));
    if (s[i + 2] != '=') out.push_back(static_cast<unsigned char>((v >> 8) & 255));
    if (s[i + 3] != '=') out.push_back(static_cast<unsigned char>(v & 255));
  }
  return out;
}

template <class T>
std::string tag() {
  return sizeof(T) == 4 ? "f32:" : "f64:";
}

template <class T>
nlohmann::json encode(std::span<const T> v) {
  return tag<T>() +
         b64_encode(reinterpret_cast<const unsigned char*>(v.data()), v.size() * sizeof(T));
}

// Decodes into exactly out.size() values; the size is part of the format check.
template <class T>
void decode(const nlohmann::json& j, std::span<T> out, const std::string& what) {
  if (!j.is_string()) throw std::runtime_error(what + ": expected an encoded array");
  const std::string s = j.get<std::string>();
  if (s.rfind(tag<T>(), 0) != 0)
    throw std::runtime_error(what + ": expected " + tag<T>() + " data");
  const auto bytes = b64_decode(s.substr(4), what);
  if (bytes.size() != out.size() * sizeof(T))
    throw std::runtime_error(what + ": holds " + std::to_string(bytes.size() / sizeof(T)) +
                             " values, expected " + std::to_string(out.size()));
  std::memcpy(out.data(), bytes.data(), bytes.size());
  // NaN weights would evaluate as a policy that never acts and train as a run that never
  // learns: such a file is refused here, wherever it came from.
  for (std::size_t i = 0; i < out.size(); ++i)
    if (!std::isfinite(out[i]))
      throw std::runtime_error(what + ": non-finite value " + std::to_string(out[i]) +
                               " at index " + std::to_string(i));
}

// The rules of a stored normaliser and step counter. Every writer checks what it is about to
// write with them and every loader what it read, so no file is written that a loader refuses
// and no loader takes what a writer would not write (a negative variance evaluates as NaN
// actions, a negative global_step prints as "trained_steps: -3").
void check_rms(const RunningMeanStd& r, const std::string& what) {
  if (!std::isfinite(r.count) || r.count < 0)
    throw std::runtime_error(what + ".count: expected a finite number >= 0");
  for (std::size_t k = 0; k < r.mean.size(); ++k)
    if (!std::isfinite(r.mean[k]))
      throw std::runtime_error(what + ".mean: non-finite value " + std::to_string(r.mean[k]) +
                               " at index " + std::to_string(k));
  for (std::size_t k = 0; k < r.var.size(); ++k)
    if (!std::isfinite(r.var[k]) || r.var[k] < 0)
      throw std::runtime_error(what + ".var: expected finite values >= 0, got " +
                               std::to_string(r.var[k]) + " at index " + std::to_string(k));
}
void check_counter(std::int64_t v, const std::string& what) {
  if (v < 0)
    throw std::runtime_error(what + ": expected a whole number >= 0, got " + std::to_string(v));
}
// A counter as stored: an integer in [0, 2^63 - 1] (nlohmann would wrap 2^64 - 1 to -1 and
// truncate 3.5 to 3).
std::int64_t read_counter(const nlohmann::json& v, const std::string& what) {
  if (!v.is_number_integer() ||
      (v.is_number_unsigned() && v.get<std::uint64_t>() > static_cast<std::uint64_t>(INT64_MAX)))
    throw std::runtime_error(what + ": expected a whole number in [0, 2^63 - 1], got " + v.dump());
  const auto n = v.get<std::int64_t>();
  check_counter(n, what);
  return n;
}

void check_lagrange(const Lagrange& g, int pid_d_delay, const std::string& what) {
  check_counter(g.adam_t, what + ".adam_t");
  // The PID rule reads cost_ds.front() and keeps at most pid_d_delay entries.
  const std::size_t max_ds = static_cast<std::size_t>(std::max(1, pid_d_delay));
  if (g.cost_ds.empty() || g.cost_ds.size() > max_ds)
    throw std::runtime_error(what + ".cost_ds: expected 1 to " + std::to_string(max_ds) +
                             " values");
  const double scalars[] = {g.lambda, g.adam_m, g.adam_v, g.pid_i, g.delta_p, g.cost_d};
  bool finite = true;
  for (double x : scalars) finite = finite && std::isfinite(x);
  for (double x : g.cost_ds) finite = finite && std::isfinite(x);
  if (!finite) throw std::runtime_error(what + ": non-finite state");
}

nlohmann::json rms_json(const RunningMeanStd& r, const std::string& what) {
  check_rms(r, what);
  return {{"count", r.count}, {"mean", encode<double>(r.mean)}, {"var", encode<double>(r.var)}};
}
void rms_load(RunningMeanStd& r, const nlohmann::json& j, const std::string& what) {
  r.count = j.at("count").get<double>();
  decode<double>(j.at("mean"), r.mean, what + ".mean");
  decode<double>(j.at("var"), r.var, what + ".var");
  check_rms(r, what);
}

template <class T>
nlohmann::json adam_json(const Adam<T>& a, const std::string& what) {
  check_counter(a.t, what + ".t");
  return {{"t", a.t}, {"m", encode<T>(a.m)}, {"v", encode<T>(a.v)}};
}
template <class T>
void adam_load(Adam<T>& a, const nlohmann::json& j, const std::string& what) {
  a.t = read_counter(j.at("t"), what + ".t");
  decode<T>(j.at("m"), a.m, what + ".m");
  decode<T>(j.at("v"), a.v, what + ".v");
}

nlohmann::json policy_part(const Learner& l, const char* kind, const nlohmann::json& meta) {
  const Policy& p = l.policy;
  check_counter(l.global_step() - l.pending_steps(), "global_step");
  check_counter(l.iteration(), "iteration");
  return {{"format", kCheckpointFormat},
          {"meta", meta},
          {"format_version", kCheckpointFormatVersion},
          {"kind", kind},
          {"config", to_json(l.config())},
          {"obs_dim", p.obs_dim()},
          {"act_low", p.low},
          {"act_high", p.high},
          {"global_step", l.global_step() - l.pending_steps()},  // trained steps only
          {"iteration", l.iteration()},
          {"actor", {{"sizes", p.net.sizes()}, {"params", encode<float>(p.net.params())}}},
          {"obs_rms", rms_json(p.norm.rms, "obs_rms")}};
}

void check_header(const nlohmann::json& j, const std::string& src) {
  if (!j.is_object() || j.value("format", "") != kCheckpointFormat)
    throw std::runtime_error(
        src + ": not a navenv agent checkpoint (format != " + kCheckpointFormat + ")");
  const int v = j.at("format_version").get<int>();
  if (v != kCheckpointFormatVersion)
    throw std::runtime_error(src + ": checkpoint format_version " + std::to_string(v) +
                             ", this build reads " + std::to_string(kCheckpointFormatVersion));
  const std::string kind = j.at("kind").get<std::string>();
  if (kind != "full" && kind != "policy")
    throw std::runtime_error(src + ": kind: unknown checkpoint kind \"" + kind +
                             "\" (expected \"full\" or \"policy\")");
}

// The env's side of a policy file, checked before anything is sized from it.
void check_env_fields(int obs_dim, const std::vector<float>& low, const std::vector<float>& high,
                      const std::string& src) {
  if (obs_dim < 1 || obs_dim > (1 << 20))
    throw std::runtime_error(src + ": obs_dim: " + std::to_string(obs_dim) +
                             " outside [1, 1048576]");
  if (low.empty() || low.size() > 16 || low.size() != high.size())
    throw std::runtime_error(src + ": act_low and act_high: expected 1 to 16 bounds each, got " +
                             std::to_string(low.size()) + " and " + std::to_string(high.size()));
  for (std::size_t k = 0; k < low.size(); ++k)
    if (!(std::isfinite(low[k]) && std::isfinite(high[k]) && low[k] < high[k]))
      throw std::runtime_error(src + ": act_low[" + std::to_string(k) + "], act_high[" +
                               std::to_string(k) + "]: expected finite bounds with low < high");
}

}  // namespace

nlohmann::json policy_to_json(const Learner& l, const nlohmann::json& meta) {
  return policy_part(l, "policy", meta);
}

nlohmann::json checkpoint_to_json(const Learner& l, const nlohmann::json& meta) {
  nlohmann::json j = policy_part(l, "full", meta);
  j["critic"] = {{"sizes", l.critic.sizes()}, {"params", encode<float>(l.critic.params())}};
  j["cost_critic"] = {{"sizes", l.cost_critic.sizes()},
                      {"params", encode<float>(l.cost_critic.params())}};
  j["adam"] = {{"actor", adam_json(l.actor_opt, "adam.actor")},
               {"critic", adam_json(l.critic_opt, "adam.critic")},
               {"cost_critic", adam_json(l.cost_opt, "adam.cost_critic")}};
  const Lagrange& g = l.lagrange;
  check_lagrange(g, l.config().pid_d_delay, "lagrange");
  j["lagrange"] = {{"lambda", g.lambda}, {"adam_m", g.adam_m},  {"adam_v", g.adam_v},
                   {"adam_t", g.adam_t}, {"pid_i", g.pid_i},    {"delta_p", g.delta_p},
                   {"cost_d", g.cost_d}, {"cost_ds", g.cost_ds}};
  j["reward_scaler"] = {{"returns", encode<double>(l.reward_scaler.returns)},
                        {"rms", rms_json(l.reward_scaler.rms, "reward_scaler.rms")}};
  return j;
}

// The same keys as policy_part (tests/agent/checkpoint.test.cpp pins the two equal).
nlohmann::json policy_to_json(const Policy& p, const AgentConfig& config, std::int64_t global_step,
                              std::int64_t iteration, const nlohmann::json& meta) {
  validate(config, "config");
  if (p.hidden != config.actor_hidden)
    throw std::runtime_error("policy: hidden layers differ from config.actor_hidden");
  check_counter(global_step, "policy: global_step");
  check_counter(iteration, "policy: iteration");
  check_env_fields(p.obs_dim(), p.low, p.high, "policy");
  // A file that load_policy would refuse is not written.
  const auto params = p.net.params();
  for (std::size_t i = 0; i < params.size(); ++i)
    if (!std::isfinite(params[i]))
      throw std::runtime_error("policy: actor parameter " + std::to_string(i) + " is non-finite");
  return {{"format", kCheckpointFormat},
          {"meta", meta},
          {"format_version", kCheckpointFormatVersion},
          {"kind", "policy"},
          {"config", to_json(config)},
          {"obs_dim", p.obs_dim()},
          {"act_low", p.low},
          {"act_high", p.high},
          {"global_step", global_step},
          {"iteration", iteration},
          {"actor", {{"sizes", p.net.sizes()}, {"params", encode<float>(p.net.params())}}},
          {"obs_rms", rms_json(p.norm.rms, "policy: obs_rms")}};
}

void load_checkpoint(Learner& l, const nlohmann::json& j, const std::string& src) {
  try {
    check_header(j, src);
    if (j.at("kind").get<std::string>() != "full")
      throw std::runtime_error(
          src + ": a policy file, not a full checkpoint (cannot resume training from it)");
    if (j.at("obs_dim").get<int>() != l.obs_dim())
      throw std::runtime_error(src + ": obs_dim " + std::to_string(j.at("obs_dim").get<int>()) +
                               " but the env has " + std::to_string(l.obs_dim()));
    auto sizes_match = [&](const char* key, const std::vector<int>& want) {
      if (j.at(key).at("sizes").get<std::vector<int>>() != want)
        throw std::runtime_error(src + ": " + key +
                                 ".sizes differ from the config's network sizes");
    };
    sizes_match("actor", l.policy.net.sizes());
    sizes_match("critic", l.critic.sizes());
    sizes_match("cost_critic", l.cost_critic.sizes());
    // Decode into copies first so a bad file changes nothing.
    Learner tmp = l;
    decode<float>(j.at("actor").at("params"), tmp.policy.net.params(), src + ": actor.params");
    decode<float>(j.at("critic").at("params"), tmp.critic.params(), src + ": critic.params");
    decode<float>(j.at("cost_critic").at("params"), tmp.cost_critic.params(),
                  src + ": cost_critic.params");
    rms_load(tmp.policy.norm.rms, j.at("obs_rms"), src + ": obs_rms");
    adam_load(tmp.actor_opt, j.at("adam").at("actor"), src + ": adam.actor");
    adam_load(tmp.critic_opt, j.at("adam").at("critic"), src + ": adam.critic");
    adam_load(tmp.cost_opt, j.at("adam").at("cost_critic"), src + ": adam.cost_critic");
    const auto& g = j.at("lagrange");
    tmp.lagrange.lambda = g.at("lambda").get<double>();
    tmp.lagrange.adam_m = g.at("adam_m").get<double>();
    tmp.lagrange.adam_v = g.at("adam_v").get<double>();
    tmp.lagrange.adam_t = read_counter(g.at("adam_t"), src + ": lagrange.adam_t");
    tmp.lagrange.pid_i = g.at("pid_i").get<double>();
    tmp.lagrange.delta_p = g.at("delta_p").get<double>();
    tmp.lagrange.cost_d = g.at("cost_d").get<double>();
    tmp.lagrange.cost_ds = g.at("cost_ds").get<std::vector<double>>();
    check_lagrange(tmp.lagrange, l.config().pid_d_delay, src + ": lagrange");
    decode<double>(j.at("reward_scaler").at("returns"), tmp.reward_scaler.returns,
                   src + ": reward_scaler.returns");
    rms_load(tmp.reward_scaler.rms, j.at("reward_scaler").at("rms"), src + ": reward_scaler.rms");
    const auto global_step = read_counter(j.at("global_step"), src + ": global_step");
    const auto iteration = read_counter(j.at("iteration"), src + ": iteration");
    tmp.set_counters(global_step, iteration);
    tmp.restart_rollout();
    l = std::move(tmp);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(src + ": malformed checkpoint: " + e.what());
  }
}

void broadcast_state(Learner& l) {
  Collective& c = l.collective();
  if (c.size() == 1) return;
  std::string bytes;
  if (c.rank() == 0) bytes = checkpoint_to_json(l).dump();
  c.broadcast(bytes);
  if (c.rank() != 0) load_checkpoint(l, nlohmann::json::parse(bytes), "rank 0's learner state");
}

LoadedPolicy load_policy(const std::string& path, int max_batch) {
  const nlohmann::json j = read_json_file(path, "policy or checkpoint");
  try {
    check_header(j, path);
    LoadedPolicy out;
    out.config = agent_config_from_json(j.at("config"), path + ": config");
    const int obs_dim = j.at("obs_dim").get<int>();
    auto low = j.at("act_low").get<std::vector<float>>();
    auto high = j.at("act_high").get<std::vector<float>>();
    check_env_fields(obs_dim, low, high, path);
    // The sizes and the stored array's length are checked before the policy allocates, so a
    // file cannot ask for gigabytes it does not hold.
    std::vector<int> want{obs_dim};
    want.insert(want.end(), out.config.actor_hidden.begin(), out.config.actor_hidden.end());
    want.push_back(static_cast<int>(low.size()));
    if (j.at("actor").at("sizes").get<std::vector<int>>() != want)
      throw std::runtime_error(path + ": actor.sizes do not match config.actor_hidden");
    std::int64_t n = static_cast<std::int64_t>(low.size());  // the log-std
    for (std::size_t l = 0; l + 1 < want.size(); ++l)
      n += static_cast<std::int64_t>(want[l] + 1) * want[l + 1];
    const nlohmann::json& params = j.at("actor").at("params");
    const std::int64_t b64 = 4 + (4 * n + 2) / 3 * 4;  // "f32:" and 4 n bytes in base64
    if (!params.is_string() ||
        static_cast<std::int64_t>(params.get_ref<const std::string&>().size()) != b64)
      throw std::runtime_error(path + ": actor.params: expected " + std::to_string(n) +
                               " float32 values for actor.sizes");
    out.policy = std::make_unique<Policy>(obs_dim, low, high, out.config.actor_hidden,
                                          out.config.init_log_std, out.config.norm_obs,
                                          out.config.obs_clip, max_batch);
    decode<float>(j.at("actor").at("params"), out.policy->net.params(), path + ": actor.params");
    rms_load(out.policy->norm.rms, j.at("obs_rms"), path + ": obs_rms");
    out.global_step = read_counter(j.at("global_step"), path + ": global_step");
    out.iteration = read_counter(j.at("iteration"), path + ": iteration");
    out.meta = j.value("meta", nlohmann::json::object());
    return out;
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(path + ": malformed checkpoint: " + e.what());
  }
}

}  // namespace navenv::agent
