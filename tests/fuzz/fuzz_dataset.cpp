// libFuzzer target: bytes as a dataset JSON file, through the strict parser, validation, the
// canonical text (which must load back to the same bytes) and the scenario build.
// Bad input must end in std::runtime_error naming the source; anything else is a finding.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "navenv/env/dataset.hpp"
#include "navenv/env/scenario.hpp"
#include "navenv/util/json_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const navenv::Dataset d =
        navenv::dataset_from_json(navenv::parse_json_text(text, "fuzz.json"), "fuzz.json");
    const std::string canon = navenv::dataset_to_string(d);
    const navenv::Dataset again =
        navenv::dataset_from_json(navenv::parse_json_text(canon, "canonical"), "canonical");
    if (navenv::dataset_to_string(again) != canon) __builtin_trap();  // not a fixed point
    if (d.maps.size() <= 16 && d.train.size() + d.val.size() <= 64) {
      const navenv::Scenario sc(d, navenv::EnvConfig{});
      (void)sc.max_obstacles();
    }
  } catch (const std::runtime_error&) {
    // Refused with a message: the expected outcome for bad input.
  }
  return 0;
}
