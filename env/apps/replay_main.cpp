// navenv-replay: runs one episode of a task with actions from a CSV file and prints one JSON
// object per line per step (step 0 is the state after reset).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "navenv/env/env.hpp"
#include "navenv/env/trajectory.hpp"
#include "navenv/util/cli.hpp"
#include "navenv/util/input_file.hpp"
#include "navenv/util/number.hpp"

namespace {

struct Action {
  double a, omega;
};

std::string trim(std::string s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  const auto e = s.find_last_not_of(" \t\r\n");
  return b == std::string::npos ? "" : s.substr(b, e - b + 1);
}

std::vector<Action> read_actions(const std::string& path) {
  std::istringstream in(navenv::read_input_file(path, "actions CSV"));
  std::string line;
  if (!std::getline(in, line) || trim(line) != "a,omega")
    throw std::runtime_error(path + ":1: expected the header 'a,omega'");
  std::vector<Action> out;
  for (int ln = 2; std::getline(in, line); ++ln) {
    line = trim(line);
    if (line.empty()) continue;
    const auto comma = line.find(',');
    if (comma == std::string::npos || line.find(',', comma + 1) != std::string::npos)
      throw std::runtime_error(path + ":" + std::to_string(ln) + ": expected two values 'a,omega'");
    // Exactly what Python's float() reads and a float32 action holds: no hex, inf, nan or 1e39.
    const std::string cell[2] = {trim(line.substr(0, comma)), trim(line.substr(comma + 1))};
    double value[2] = {};
    for (int k = 0; k < 2; ++k) {
      const auto v = navenv::parse_decimal_float(cell[k]);
      if (!v)
        throw std::runtime_error(path + ":" + std::to_string(ln) + ": " + (k ? "omega" : "a") +
                                 ": expected a finite decimal number within the float32 range, "
                                 "got '" +
                                 cell[k] + "'");
      value[k] = *v;
    }
    const Action act{value[0], value[1]};
    out.push_back(act);
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Replay one episode of a navenv task with given actions; prints JSON lines."};
  std::string dataset_path, split_str = "val", actions_path, config_path;
  int task = 0;
  app.add_option("--dataset", dataset_path, "dataset JSON file")
      ->required()
      ->check(navenv::cli::non_empty_path());
  app.add_option("--split", split_str, "train or val")->check(CLI::IsMember({"train", "val"}));
  app.add_option("--task", task, "task index in the split")
      ->required()
      ->check(navenv::cli::integer(0, std::numeric_limits<int>::max()));
  app.add_option("--actions", actions_path, "CSV with header 'a,omega', one action per line")
      ->required()
      ->check(navenv::cli::non_empty_path());
  app.add_option("--config", config_path, "env config JSON (defaults of the spec otherwise)")
      ->check(navenv::cli::non_empty_path());
  NAVENV_CLI_PARSE(app, argc, argv);

  try {
    const navenv::EnvConfig cfg =
        config_path.empty() ? navenv::EnvConfig{} : navenv::load_env_config(config_path);
    const navenv::Split split = navenv::parse_split(split_str);
    navenv::Scenario sc(navenv::load_dataset(dataset_path, cfg.vehicle), cfg);
    const int n = static_cast<int>(sc.dataset().tasks(split).size());
    if (task < 0 || task >= n)
      throw std::runtime_error("--task " + std::to_string(task) + ": split " + split_str + " of " +
                               dataset_path + " has " + std::to_string(n) + " tasks");
    const std::vector<Action> actions = read_actions(actions_path);

    navenv::EnvState st = navenv::make_env_state(sc);
    std::vector<float> obs(static_cast<std::size_t>(sc.obs_dim()));
    navenv::StepResult r0;
    r0.min_clearance = navenv::reset_env(sc, st, split, task, obs.data());
    std::cout << navenv::trajectory_line(0, st, obs.data(), sc.obs_dim(), r0).dump() << '\n';
    for (std::size_t i = 0; i < actions.size(); ++i) {
      const navenv::StepResult r =
          navenv::step_env(sc, st, split, actions[i].a, actions[i].omega, obs.data());
      auto j = navenv::trajectory_line(static_cast<int>(i) + 1, st, obs.data(), sc.obs_dim(), r);
      if (r.terminated || r.truncated) navenv::add_episode_summary(j, st, r);
      std::cout << j.dump() << '\n';
      if (r.terminated || r.truncated) break;
    }
  } catch (const std::exception& e) {
    std::cerr << "navenv-replay: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
