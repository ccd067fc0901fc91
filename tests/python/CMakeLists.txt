# The Python package's tests (pytest from Debian's python3-pytest): every tests/python/test_*.py
# is one CTest test (label python), run by /usr/bin/python3 against this build's package.
execute_process(COMMAND ${Python3_EXECUTABLE} -c "import pytest, numpy" RESULT_VARIABLE navenv_no_pytest
                OUTPUT_QUIET ERROR_QUIET)
if(navenv_no_pytest)
  message(WARNING "${Python3_EXECUTABLE} lacks pytest or numpy: the Python tests are not registered "
                  "(bash scripts/bootstrap.sh installs python3-pytest)")
  return()
endif()
file(GLOB NAVENV_PY_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.py)
foreach(file ${NAVENV_PY_TESTS})
  get_filename_component(stem ${file} NAME_WE)
  add_test(NAME python.${stem}
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${file}
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(python.${stem} PROPERTIES LABELS python TIMEOUT 300
    ENVIRONMENT "NAVENV_BUILD_DIR=${PROJECT_BINARY_DIR};NAVENV_SOURCE_DIR=${PROJECT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1")
endforeach()
