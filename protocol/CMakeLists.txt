# navenv::protocol - the shared-memory protocol, server loop and client library. Of env/ it uses
# only the table of step fields (navenv/env/step_fields.hpp), which the layout is made from;
# no env code runs in it: navenv-server is the thin adapter that plugs the vector env in.
add_library(navenv_protocol
  src/layout.cpp
  src/wait.cpp
  src/segment.cpp
  src/server.cpp
  src/client.cpp
  src/served_stepper.cpp
  src/launch.cpp
  src/soak.cpp
)
add_library(navenv::protocol ALIAS navenv_protocol)
target_include_directories(navenv_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(navenv_protocol
  PUBLIC navenv::env navenv::util nlohmann_json::nlohmann_json Boost::headers Threads::Threads
  PRIVATE navenv::options)
# Boost.Interprocess uses shm_open (librt on older glibc).
find_library(NAVENV_LIBRT rt)
if(NAVENV_LIBRT)
  target_link_libraries(navenv_protocol PUBLIC ${NAVENV_LIBRT})
endif()

# The env process, a minimal learner, the benchmark of the served rings and the soak.
add_executable(navenv-server apps/server_main.cpp)
target_link_libraries(navenv-server PRIVATE navenv::protocol navenv::env CLI11::CLI11 navenv::options)

add_executable(navenv-random-agent apps/random_agent_main.cpp)
target_link_libraries(navenv-random-agent PRIVATE navenv::protocol CLI11::CLI11 navenv::options)

# navenv-shm-bench: the vector env served over shared memory against the same envs in-process.
add_executable(navenv-shm-bench apps/shm_bench_main.cpp)
target_link_libraries(navenv-shm-bench PRIVATE navenv::protocol navenv::env navenv::util
  CLI11::CLI11 navenv::options)
# It starts navenv-server from its own directory.
add_dependencies(navenv-shm-bench navenv-server)

# navenv-soak: a long server + client run that checks nothing leaks or is lost.
add_executable(navenv-soak apps/soak_main.cpp)
target_link_libraries(navenv-soak PRIVATE navenv::protocol navenv::util CLI11::CLI11
  navenv::options)
add_dependencies(navenv-soak navenv-server)
