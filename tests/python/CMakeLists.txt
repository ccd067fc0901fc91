# The Python package's tests (pytest from Debian's python3-pytest): every tests/python/test_*.py
# is one CTest test (label python), run by /usr/bin/python3 against this build's package.
execute_process(COMMAND ${Python3_EXECUTABLE} -c "import pytest, numpy" RESULT_VARIABLE navenv_no_pytest
                OUTPUT_QUIET ERROR_QUIET)
if(navenv_no_pytest)
  message(WARNING "${Python3_EXECUTABLE} lacks pytest or numpy: the Python tests are not registered "
                  "(bash scripts/bootstrap.sh installs python3-pytest)")
  return()
endif()
# The files that test against the real Gymnasium and Stable-Baselines3 run once per Gymnasium
# version of ../shared/thirdparty (on NAVENV_PYTHONPATH, read by conftest.py); without that folder
# they run once and skip with a message.
set(NAVENV_THIRDPARTY ${NAVENV_SHARED_DIR}/thirdparty)
set(NAVENV_THIRDPARTY_TESTS test_gymnasium test_sb3 test_examples test_docs)
file(GLOB NAVENV_PY_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.py)
set(NAVENV_PY_PRELOAD "")
if(NAVENV_SANITIZE)
  # Under ASan/UBSan, the tests that drive the bindings from several threads, with python
  # started on the sanitizer runtimes (an instrumented extension cannot load otherwise). CPython
  # keeps its interned objects to the end: leak checking stays off for it.
  set(NAVENV_PY_TESTS ${CMAKE_CURRENT_SOURCE_DIR}/test_fuzz_bindings.py
                      ${CMAKE_CURRENT_SOURCE_DIR}/test_threads.py)
  foreach(rt asan ubsan)
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=lib${rt}.so
                    OUTPUT_VARIABLE lib OUTPUT_STRIP_TRAILING_WHITESPACE)
    list(APPEND NAVENV_PY_PRELOAD ${lib})
  endforeach()
  list(JOIN NAVENV_PY_PRELOAD ":" NAVENV_PY_PRELOAD)
  set(NAVENV_PY_PRELOAD ";LD_PRELOAD=${NAVENV_PY_PRELOAD};ASAN_OPTIONS=detect_leaks=0:abort_on_error=1")
endif()
# The files that take more than a few seconds (label slow, tests/CMakeLists.txt).
set(NAVENV_SLOW_PY_TESTS test_docs test_examples test_fork test_fuzz_bindings test_gymnasium
                         test_input_files test_interrupt test_pip_install test_plot_recipes
                         test_ppo_torch test_sb3 test_server test_threads)
foreach(file ${NAVENV_PY_TESTS})
  get_filename_component(stem ${file} NAME_WE)
  set(variants "plain")
  if(stem IN_LIST NAVENV_THIRDPARTY_TESTS AND EXISTS ${NAVENV_THIRDPARTY}/gymnasium-1.3.0)
    set(variants gymnasium-1.0.0 gymnasium-1.3.0)
  endif()
  foreach(variant ${variants})
    set(name python.${stem})
    set(pypath "")
    if(NOT variant STREQUAL "plain")
      set(name python.${stem}.${variant})
      set(pypath "${NAVENV_THIRDPARTY}/${variant}:${NAVENV_THIRDPARTY}/stable-baselines3-2.4.1")
    endif()
    add_test(NAME ${name}
             COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${file}
             WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
    # pytest exits 5 when a file collects no test, which a module-level skip does (no
    # ../shared/thirdparty): CTest reports it as skipped, with pytest's reason in the output.
    set_tests_properties(${name} PROPERTIES LABELS python TIMEOUT 300 SKIP_RETURN_CODE 5
      ENVIRONMENT "NAVENV_BUILD_DIR=${PROJECT_BINARY_DIR};NAVENV_SOURCE_DIR=${PROJECT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1;NAVENV_PYTHONPATH=${pypath}${NAVENV_PY_PRELOAD}")
    if(stem IN_LIST NAVENV_SLOW_PY_TESTS)
      set_property(TEST ${name} APPEND PROPERTY LABELS slow)
    endif()
  endforeach()
endforeach()
# pip install . into a fresh venv compiles the package from scratch (2-4 minutes on 2 cores):
# a longer timeout, its own label, and run serially, as its -j(nproc) build would starve the
# tests beside it.
if(TEST python.test_pip_install)
  set_tests_properties(python.test_pip_install PROPERTIES LABELS "python;pip;slow" TIMEOUT 1200
                       RUN_SERIAL ON)
endif()
