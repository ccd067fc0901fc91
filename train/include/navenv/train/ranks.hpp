#pragma once
/// @file ranks.hpp
/// What the ranks of a data-parallel run (mpirun) need: names that do not collide between ranks
/// or machines, a folder per rank for its server's files, one set of settings, one episode sum.
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "navenv/agent/collective.hpp"
#include "navenv/env/episode_stats.hpp"

namespace navenv::train {

/// This machine's host name, reduced to the characters a server name allows (letters, digits,
/// '.', '_', '-'; at most 64).
std::string host_name();

/// --server NAME for this rank: "{rank}" in NAME is replaced by the rank. Without it, a run of
/// several ranks is refused (they would share one server).
std::string server_name_for_rank(const std::string& given, const agent::Collective& comm);

/// The name of a server this rank spawns, unique across the machines and ranks of a job:
/// "train-PID" alone, "train-HOST-PID-rR" under mpirun.
std::string spawned_server_name(const agent::Collective& comm);

/// Where this rank's spawned server keeps env_config.json and server.log: the run folder for
/// rank 0, a folder of its own under TMPDIR for the others (possibly on another machine).
std::filesystem::path rank_files_dir(const std::filesystem::path& out,
                                     const agent::Collective& comm);

/// The episodes of all ranks; `stop` becomes true on every rank if it was on any.
void merge_over_ranks(EpisodeStats& episodes, agent::Collective& comm, bool& stop);

}  // namespace navenv::train
