# Agent tests: one executable per *.test.cpp (test_agent_<stem>, ctest agent.<stem>, label agent).
navenv_add_tests(agent navenv::agent)

# The programs end to end (in-process and spawned-server runs must agree byte for byte).
if(TARGET navenv-train AND TARGET navenv-eval)
  add_test(NAME agent.train_eval_smoke
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/train_eval_smoke.sh $<TARGET_FILE_DIR:navenv-train> ${CMAKE_CURRENT_SOURCE_DIR}/../..)
  set_tests_properties(agent.train_eval_smoke PROPERTIES LABELS agent TIMEOUT 600)
  add_dependencies(test_agent_config navenv-train navenv-eval)
  add_dependencies(test_agent_cli navenv-train navenv-eval)
endif()

# The learner test runs under ThreadSanitizer too (its update helper thread): label threads.
set_tests_properties(agent.learner PROPERTIES LABELS "agent;threads")
