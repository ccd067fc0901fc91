#pragma once
/// @file action_check.hpp
/// The refusal of a non-finite action, in one place for every caller that steps an env
/// (VecEnv::step, the Python bindings, navenv-eval): a NaN or inf action is never integrated,
/// and the message names the env ("env 3: non-finite action (nan, 0.5); step refused").

#include <cmath>
#include <cstddef>
#include <cstdio>
#include <stdexcept>

namespace navenv {

/// Whether the `action_dim` components of `action` are all finite.
inline bool finite_action(const float* action, int action_dim) {
  for (int k = 0; k < action_dim; ++k)
    if (!std::isfinite(action[k])) return false;
  return true;
}

/// Throws std::invalid_argument("<who>: non-finite action (<a>, <omega>); step refused"), with
/// a = action[0] and omega = action[1] printed by %g. `who` names the env, e.g. "env 3".
[[noreturn]] inline void refuse_nonfinite_action(const char* who, const float* action) {
  char msg[256];
  std::snprintf(msg, sizeof msg, "%s: non-finite action (%g, %g); step refused", who,
                static_cast<double>(action[0]), static_cast<double>(action[1]));
  throw std::invalid_argument(msg);
}

/// Refuses (refuse_nonfinite_action, naming "env <first + i>") the first row i of `actions`
/// (`count` rows of `action_dim` >= 2 floats) that has a non-finite component.
inline void check_finite_actions(int first, int count, const float* actions, int action_dim) {
  for (int i = 0; i < count; ++i) {
    const float* row = actions + static_cast<std::ptrdiff_t>(i) * action_dim;
    if (!finite_action(row, action_dim)) {
      char who[32];
      std::snprintf(who, sizeof who, "env %d", first + i);
      refuse_nonfinite_action(who, row);
    }
  }
}

}  // namespace navenv
