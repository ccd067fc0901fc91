// libFuzzer target: bytes through the JSON reader every loader shares (parse_json_text) and
// through the trajectory reader (JSON lines). Bad input must end in std::runtime_error; an
// accepted document deeper than kMaxJsonDepth, a crash, std::bad_alloc or a stack overflow is
// a finding. The seeds are depth-heavy: nesting at the limit, one past it, unclosed and mixed.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "navenv/env/render.hpp"
#include "navenv/util/json_file.hpp"

namespace {

// The nesting depth of j, counted without recursion (a scalar is 0, [] and {} are 1).
int depth_of(const nlohmann::json& j) {
  int deepest = 0;
  std::vector<std::pair<const nlohmann::json*, int>> todo{{&j, 0}};
  while (!todo.empty()) {
    const auto [v, d] = todo.back();
    todo.pop_back();
    if (!v->is_structured()) continue;
    deepest = std::max(deepest, d + 1);
    for (const auto& child : *v) todo.emplace_back(&child, d + 1);
  }
  return deepest;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const nlohmann::json j = navenv::parse_json_text(text, "fuzz.json");
    if (depth_of(j) > navenv::kMaxJsonDepth) __builtin_trap();
  } catch (const std::runtime_error&) {
  }
  try {
    (void)navenv::parse_trajectory_jsonl(text, "fuzz.jsonl", "");
  } catch (const std::runtime_error&) {
  }
  return 0;
}
