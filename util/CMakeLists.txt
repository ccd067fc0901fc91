# navenv::util - small helpers that env, protocol, agent and the tests share, one file per job.
# It sits below env (util <- env <- protocol <- agent) and uses nothing of navenv.
add_library(navenv_util
  src/atomic_file.cpp
  src/child_process.cpp
  src/input_file.cpp
  src/json_file.cpp
  src/run_lock.cpp
)
add_library(navenv::util ALIAS navenv_util)
target_include_directories(navenv_util PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(navenv_util PUBLIC nlohmann_json::nlohmann_json PRIVATE navenv::options)
