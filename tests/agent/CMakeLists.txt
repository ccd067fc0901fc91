# Agent tests: one executable per *.test.cpp (test_agent_<stem>, ctest agent.<stem>, label agent).
# (navenv_add_tests globs relative to the calling directory, so it is not used from here.)
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.test.cpp)
foreach(src ${sources})
  get_filename_component(stem ${src} NAME_WE)
  set(target test_agent_${stem})
  add_executable(${target} ${src})
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  target_link_libraries(${target} PRIVATE navenv_catch_main navenv::agent navenv::options)
  add_test(NAME agent.${stem} COMMAND ${target})
  set_tests_properties(agent.${stem} PROPERTIES LABELS agent TIMEOUT 600)
endforeach()

# The programs end to end (in-process and spawned-server runs must agree byte for byte).
if(TARGET navenv-train AND TARGET navenv-eval)
  add_test(NAME agent.train_eval_smoke
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/train_eval_smoke.sh $<TARGET_FILE_DIR:navenv-train> ${CMAKE_CURRENT_SOURCE_DIR}/../..)
  set_tests_properties(agent.train_eval_smoke PROPERTIES LABELS agent TIMEOUT 600)
  add_dependencies(test_agent_config navenv-train navenv-eval)
endif()
