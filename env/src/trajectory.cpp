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
  j["reward"] = r.reward;
  j["cost"] = r.cost;
  j["terminated"] = r.terminated;
  j["truncated"] = r.truncated;
  j["collision"] = r.collision;
  j["goal_reached"] = r.goal_reached;
  j["min_clearance"] = r.min_clearance;
  j["over_speed"] = r.over_speed;
  j["over_steer"] = r.over_steer;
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
