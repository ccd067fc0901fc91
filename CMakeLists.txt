cmake_minimum_required(VERSION 3.22)
project(navenv VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# The libraries are also linked into the Python modules (python/), which are shared objects.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Every program lands in <build>/bin, so the README and scripts name one place.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

option(NAVENV_WERROR "Treat warnings as errors (CI)" OFF)
option(NAVENV_BUILD_TESTS "Build the Catch2 tests" ON)
set(NAVENV_SANITIZE "" CACHE STRING "Sanitizers: '', 'address,undefined' or 'thread'")
# libFuzzer targets (tests/fuzz, clang only): the libraries get fuzzer coverage and ASan.
option(NAVENV_FUZZ "Build the libFuzzer targets tests/fuzz/fuzz_*.cpp (clang)" OFF)

find_package(box2d 2.4 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Boost 1.74 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 2.1 REQUIRED)
find_package(Threads REQUIRED)

# Project-wide warning and sanitizer flags, attached to every navenv target.
add_library(navenv_options INTERFACE)
add_library(navenv::options ALIAS navenv_options)
target_compile_options(navenv_options INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
  -Wno-sign-conversion $<$<BOOL:${NAVENV_WERROR}>:-Werror>)
if(NAVENV_SANITIZE)
  target_compile_options(navenv_options INTERFACE -fsanitize=${NAVENV_SANITIZE} -fno-omit-frame-pointer)
  target_link_options(navenv_options INTERFACE -fsanitize=${NAVENV_SANITIZE})
endif()
if(NAVENV_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "NAVENV_FUZZ needs clang (the fuzz preset uses clang++-14)")
  endif()
  target_compile_options(navenv_options INTERFACE -fsanitize=fuzzer-no-link,address
    -fno-omit-frame-pointer)
  target_link_options(navenv_options INTERFACE -fsanitize=address)
endif()

# Where the shared reference data lives (tests read ../shared/polamp through the importer).
set(NAVENV_SHARED_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared" CACHE PATH "The shared/ folder beside the repo")

# Dependency order: util <- env <- protocol <- agent.
add_subdirectory(util)
add_subdirectory(env)
option(NAVENV_BUILD_PROTOCOL "Build protocol/ (server, client)" ON)
option(NAVENV_BUILD_AGENT "Build agent/ (learner)" ON)
if(NAVENV_BUILD_PROTOCOL)
  add_subdirectory(protocol)
endif()
if(NAVENV_BUILD_AGENT)
  add_subdirectory(agent)
  add_subdirectory(train)
endif()
# The Python package (python/: bindings over env, protocol and agent). Built under ASan/UBSan
# too, for the tests that run python with the runtime preloaded (tests/python/CMakeLists.txt);
# not under TSan (it cannot follow CPython's own locks) nor for fuzzing.
option(NAVENV_BUILD_PYTHON "Build the Python package navenv into <build>/python" ON)
if(NAVENV_BUILD_PYTHON AND NAVENV_BUILD_PROTOCOL AND NAVENV_BUILD_AGENT
   AND (NOT NAVENV_SANITIZE OR NAVENV_SANITIZE STREQUAL "address,undefined") AND NOT NAVENV_FUZZ)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python the package is built for")
  add_subdirectory(python)
endif()

if(NAVENV_BUILD_TESTS)
  find_package(Catch2 2.13 REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
