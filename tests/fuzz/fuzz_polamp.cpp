// libFuzzer target: the POLAMP importer on a folder written from the input. The bytes are split
// at the first two NUL bytes into obstacle_map0.txt, train_map0.txt and (when present)
// val_map0.txt. Bad input must end in std::runtime_error naming the file; an import that
// succeeds must hold only tasks that dataset validation accepts.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "navenv/env/dataset.hpp"
#include "navenv/env/polamp_import.hpp"

namespace fs = std::filesystem;

namespace {

const fs::path& folder() {
  static const fs::path dir = [] {
    fs::path d = fs::temp_directory_path() / ("navenv-fuzz-polamp-" + std::to_string(::getpid()));
    fs::create_directories(d);
    return d;
  }();
  return dir;
}

void put(const char* name, const std::string* text) {
  const fs::path p = folder() / name;
  if (!text) {
    std::error_code ec;
    fs::remove(p, ec);
    return;
  }
  std::ofstream(p, std::ios::binary | std::ios::trunc) << *text;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string in(reinterpret_cast<const char*>(data), size);
  const std::size_t a = in.find('\0');
  const std::size_t b = a == std::string::npos ? a : in.find('\0', a + 1);
  const std::string obstacles = in.substr(0, a);
  const std::string train = a == std::string::npos ? "" : in.substr(a + 1, b - a - 1);
  const std::string val = b == std::string::npos ? "" : in.substr(b + 1);
  put("obstacle_map0.txt", &obstacles);
  put("train_map0.txt", &train);
  put("val_map0.txt", b == std::string::npos ? nullptr : &val);
  try {
    const navenv::PolampImport imp = navenv::import_polamp(folder().string(), "fuzz");
    if (imp.dataset.train.empty()) __builtin_trap();  // validation should have refused it
    (void)navenv::dataset_hash(imp.dataset);
  } catch (const std::runtime_error&) {
    // Refused with a message naming the file: the expected outcome for bad input.
  }
  return 0;
}
