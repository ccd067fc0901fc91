// navenv-train: the learner process. PPO / Lagrangian PPO on navenv, with the envs in a
// navenv-server (spawned as a child, or attached by name; group double buffering) or in this
// process (sequential baseline). Writes runs/X/{config.json, metrics.csv, checkpoint.json,
// checkpoints/, policy.json}. Under mpirun, each of R ranks drives its own envs and they train
// one policy (agent/include/navenv/agent/collective.hpp); rank 0 writes the run folder. The run
// itself is navenv::train::run_training (train/src/trainer.cpp).
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <string>
#include <thread>

#include "navenv/train/trainer.hpp"
#include "navenv/util/cli.hpp"
#ifdef NAVENV_HAVE_MPI
#include "mpi_collective.hpp"
#endif

using namespace navenv;
using namespace navenv::agent;

namespace {

#ifdef NAVENV_HAVE_MPI
/// Rank 0's allreduce times, one line per network size (docs/scaling.md reads them).
void print_allreduce_timings(const Collective& comm) {
  const auto* mpi = dynamic_cast<const MpiCollective*>(&comm);
  if (!mpi || comm.rank() != 0) return;
  for (const auto& [n, t] : mpi->average_timings())
    std::printf("navenv-train: allreduce of %zu floats: %lld calls, mean %.1f us\n", n, t.calls,
                t.calls ? 1e6 * t.seconds / static_cast<double>(t.calls) : 0.0);
}
#else
void print_allreduce_timings(const Collective&) {}
#endif

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"navenv-train: PPO / Lagrangian PPO on navenv (the learner process)"};
  train::TrainOptions o;
  double mpi_timeout = 120;  // seconds one collective may wait for the other ranks
  app.add_option("--config", o.config, "agent config JSON (agent/configs/ppo.json or lppo.json)")
      ->required()
      ->check(navenv::cli::non_empty_path())
      ->check(CLI::ExistingFile);
  auto* server = app.add_option("--server", o.server, "attach to a running navenv-server by name");
  auto* spawn =
      app.add_flag("--spawn-server", o.spawn,
                   "start navenv-server as a child process with the config's num_envs/groups/seed "
                   "(the default when built with the protocol)");
  auto* inproc = app.add_flag("--in-process", o.in_process,
                              "step the envs in this process (sequential baseline)");
  server->excludes(spawn)->excludes(inproc);
  spawn->excludes(inproc);
  app.add_option("--dataset", o.dataset,
                 "dataset JSON (datasets/safety.json); required unless --server")
      ->check(navenv::cli::non_empty_path())
      ->check(CLI::ExistingFile);
  app.add_option("--out", o.out, "run directory (runs/X)")
      ->required()
      ->check(navenv::cli::non_empty_path());
  app.add_option("--seed", o.seed, "override the config's seed")
      ->check(navenv::cli::unsigned_integer());
  app.add_option("--steps", o.steps, "override the config's total_steps")
      ->check(navenv::cli::integer<std::int64_t>(1, std::numeric_limits<std::int64_t>::max()));
  app.add_option("--resume", o.resume, "full checkpoint to continue from (runs/X/checkpoint.json)")
      ->check(navenv::cli::non_empty_path())
      ->check(CLI::ExistingFile);
  app.add_option("--cpu", o.cpu,
                 "pin the learner's main thread to this CPU (a spawned server gets the next one; "
                 "the second update thread is not pinned)")
      ->check(navenv::cli::cpu(false));
  app.add_option("--server-bin", o.server_bin, "navenv-server binary for --spawn-server")
      ->check(navenv::cli::non_empty_path());
  app.add_flag("--quiet", o.quiet, "no progress lines");
  app.add_flag("--overwrite", o.overwrite,
               "replace an earlier run in --out (without it, or --resume, such an --out is "
               "refused)");
  app.add_option("--mpi-timeout", mpi_timeout,
                 "under mpirun: seconds one collective call may wait for the other ranks before "
                 "this rank ends the job, naming itself (a stopped or stuck rank); 0: no limit")
      ->capture_default_str()
      ->check(navenv::cli::range(0.0, 1e6));
  NAVENV_CLI_PARSE(app, argc, argv);
#ifdef NAVENV_HAVE_MPI
  // Only under mpirun: a plain run never initialises MPI.
  std::unique_ptr<MpiSession> mpi;
  std::unique_ptr<MpiCollective> world;
  if (launched_by_mpi()) {
    try {
      mpi = std::make_unique<MpiSession>(argc, argv);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "navenv-train: error: %s\n", e.what());
      return 1;
    }
    world = std::make_unique<MpiCollective>(mpi_timeout);
  }
  Collective& comm = world ? static_cast<Collective&>(*world) : single_process();
#else
  if (std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMIX_RANK")) {
    std::fprintf(stderr,
                 "navenv-train: error: started by mpirun, but this build has no MPI (install "
                 "libopenmpi-dev and reconfigure)\n");
    return 1;
  }
  Collective& comm = single_process();
#endif
  try {
    for (int i = 0; i < argc; ++i) o.command_line += std::string(i ? " " : "") + argv[i];
    const int code = train::run_training(o, comm);
    print_allreduce_timings(comm);
    return code;
  } catch (const std::exception& e) {
    if (comm.size() == 1) {
      std::fprintf(stderr, "navenv-train: error: %s\n", e.what());
      return 1;
    }
    // The other ranks wait in a collective for this one: end them all (MPI_Abort). The envs,
    // the server child and this rank's files were released on the way out of run().
    std::fprintf(stderr, "navenv-train: error on %s of %d: %s\n", comm.where().c_str(), comm.size(),
                 e.what());
    // Rank 0's message names every rank's differing settings: let its MPI_Abort end this rank
    // rather than race it (the first abort kills the job, maybe before rank 0 has printed).
    if (comm.rank() != 0 && dynamic_cast<const SettingsDiffer*>(&e)) {
      std::fflush(stderr);
      std::this_thread::sleep_for(std::chrono::seconds(10));
    }
#ifdef NAVENV_HAVE_MPI
    MpiSession::abort(1);
#endif
    return 1;
  }
}
