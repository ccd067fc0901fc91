# The Python package `navenv`: three pybind11 modules over the C++ libraries (navenv._env: the
# VecEnv and protocol::Client; navenv._agent: the learner's config, metrics table and policy
# files; navenv._train: the training harness) and the pure-Python package around them, assembled in <build>/python/navenv so that
# PYTHONPATH=<build>/python imports it. Built for Debian's /usr/bin/python3 (numpy, torch).
find_package(Python3 REQUIRED COMPONENTS Interpreter Development)
find_package(pybind11 2.10 CONFIG REQUIRED)

set(NAVENV_PY_DIR ${PROJECT_BINARY_DIR}/python/navenv)

function(navenv_python_module target name)
  pybind11_add_module(${target} ${ARGN})
  set_target_properties(${target} PROPERTIES OUTPUT_NAME ${name}
    LIBRARY_OUTPUT_DIRECTORY ${NAVENV_PY_DIR})
  target_link_libraries(${target} PRIVATE navenv::options)
endfunction()

navenv_python_module(navenv_py_env _env src/env_module.cpp)
target_link_libraries(navenv_py_env PRIVATE navenv::env navenv::protocol)
navenv_python_module(navenv_py_agent _agent src/agent_module.cpp)
# navenv::env for the config files' "env" object (parsed as navenv-train parses it).
target_link_libraries(navenv_py_agent PRIVATE navenv::agent navenv::env)
navenv_python_module(navenv_py_train _train src/train_module.cpp)
target_link_libraries(navenv_py_train PRIVATE navenv::train)

# The .py files are copied at build time (not configure time), so an edit lands on `cmake --build`.
file(GLOB NAVENV_PY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/navenv/*.py)
set(NAVENV_PY_COPIES "")
foreach(src ${NAVENV_PY_SOURCES})
  get_filename_component(fname ${src} NAME)
  add_custom_command(OUTPUT ${NAVENV_PY_DIR}/${fname}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${src} ${NAVENV_PY_DIR}/${fname}
    DEPENDS ${src} VERBATIM)
  list(APPEND NAVENV_PY_COPIES ${NAVENV_PY_DIR}/${fname})
endforeach()
# The shipped datasets, as package data (navenv.dataset_path("safety700")).
file(GLOB NAVENV_DATASETS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/datasets/*.json)
foreach(src ${NAVENV_DATASETS})
  get_filename_component(fname ${src} NAME)
  add_custom_command(OUTPUT ${NAVENV_PY_DIR}/data/${fname}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${src} ${NAVENV_PY_DIR}/data/${fname}
    DEPENDS ${src} VERBATIM)
  list(APPEND NAVENV_PY_COPIES ${NAVENV_PY_DIR}/data/${fname})
endforeach()
add_custom_target(navenv_py_package ALL DEPENDS ${NAVENV_PY_COPIES})
add_dependencies(navenv_py_package navenv_py_env navenv_py_agent navenv_py_train)
