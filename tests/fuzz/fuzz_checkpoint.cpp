// libFuzzer target: bytes as a checkpoint or policy file and as agent and env config files.
// Each loader must accept the input or refuse it with std::runtime_error; a crash, a leaked
// nlohmann exception, std::bad_alloc or a loaded non-finite weight is a finding.
#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "navenv/agent/checkpoint.hpp"
#include "navenv/agent/config.hpp"
#include "navenv/agent/learner.hpp"
#include "navenv/env/config.hpp"
#include "navenv/util/json_file.hpp"

namespace {

// The learner a full checkpoint is loaded into: a small config, built once.
navenv::agent::Learner& learner() {
  static navenv::agent::Learner l = [] {
    navenv::agent::AgentConfig c;
    c.num_envs = 2;
    c.groups = 1;
    c.rollout_steps = 4;
    c.num_minibatches = 1;
    c.update_threads = 1;
    c.actor_hidden = {4};
    c.critic_hidden = {4};
    return navenv::agent::Learner(c, 3, {-1.0f, -2.0f}, {1.0f, 2.0f});
  }();
  return l;
}

bool all_finite(std::span<const float> v) {
  for (float x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  // load_policy reads a file.
  static const std::string path = (std::filesystem::temp_directory_path() /
                                   ("navenv-fuzz-checkpoint-" + std::to_string(::getpid())))
                                      .string();
  std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
  try {
    const navenv::agent::LoadedPolicy p = navenv::agent::load_policy(path, 2);
    if (!all_finite(p.policy->net.params())) __builtin_trap();
  } catch (const std::runtime_error&) {
  }
  nlohmann::json j;
  try {
    j = navenv::parse_json_text(text, "fuzz.json");
  } catch (const std::runtime_error&) {
    return 0;
  }
  try {
    navenv::agent::load_checkpoint(learner(), j, "fuzz.json");
    if (!all_finite(learner().policy.net.params())) __builtin_trap();
  } catch (const std::runtime_error&) {
  }
  try {
    (void)navenv::agent::agent_config_from_json(j, "fuzz.json");
  } catch (const std::runtime_error&) {
  }
  try {
    (void)navenv::env_config_from_json(j, "fuzz.json");
  } catch (const std::runtime_error&) {
  }
  return 0;
}
