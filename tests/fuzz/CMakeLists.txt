# libFuzzer targets (NAVENV_FUZZ=ON, preset fuzz): every tests/fuzz/fuzz_NAME.cpp becomes the
# executable fuzz_NAME, run by scripts/fuzz.sh on a copy of its seed corpus corpus/NAME/. Each
# links every navenv library this build has, so a target needs no CMake lines of its own.
file(GLOB fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
set(fuzz_libs navenv::util navenv::env)
foreach(lib navenv_protocol navenv_agent)
  if(TARGET ${lib})
    list(APPEND fuzz_libs ${lib})
  endif()
endforeach()
add_custom_target(navenv-fuzz)
foreach(src ${fuzz_sources})
  get_filename_component(target ${src} NAME_WE)
  add_executable(${target} ${src})
  target_link_libraries(${target} PRIVATE ${fuzz_libs} nlohmann_json::nlohmann_json
    navenv::options)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer,address)
  # Targets may reuse the tests' helpers (e.g. "protocol/toy_backend.hpp") and read repo files.
  target_include_directories(${target} PRIVATE ${NAVENV_TESTS_DIR})
  target_compile_definitions(${target} PRIVATE NAVENV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(navenv-fuzz ${target})
endforeach()
list(LENGTH fuzz_sources fuzz_count)
message(STATUS "navenv: ${fuzz_count} fuzz targets in tests/fuzz")
