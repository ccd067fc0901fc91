#pragma once
// The reference POLAMP folders in ../shared/polamp (NAVENV_SHARED_DIR), read in place. A clone
// without them still passes: test cases that need them are tagged [ref]; tests/CMakeLists.txt
// registers them apart and marks them DISABLED when the folder is absent at configure time, and
// run by hand they return early with a warning.

#include <filesystem>
#include <string>

#include <catch2/catch.hpp>

namespace navenv::test {

inline const std::string kPolampRef = std::string(NAVENV_SHARED_DIR) + "/polamp";

// True when ../shared/polamp is there; otherwise warns that the test case is skipped.
inline bool have_polamp_ref() {
  std::error_code ec;
  if (std::filesystem::is_directory(kPolampRef, ec)) return true;
  WARN("SKIPPED: reference data " << kPolampRef << " not found (set NAVENV_SHARED_DIR)");
  return false;
}

}  // namespace navenv::test
