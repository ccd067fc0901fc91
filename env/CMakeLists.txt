# navenv::step_fields - the table of step outputs (navenv/env/step_fields.hpp) alone, header-only:
# what the shared-memory protocol's layout is made from, without the simulation.
add_library(navenv_step_fields INTERFACE)
add_library(navenv::step_fields ALIAS navenv_step_fields)
target_include_directories(navenv_step_fields INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)

# navenv::env - the simulation library. It never includes protocol/ or agent/.
add_library(navenv_env
  src/config.cpp
  src/dataset.cpp
  src/moving.cpp
  src/scenario.cpp
  src/env.cpp
  src/vector_env.cpp
  src/env_stepper.cpp
  src/env_spec.cpp
  src/generate.cpp
  src/polamp_import.cpp
  src/polamp_model.cpp
  src/render.cpp
  src/trajectory.cpp
)
add_library(navenv::env ALIAS navenv_env)
target_include_directories(navenv_env PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# util is PUBLIC: config.hpp (kPi) and vector_env.hpp (Rng) include its headers.
target_link_libraries(navenv_env PUBLIC navenv::step_fields navenv::util nlohmann_json::nlohmann_json
  PRIVATE box2d::box2d navenv::options)

# Command-line tools, and the env's throughput benchmark (navenv-env-bench).
foreach(tool dataset replay render env-bench)
  string(REPLACE "-" "_" stem ${tool})
  add_executable(navenv-${tool} apps/${stem}_main.cpp)
  target_link_libraries(navenv-${tool} PRIVATE navenv::env CLI11::CLI11 navenv::options)
endforeach()
