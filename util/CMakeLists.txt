# navenv::util - small helpers shared by the programs and tests (no navenv dependency).
add_library(navenv_util
  src/child_process.cpp
)
add_library(navenv::util ALIAS navenv_util)
target_include_directories(navenv_util PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(navenv_util PRIVATE navenv::options)
