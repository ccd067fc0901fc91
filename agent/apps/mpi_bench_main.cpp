// navenv-mpi-bench: the time of one gradient allreduce (MpiCollective::average, what the learner
// calls once per network per minibatch) between the ranks of mpirun, for given buffer sizes.
// Rank 0 prints one JSON object.
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <vector>

#include <mpi.h>

#include "mpi_collective.hpp"
#include "navenv/util/cli.hpp"

using namespace navenv::agent;

int main(int argc, char** argv) {
  CLI::App app{"navenv-mpi-bench: time of one float allreduce between the ranks (run by mpirun)"};
  std::vector<int> sizes{7492, 7425};
  int repeats = 2000;
  app.add_option("--floats", sizes,
                 "buffer sizes in floats (default: the actor's and a critic's gradient with the "
                 "shipped configs, 7492 and 7425)")
      ->check(navenv::cli::integer(1, 1 << 28));
  app.add_option("--repeats", repeats, "allreduces per size")
      ->check(navenv::cli::integer(1, 1'000'000'000));
  NAVENV_CLI_PARSE(app, argc, argv);
  if (!launched_by_mpi()) {
    std::fprintf(stderr, "navenv-mpi-bench: error: run it with mpirun -np R\n");
    return 1;
  }
  try {
    MpiSession session(argc, argv);
    MpiCollective world;
    std::string json = "{\"ranks\": " + std::to_string(world.size()) + ", \"allreduce\": [";
    for (std::size_t k = 0; k < sizes.size(); ++k) {
      std::vector<float> buf(static_cast<std::size_t>(sizes[k]), 1.0f);
      for (int i = 0; i < 50; ++i) world.average(buf.data(), buf.size());  // warm up
      MPI_Barrier(MPI_COMM_WORLD);
      const auto t0 = std::chrono::steady_clock::now();
      for (int i = 0; i < repeats; ++i) world.average(buf.data(), buf.size());
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      char item[160];
      std::snprintf(item, sizeof item, "%s{\"floats\": %d, \"repeats\": %d, \"us_per_call\": %.2f}",
                    k ? ", " : "", sizes[k], repeats, 1e6 * s / repeats);
      json += item;
    }
    if (world.rank() == 0) std::printf("%s]}\n", json.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "navenv-mpi-bench: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
