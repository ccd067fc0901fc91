#include "navenv/env/trajectory.hpp"

#include <vector>

namespace navenv {

nlohmann::ordered_json trajectory_line(int step, const EnvState& st, const float* obs, int obs_dim,
                                       const StepResult& r, const float* action) {
  nlohmann::ordered_json j;
  j["step"] = step;
  j["x"] = st.car.x;
  j["y"] = st.car.y;
  j["theta"] = st.car.theta;
  j["v"] = st.car.v;
  j["gamma"] = st.car.gamma;
  j["obs"] = std::vector<float>(obs, obs + obs_dim);
  if (action) {
    j["a"] = action[0];
    j["omega"] = action[1];
  }
#define NAVENV_X(name, type) j[#name] = r.name;
  NAVENV_STEP_RESULT_FIELDS(NAVENV_X)
#undef NAVENV_X
  return j;
}

void add_episode_summary(nlohmann::ordered_json& j, const EnvState& st, const StepResult& r) {
  j["outcome"] = outcome_name(r.outcome);
  j["episode_return"] = st.episode_return;
  j["episode_cost"] = st.episode_cost;
  j["episode_length"] = st.elapsed;
  j["episode_min_clearance"] = st.episode_min_clearance;
}

}  // namespace navenv
