// Catch2's runner between MPI_Init_thread and MPI_Finalize, for tests run by mpiexec. Built,
// like tests/catch_main.cpp, without the project's warning flags (Catch2's own code trips GCC
// 12's -Wmaybe-uninitialized under ASan).
#define CATCH_CONFIG_RUNNER
#include <mpi.h>

#include <catch2/catch.hpp>

int main(int argc, char** argv) {
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
  int result = Catch::Session().run(argc, argv);
  // The ranks run the same cases; the job fails if any rank saw a failure.
  int worst = 0;
  MPI_Allreduce(&result, &worst, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  MPI_Finalize();
  return worst;
}
