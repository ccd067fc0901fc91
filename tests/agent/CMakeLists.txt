# Agent tests: one executable per *.test.cpp (test_agent_<stem>, ctest agent.<stem>, label agent).
navenv_add_tests(agent navenv::agent)

# The programs end to end (in-process and spawned-server runs must agree byte for byte).
if(TARGET navenv-train AND TARGET navenv-eval)
  add_test(NAME agent.train_eval_smoke
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/train_eval_smoke.sh $<TARGET_FILE_DIR:navenv-train> ${CMAKE_CURRENT_SOURCE_DIR}/../..)
  set_tests_properties(agent.train_eval_smoke PROPERTIES LABELS agent TIMEOUT 600)
  add_test(NAME agent.shipped_policies
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/shipped_policies.sh $<TARGET_FILE_DIR:navenv-eval> ${CMAKE_CURRENT_SOURCE_DIR}/../..)
  set_tests_properties(agent.shipped_policies PROPERTIES LABELS agent TIMEOUT 900 SKIP_RETURN_CODE 77)
  # The polamp12 policies on the reference's own tasks (../shared/polamp/maps), as the [ref] tests.
  add_test(NAME agent.shipped_policies.ref
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/shipped_policies.sh $<TARGET_FILE_DIR:navenv-eval>
                   ${CMAKE_CURRENT_SOURCE_DIR}/../.. ${NAVENV_SHARED_DIR})
  set_tests_properties(agent.shipped_policies.ref PROPERTIES LABELS "agent;reference" TIMEOUT 900
                       SKIP_RETURN_CODE 77)
  if(NOT NAVENV_HAVE_POLAMP_REF)
    set_tests_properties(agent.shipped_policies.ref PROPERTIES DISABLED TRUE)
  endif()
  add_dependencies(test_agent_config navenv-train navenv-eval)
  add_dependencies(test_agent_cli navenv-train navenv-eval)
endif()

# The learner benchmark end to end, on every kernel this CPU runs (a tiny run: it proves the
# program works and reports both peaks, it measures nothing).
if(TARGET navenv-agent-bench)
  add_test(NAME agent.agent_bench COMMAND bash -c
    "set -euo pipefail
     kernels=generic
     grep -qw fma /proc/cpuinfo && grep -qw avx2 /proc/cpuinfo && kernels=\"$kernels avx2-fma\"
     grep -qw avx512bw /proc/cpuinfo && grep -qw avx512vl /proc/cpuinfo && grep -qw avx512dq /proc/cpuinfo && kernels=\"$kernels avx512\"
     for k in $kernels; do
       NAVENV_KERNEL=$k \"$0\" --repeats 1 --peak-seconds 0.01 |
         grep -E \"\\\"kernel\\\":\\\"$k\\\".*\\\"update_samples_per_s_median\\\":[0-9].*\\\"update_fraction_of_avx2_peak\\\":[0-9].*\\\"update_fraction_of_avx512_peak\\\":[0-9]\"
     done"
    $<TARGET_FILE:navenv-agent-bench>)
  set_tests_properties(agent.agent_bench PROPERTIES LABELS agent TIMEOUT 300)
endif()

# The vector tanh against Eigen's on all 2^32 floats (about 30 s; not under the sanitizers,
# where it would take minutes and check nothing more).
if(NOT NAVENV_SANITIZE)
  add_executable(test_agent_tanh_exhaustive tanh_exhaustive.cpp)
  target_link_libraries(test_agent_tanh_exhaustive PRIVATE navenv::agent navenv::options)
  add_test(NAME agent.tanh_exhaustive COMMAND test_agent_tanh_exhaustive)
  set_tests_properties(agent.tanh_exhaustive PROPERTIES LABELS "agent;slow" TIMEOUT 600)
endif()

# The learner test runs under ThreadSanitizer too (its update helper thread): label threads.
set_tests_properties(agent.learner PROPERTIES LABELS "agent;threads")

# Data-parallel training under Open MPI (label mpi; seconds each): mpiexec -n 2 runs the learner
# test and navenv-train. Open MPI refuses root without the two variables. Under ASan these tests
# run without LeakSanitizer (address and UB checks stay on): Open MPI 4.1 leaves allocations at
# exit whose stacks LSan sees only as "<unknown module>" (unloaded MCA plugins, no frame
# pointers), so no suppression by library can match them. The learner and navenv-train code they
# run is leak-checked by the other agent tests (agent.learner, agent.train_eval_smoke).
if(TARGET navenv_agent_mpi AND MPIEXEC_EXECUTABLE)
  add_library(navenv_mpi_catch_main STATIC mpi/mpi_main.cpp)
  target_link_libraries(navenv_mpi_catch_main PUBLIC Catch2::Catch2 MPI::MPI_CXX)
  add_executable(test_agent_mpi_data_parallel mpi/data_parallel.cpp)
  set_target_properties(test_agent_mpi_data_parallel PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                                ${CMAKE_CURRENT_BINARY_DIR})
  target_link_libraries(test_agent_mpi_data_parallel PRIVATE navenv_mpi_catch_main
                                                             navenv_agent_mpi navenv::options)
  set(navenv_mpiexec ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 --oversubscribe --bind-to none)
  add_test(NAME agent.mpi.data_parallel
           COMMAND ${navenv_mpiexec} $<TARGET_FILE:test_agent_mpi_data_parallel>)
  set(navenv_mpi_tests agent.mpi.data_parallel)
  if(TARGET navenv-train AND TARGET navenv-eval)
    foreach(script train kill stop)
      add_test(NAME agent.mpi.${script}
               COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mpi/${script}.sh
                       $<TARGET_FILE_DIR:navenv-train> ${PROJECT_SOURCE_DIR} ${MPIEXEC_EXECUTABLE})
      list(APPEND navenv_mpi_tests agent.mpi.${script})
    endforeach()
    add_dependencies(test_agent_mpi_data_parallel navenv-train navenv-eval)
  endif()
  set_tests_properties(${navenv_mpi_tests} PROPERTIES LABELS "agent;mpi" TIMEOUT 120
    ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;ASAN_OPTIONS=detect_leaks=0:abort_on_error=1")
endif()

navenv_label_slow(agent.cli agent.learner agent.train_eval_smoke agent.mpi.train agent.mpi.kill
                  agent.mpi.stop)
