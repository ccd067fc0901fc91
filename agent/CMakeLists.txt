# navenv::agent - the learner (PPO / Lagrangian PPO on Eigen). It depends on neither env/ nor
# protocol/, only on navenv::util (Rng, JSON files); navenv::train joins it to the envs.
add_library(navenv_agent
  src/config.cpp
  src/gemm.cpp
  src/elementwise.cpp
  src/mlp.cpp
  src/policy.cpp
  src/normalizer.cpp
  src/gae.cpp
  src/losses.cpp
  src/lagrange.cpp
  src/learner.cpp
  src/helper_thread.cpp
  src/checkpoint.cpp
  src/metrics.cpp
  src/collective.cpp
)
add_library(navenv::agent ALIAS navenv_agent)
target_include_directories(navenv_agent PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# util is PUBLIC: our headers include its rng.hpp (mlp.hpp, learner.hpp) and json_file.hpp
# (checkpoint.hpp).
target_link_libraries(navenv_agent PUBLIC navenv::util Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE navenv::options)
# No fused multiply-add contraction: a sample's log-prob must be bit-identical whether computed
# while acting or in the update (the PPO ratio is exactly 1 before the first step).
target_compile_options(navenv_agent PRIVATE -ffp-contract=off)

# The learner's matrix products (src/gemm.cpp) pick AVX2 + FMA at run time where cpuid has them,
# so a default build runs on any x86-64 and is fast on the machines that have them; the passes
# around them (src/elementwise.cpp) follow on the same instruction set, with the same bytes.

# The programs parse flags and call navenv::train (train/), which steps the envs.
foreach(tool train eval)
  add_executable(navenv-${tool} apps/${tool}_main.cpp)
  target_link_libraries(navenv-${tool} PRIVATE navenv::train CLI11::CLI11 navenv::options)
endforeach()

# Data-parallel training under mpirun (Open MPI, found by FindMPI): the Collective of
# collective.hpp on MPI_COMM_WORLD, linked into navenv-train only; the learner never sees MPI.
find_package(MPI COMPONENTS CXX)
if(MPI_CXX_FOUND)
  set_target_properties(MPI::MPI_CXX PROPERTIES IMPORTED_GLOBAL TRUE)  # tests/agent links it too
  add_library(navenv_agent_mpi STATIC src/mpi_collective.cpp)
  target_include_directories(navenv_agent_mpi PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(navenv_agent_mpi PUBLIC navenv::agent MPI::MPI_CXX PRIVATE navenv::options)
  target_link_libraries(navenv-train PRIVATE navenv_agent_mpi)
  target_compile_definitions(navenv-train PRIVATE NAVENV_HAVE_MPI=1)
  add_executable(navenv-mpi-bench apps/mpi_bench_main.cpp)
  target_link_libraries(navenv-mpi-bench PRIVATE navenv_agent_mpi navenv::util CLI11::CLI11
                                                 navenv::options)
else()
  message(STATUS "navenv: MPI not found; navenv-train runs single-process only (libopenmpi-dev)")
endif()
if(TARGET navenv-server)
  add_dependencies(navenv-train navenv-server)
endif()

add_executable(navenv-agent-bench apps/agent_bench_main.cpp)
target_link_libraries(navenv-agent-bench PRIVATE navenv::agent CLI11::CLI11 navenv::options)
