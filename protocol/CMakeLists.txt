# navenv::protocol - the shared-memory protocol, server loop, client library and the server's
# thread pool. Of env/ it uses only the table of step fields (navenv::step_fields, header-only),
# which the layout is made from; no env code runs in it.
add_library(navenv_protocol
  src/layout.cpp
  src/wait.cpp
  src/segment.cpp
  src/server.cpp
  src/client.cpp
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

# navenv::vec_env_backend - the adapter that plugs the vector env into the server: the one part of
# protocol/ that links all of navenv::env.
add_library(navenv_vec_env_backend src/vec_env_backend.cpp)
add_library(navenv::vec_env_backend ALIAS navenv_vec_env_backend)
target_link_libraries(navenv_vec_env_backend PUBLIC navenv::protocol navenv::env
  PRIVATE navenv::options)

# The env process, a minimal learner, and the benchmark (env and shm subcommands).
add_executable(navenv-server apps/server_main.cpp)
target_link_libraries(navenv-server PRIVATE navenv::vec_env_backend navenv::env CLI11::CLI11
  navenv::options)

add_executable(navenv-random-agent apps/random_agent_main.cpp)
target_link_libraries(navenv-random-agent PRIVATE navenv::protocol CLI11::CLI11 navenv::options)

# navenv-bench: `env` (the vector env in-process) and `shm` (served over shared memory).
add_executable(navenv-bench apps/bench_main.cpp)
target_link_libraries(navenv-bench PRIVATE navenv::protocol navenv::env navenv::util CLI11::CLI11
  navenv::options)
# The shm benchmark starts navenv-server from its own directory.
add_dependencies(navenv-bench navenv-server)

# navenv-soak: a long server + client run that checks nothing leaks or is lost.
add_executable(navenv-soak apps/soak_main.cpp)
target_link_libraries(navenv-soak PRIVATE navenv::protocol navenv::util CLI11::CLI11
  navenv::options)
add_dependencies(navenv-soak navenv-server)
