// The refusal of non-finite actions (env/include/navenv/env/action_check.hpp): the message
// names the first env at fault and prints both components.
#include <catch2/catch.hpp>

#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "navenv/env/action_check.hpp"

using namespace navenv;

namespace {
std::string refusal(int first, const std::vector<float>& actions, int action_dim) {
  try {
    check_finite_actions(first, static_cast<int>(actions.size()) / action_dim, actions.data(),
                         action_dim);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("finite actions pass, the first non-finite row is named") {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  CHECK(refusal(0, {1.0f, -0.5f, 5.5f, 0.3f}, 2).empty());
  CHECK(refusal(4, {1.0f, -0.5f, nan, 0.5f, inf, 0.0f}, 2) ==
        "env 5: non-finite action (nan, 0.5); step refused");
  CHECK(refusal(0, {-inf, 0.25f}, 2) == "env 0: non-finite action (-inf, 0.25); step refused");
  // Every component is checked; the message prints the first two.
  CHECK(refusal(7, {1.0f, 2.0f, nan}, 3) == "env 7: non-finite action (1, 2); step refused");
  CHECK(finite_action(std::vector<float>{0.0f, 1e30f}.data(), 2));
  CHECK_FALSE(finite_action(std::vector<float>{0.0f, inf}.data(), 2));
}

TEST_CASE("a caller names the env its own way") {
  const float a[2] = {std::numeric_limits<float>::quiet_NaN(), 1.5f};
  CHECK_THROWS_WITH(refuse_nonfinite_action("env 0 (val task 3, step 2)", a),
                    "env 0 (val task 3, step 2): non-finite action (nan, 1.5); step refused");
}
