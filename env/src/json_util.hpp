#pragma once
// Small helpers for strict JSON reading at the edge: errors name the source and the field path.

#include <cmath>
#include <initializer_list>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

namespace navenv::detail {

[[noreturn]] inline void json_fail(const std::string& source, const std::string& path,
                                   const std::string& what) {
  throw std::runtime_error(source + ": " + path + ": " + what);
}

inline const nlohmann::json& require(const nlohmann::json& obj, const char* key,
                                     const std::string& source, const std::string& path) {
  if (!obj.is_object()) json_fail(source, path, "expected an object");
  auto it = obj.find(key);
  if (it == obj.end()) json_fail(source, path.empty() ? key : path + "." + key, "missing field");
  return *it;
}

inline double as_number(const nlohmann::json& v, const std::string& source,
                        const std::string& path) {
  if (!v.is_number()) json_fail(source, path, "expected a number, got " + std::string(v.type_name()));
  const double d = v.get<double>();
  if (!std::isfinite(d)) json_fail(source, path, "expected a finite number");
  return d;
}

inline int as_int(const nlohmann::json& v, const std::string& source, const std::string& path) {
  if (!v.is_number_integer())
    json_fail(source, path, "expected an integer, got " + std::string(v.type_name()));
  const auto i = v.get<long long>();
  if (i < -2147483647LL || i > 2147483647LL) json_fail(source, path, "integer out of range");
  return static_cast<int>(i);
}

inline std::string as_string(const nlohmann::json& v, const std::string& source,
                             const std::string& path) {
  if (!v.is_string()) json_fail(source, path, "expected a string, got " + std::string(v.type_name()));
  return v.get<std::string>();
}

// Refuses keys outside `allowed`: a typo in a config must not silently fall back to a default.
inline void check_keys(const nlohmann::json& obj, std::initializer_list<const char*> allowed,
                       const std::string& source, const std::string& path) {
  if (!obj.is_object()) json_fail(source, path.empty() ? "(top level)" : path, "expected an object");
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    bool ok = false;
    for (const char* a : allowed) ok = ok || it.key() == a;
    if (!ok) json_fail(source, path.empty() ? it.key() : path + "." + it.key(), "unknown field");
  }
}

}  // namespace navenv::detail
