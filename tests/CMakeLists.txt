# One Catch2 main compiled once; one test executable per source file, named after it
# (tests/env/lidar.test.cpp -> test_env_lidar), registered with ctest under its folder label.
add_library(navenv_catch_main STATIC catch_main.cpp)
target_link_libraries(navenv_catch_main PUBLIC Catch2::Catch2)
target_compile_definitions(navenv_catch_main PUBLIC
  NAVENV_SHARED_DIR="${NAVENV_SHARED_DIR}"
  NAVENV_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  NAVENV_BIN_DIR="${PROJECT_BINARY_DIR}/bin")

if(IS_DIRECTORY "${NAVENV_SHARED_DIR}/polamp")
  set(NAVENV_HAVE_POLAMP_REF TRUE)
else()
  set(NAVENV_HAVE_POLAMP_REF FALSE)
  message(STATUS "navenv: ${NAVENV_SHARED_DIR}/polamp not found; the reference-data tests "
                 "(*.ref) are disabled")
endif()

# Tests that take more than a few seconds (2 to 4 s on a busy 2-core machine) also carry the
# label `slow`, so that `ctest --preset release -LE slow -j2` runs the others in under a minute;
# a plain ctest runs all.
# navenv_label_slow(TESTS...) labels the named tests of the calling folder that exist.
function(navenv_label_slow)
  foreach(t ${ARGN})
    if(TEST ${t})
      set_property(TEST ${t} APPEND PROPERTY LABELS slow)
    endif()
  endforeach()
endfunction()

# navenv_add_tests(FOLDER LIBS...): every tests/FOLDER/*.test.cpp becomes a test; callable from
# the folder's own CMakeLists.txt. Sets NAVENV_TEST_TARGETS_<FOLDER> in the caller's scope.
set(NAVENV_TESTS_DIR ${CMAKE_CURRENT_SOURCE_DIR})
function(navenv_add_tests folder)
  file(GLOB sources CONFIGURE_DEPENDS ${NAVENV_TESTS_DIR}/${folder}/*.test.cpp)
  set(targets)
  foreach(src ${sources})
    get_filename_component(stem ${src} NAME_WE)
    set(target test_${folder}_${stem})
    add_executable(${target} ${src})
    set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
    target_link_libraries(${target} PRIVATE navenv_catch_main ${ARGN} navenv::options)
    # Test cases tagged [ref] read ../shared/polamp: they run as their own test, FOLDER.STEM.ref,
    # which is DISABLED (reported as not run) when the folder is absent at configure time.
    file(STRINGS ${src} ref_tags REGEX "\"\\[ref\\]\"")
    set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${src})
    if(ref_tags)
      add_test(NAME ${folder}.${stem} COMMAND ${target} "~[ref]")
      add_test(NAME ${folder}.${stem}.ref COMMAND ${target} "[ref]")
      set_tests_properties(${folder}.${stem}.ref PROPERTIES LABELS "${folder};reference" TIMEOUT 600)
      if(NOT NAVENV_HAVE_POLAMP_REF)
        set_tests_properties(${folder}.${stem}.ref PROPERTIES DISABLED TRUE)
      endif()
    else()
      add_test(NAME ${folder}.${stem} COMMAND ${target})
    endif()
    set_tests_properties(${folder}.${stem} PROPERTIES LABELS ${folder} TIMEOUT 600)
    list(APPEND targets ${target})
  endforeach()
  set(NAVENV_TEST_TARGETS_${folder} ${targets} PARENT_SCOPE)
endfunction()

navenv_add_tests(util navenv::util)
navenv_add_tests(env navenv::env box2d::box2d)
# Tests that run the programs need them built first.
add_dependencies(test_env_replay navenv-replay)
add_dependencies(test_env_dataset_main navenv-dataset)
add_dependencies(test_env_render_main navenv-render)
foreach(sub protocol agent train)
  if(TARGET navenv_${sub})
    add_subdirectory(${sub})
  endif()
endforeach()

# navenv-render's HTML animation in headless chromium (skipped without it), on a trajectory that
# navenv-eval writes.
if(TARGET navenv-eval)
  add_test(NAME env.render_html
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/env/render_html.test.sh $<TARGET_FILE_DIR:navenv-render>
                   ${PROJECT_SOURCE_DIR})
  set_tests_properties(env.render_html PROPERTIES LABELS env TIMEOUT 300 SKIP_RETURN_CODE 77)
  navenv_label_slow(env.render_html)
  # The same with a moving obstacle: the page moves it with the car (a dataset written by the test).
  add_test(NAME env.render_html_moving
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/env/render_html_moving.test.sh
                   $<TARGET_FILE_DIR:navenv-render> ${PROJECT_SOURCE_DIR})
  set_tests_properties(env.render_html_moving PROPERTIES LABELS env TIMEOUT 300 SKIP_RETURN_CODE 77)
  navenv_label_slow(env.render_html_moving)
endif()

# The env benchmark end to end (a fixed tiny run: it proves the program works, it measures nothing).
add_test(NAME env.env_bench COMMAND bash -c
  "set -euo pipefail; \"$0\" --dataset \"$1\" --num-envs 4 --steps 256 --repeats 2 --json | grep -E '\"bench\":\"env\".*\"steps_per_second\":[0-9]'"
  $<TARGET_FILE:navenv-env-bench> ${PROJECT_SOURCE_DIR}/datasets/safety.json)
set_tests_properties(env.env_bench PROPERTIES LABELS env TIMEOUT 120)

if(NAVENV_FUZZ)
  add_subdirectory(fuzz)
endif()

# The Python package's pytest files (built by default, not under sanitizers or fuzzing).
if(TARGET navenv_py_env)
  add_subdirectory(python)
endif()

# What the TSan job builds and runs (ctest -L 'protocol|threads'): the protocol tests and the
# threaded learner test.
add_custom_target(navenv-tsan-tests)
foreach(t navenv-protocol-tests test_agent_learner)
  if(TARGET ${t})
    add_dependencies(navenv-tsan-tests ${t})
  endif()
endforeach()

# The short soak (tests/protocol/soak.test.cpp, label protocol) runs navenv-soak.
if(TARGET test_protocol_soak)
  add_dependencies(test_protocol_soak navenv-soak)
  add_dependencies(navenv-protocol-tests navenv-soak)
endif()
if(TARGET test_protocol_bench_cpus)
  add_dependencies(test_protocol_bench_cpus navenv-shm-bench)
endif()
