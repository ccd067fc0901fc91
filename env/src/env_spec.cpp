#include "navenv/env/env_spec.hpp"

#include <cmath>
#include <stdexcept>

#include "navenv/env/env.hpp"

namespace navenv {

std::vector<std::string> obs_field_names(const EnvConfig& c) {
  std::vector<std::string> frame;
  for (int k = 0; k < c.lidar.n_rays; ++k) frame.push_back("range_" + std::to_string(k));
  for (const char* f :
       {"dx", "dy", "dtheta", "dv", "dgamma", "theta", "v", "gamma", "a_prev", "omega_prev"})
    frame.emplace_back(f);
  const int K = c.episode.frame_stack;
  if (K == 1) return frame;
  std::vector<std::string> all;  // oldest frame first
  for (int k = 0; k < K; ++k)
    for (const auto& f : frame) all.push_back("frame" + std::to_string(k) + "." + f);
  return all;
}

nlohmann::json env_spec_json(const Scenario& sc) {
  const EnvConfig& cfg = sc.config();
  nlohmann::json outcomes = nlohmann::json::array();
  for (int o = 0; o <= static_cast<int>(Outcome::timeout); ++o)
    outcomes.push_back(outcome_name(static_cast<Outcome>(o)));
  return {
      {"env", "navenv"},
      {"env_spec_version", kEnvSpecVersion},
      {"frame_dim", sc.frame_dim()},
      {"frame_stack", cfg.episode.frame_stack},
      {"n_rays", cfg.lidar.n_rays},
      {"obs_fields", obs_field_names(cfg)},
      {"action_fields", {"a", "omega"}},
      {"action_low", {-cfg.vehicle.a_max, -cfg.vehicle.omega_max}},
      {"action_high", {cfg.vehicle.a_max, cfg.vehicle.omega_max}},
      {"autoreset", "same-step"},
      {"outcomes", outcomes},
      {"max_episode_steps", cfg.episode.max_episode_steps},
      {"env_config", to_json(cfg)},
  };
}

ActionBounds action_bounds(const nlohmann::json& spec, const std::string& where) {
  ActionBounds b;
  try {
    b.low = spec.at("action_low").get<std::vector<float>>();
    b.high = spec.at("action_high").get<std::vector<float>>();
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(where + ": action_low/action_high: " + e.what());
  }
  if (b.low.empty() || b.low.size() != b.high.size())
    throw std::runtime_error(where + ": action_low and action_high differ in length or are empty");
  for (std::size_t k = 0; k < b.low.size(); ++k)
    if (!std::isfinite(b.low[k]) || !std::isfinite(b.high[k]) || !(b.low[k] < b.high[k]))
      throw std::runtime_error(where + ": action " + std::to_string(k) + " has bounds [" +
                               std::to_string(b.low[k]) + ", " + std::to_string(b.high[k]) + "]");
  return b;
}

}  // namespace navenv
