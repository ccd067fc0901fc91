#pragma once
// Test helper: the message of the std::runtime_error a call throws, or "(no error)".

#include <functional>
#include <stdexcept>
#include <string>

inline std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "(no error)";
}
