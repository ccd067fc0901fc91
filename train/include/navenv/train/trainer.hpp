#pragma once
/// @file trainer.hpp
/// navenv-train's run: PPO / Lagrangian PPO on navenv with the envs in a navenv-server (spawned
/// as a child, or attached by name) or in this process, writing a run folder (run_folder.hpp).
/// Under mpirun each of R ranks drives its own envs and they train one policy; rank 0 writes.
#include <cstdint>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "navenv/agent/collective.hpp"
#include "navenv/agent/config.hpp"
#include "navenv/env/config.hpp"

namespace navenv::train {

/// Where the envs are stepped.
enum class Backend {
  in_process,   ///< this process, sequentially (--in-process)
  server,       ///< a running navenv-server, attached by name (--server NAME)
  spawn_server  ///< a navenv-server child of this process (the default with the protocol)
};
/// "in-process", "server", "spawn-server" (config.json's and the checkpoints' "backend").
const char* backend_name(Backend b);

/// navenv-train's options (its --help says each).
struct TrainOptions {
  std::string config;      ///< agent config JSON, with an optional "env" object
  std::string server;      ///< --server NAME ("{rank}" stands for the rank)
  std::string dataset;     ///< required unless attached to a server
  std::string out;         ///< the run folder
  std::string resume;      ///< full checkpoint to continue from
  std::string server_bin;  ///< navenv-server for a spawned server (default: beside the program)
  bool spawn = false, in_process = false, quiet = false, overwrite = false;
  std::optional<std::uint64_t> seed;  ///< overrides the config's
  std::optional<std::int64_t> steps;  ///< overrides total_steps
  int cpu = -1;                       ///< the learner's CPU; a spawned server gets the next one
  std::string command_line;           ///< recorded in config.json
};

/// The agent config of --config (--seed and --steps applied) and its "env" object.
struct Configs {
  agent::AgentConfig agent;
  EnvConfig env;
};
Configs load_configs(const TrainOptions& o);

/// What the ranks of one run must agree on (agent::check_same_settings): the agent config with
/// --seed and --steps applied, and the env config; not update_threads, which gives the same bytes
/// with one or two.
nlohmann::json rank_settings(const Configs& c);

/// Trains until total_steps or a stop signal. Returns 0 when done, 130 when a signal stopped it
/// cleanly (the learner is saved in both cases). Throws std::runtime_error saying what failed and
/// which iteration the run folder keeps.
int run_training(const TrainOptions& o, agent::Collective& comm);

}  // namespace navenv::train
