# navenv::protocol - the shared-memory protocol, server loop, client library and the server's
# thread pool. Of env/ it uses only the table of step fields (navenv::step_fields, header-only),
# which the layout is made from; no env code runs in it.
add_library(navenv_protocol
  src/layout.cpp
  src/wait.cpp
  src/segment.cpp
  src/server.cpp
  src/client.cpp
  src/launch.cpp
  src/soak.cpp
  src/worker_pool.cpp
)
add_library(navenv::protocol ALIAS navenv_protocol)
target_include_directories(navenv_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# util is PUBLIC: client.hpp includes its process_owner.hpp.
target_link_libraries(navenv_protocol
  PUBLIC navenv::step_fields navenv::util nlohmann_json::nlohmann_json Boost::headers
         Threads::Threads
  PRIVATE navenv::options)
# Boost.Interprocess uses shm_open (librt on older glibc).
find_library(NAVENV_LIBRT rt)
if(NAVENV_LIBRT)
  target_link_libraries(navenv_protocol PUBLIC ${NAVENV_LIBRT})
endif()

# The small targets beside the protocol that link all of navenv::env: the two adapters between
# the protocol and the vector env, and the benchmark navenv::shm_bench. navenv::vec_env_backend
# plugs the vector env into the server.
add_library(navenv_vec_env_backend src/vec_env_backend.cpp)
add_library(navenv::vec_env_backend ALIAS navenv_vec_env_backend)
target_link_libraries(navenv_vec_env_backend PUBLIC navenv::protocol navenv::env
  PRIVATE navenv::options)

# navenv::served_stepper is navenv::EnvStepper over a Client: the learners' side.
add_library(navenv_served_stepper src/served_stepper.cpp)
add_library(navenv::served_stepper ALIAS navenv_served_stepper)
target_link_libraries(navenv_served_stepper PUBLIC navenv::protocol navenv::env
  PRIVATE navenv::options)

# navenv::shm_bench is navenv-shm-bench's run (run_shm_bench): its baseline steps the same envs
# in-process.
add_library(navenv_shm_bench src/shm_bench.cpp)
add_library(navenv::shm_bench ALIAS navenv_shm_bench)
target_link_libraries(navenv_shm_bench PUBLIC navenv::protocol PRIVATE navenv::env navenv::util
  navenv::options)

# The env process, a minimal learner, the benchmark of the served rings and the soak.
add_executable(navenv-server apps/server_main.cpp)
target_link_libraries(navenv-server PRIVATE navenv::vec_env_backend navenv::env CLI11::CLI11
  navenv::options)

add_executable(navenv-random-agent apps/random_agent_main.cpp)
target_link_libraries(navenv-random-agent PRIVATE navenv::protocol CLI11::CLI11 navenv::options)

# navenv-shm-bench: the vector env served over shared memory against the same envs in-process.
add_executable(navenv-shm-bench apps/shm_bench_main.cpp)
target_link_libraries(navenv-shm-bench PRIVATE navenv::shm_bench navenv::util CLI11::CLI11
  navenv::options)
# It starts navenv-server from its own directory.
add_dependencies(navenv-shm-bench navenv-server)

# navenv-soak: a long server + client run that checks nothing leaks or is lost.
add_executable(navenv-soak apps/soak_main.cpp)
target_link_libraries(navenv-soak PRIVATE navenv::protocol navenv::util CLI11::CLI11
  navenv::options)
add_dependencies(navenv-soak navenv-server)
