# Protocol tests: one executable per *.test.cpp (test_protocol_<stem>, ctest protocol.<stem>,
# label protocol). The process tests start the real navenv-server and navenv-random-agent.
navenv_add_tests(protocol navenv::protocol navenv::util)

# The VecEnv adapter runs the real envs.
if(TARGET test_protocol_vec_env_backend)
  target_link_libraries(test_protocol_vec_env_backend PRIVATE navenv::vec_env_backend)
endif()

# Fault and equivalence tests against the real processes.
if(TARGET test_protocol_process)
  target_link_libraries(test_protocol_process PRIVATE navenv::env)
  target_compile_definitions(test_protocol_process PRIVATE
    NAVENV_SERVER_BIN="$<TARGET_FILE:navenv-server>"
    NAVENV_RANDOM_AGENT_BIN="$<TARGET_FILE:navenv-random-agent>")
  add_dependencies(test_protocol_process navenv-server navenv-random-agent)
  if(TARGET navenv-train)  # the trainer's spawned server: it must die with the trainer
    target_compile_definitions(test_protocol_process PRIVATE
      NAVENV_TRAIN_BIN="$<TARGET_FILE:navenv-train>")
    add_dependencies(test_protocol_process navenv-train)
  endif()
endif()

# The benchmark end to end (tiny run: it proves the program works, it measures nothing).
add_test(NAME protocol.bench_shm COMMAND bash -c
  "set -euo pipefail; \"$0\" --dataset \"$1\" --group-size 4 --groups 2 --seconds 0.6 --repeats 1 --server-cpu -1 --client-cpu -1 --json | grep -E '\"steps_per_second\":[0-9].*\"roundtrip_us_p99\"|\"roundtrip_us_p99\".*\"steps_per_second\":[0-9]'"
  $<TARGET_FILE:navenv-shm-bench> ${PROJECT_SOURCE_DIR}/datasets/safety.json)
set_tests_properties(protocol.bench_shm PROPERTIES LABELS protocol TIMEOUT 300)

# Everything the protocol tests run, for `cmake --build --target navenv-protocol-tests` (the TSan
# job builds only this).
add_custom_target(navenv-protocol-tests)
add_dependencies(navenv-protocol-tests ${NAVENV_TEST_TARGETS_protocol} navenv-server navenv-random-agent)
add_dependencies(navenv-protocol-tests navenv-shm-bench)

navenv_label_slow(protocol.process protocol.segment protocol.server protocol.soak)
