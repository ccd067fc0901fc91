// libFuzzer target: the env config loader (navenv::env_config_from_json) on arbitrary bytes.
// Bad input must end in the documented exceptions (a JSON parse error or std::runtime_error
// naming the field); anything else (a crash, a sanitizer report) is a finding.
#include <cstddef>
#include <cstdint>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "navenv/env/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(data, data + size);
  } catch (const nlohmann::json::exception&) {
    return 0;  // not JSON: the file loader reports it (read_json_file)
  }
  try {
    const navenv::EnvConfig c = navenv::env_config_from_json(j, "fuzz.json");
    // A config that passed must round-trip through its own JSON.
    const navenv::EnvConfig again = navenv::env_config_from_json(navenv::to_json(c), "again");
    if (navenv::to_json(again) != navenv::to_json(c)) __builtin_trap();
  } catch (const std::runtime_error&) {
  } catch (const nlohmann::json::exception&) {
  }
  return 0;
}
