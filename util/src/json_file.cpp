#include "navenv/util/json_file.hpp"

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "navenv/util/atomic_file.hpp"

namespace navenv {
namespace {

std::string child(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}

}  // namespace

nlohmann::json read_json_file(const std::string& path, const std::string& what) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(path + ": cannot open" + (what.empty() ? "" : " " + what));
  std::stringstream ss;
  ss << f.rdbuf();
  try {
    return nlohmann::json::parse(ss.str());
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(path + ": invalid JSON: " + e.what());
  }
}

void write_json_atomic(const nlohmann::json& j, const std::string& path) {
  write_file_atomic(path, j.dump() + '\n');
}

void json_fail(const std::string& source, const std::string& path, const std::string& what) {
  throw std::runtime_error(source + ": " + path + ": " + what);
}

const nlohmann::json& require(const nlohmann::json& obj, const char* key, const std::string& source,
                              const std::string& path) {
  if (!obj.is_object()) json_fail(source, path, "expected an object");
  auto it = obj.find(key);
  if (it == obj.end()) json_fail(source, child(path, key), "missing key");
  return *it;
}

void check_keys(const nlohmann::json& obj, std::span<const std::string_view> allowed,
                const std::string& source, const std::string& path) {
  if (!obj.is_object())
    json_fail(source, path.empty() ? "(top level)" : path, "expected an object");
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    bool ok = false;
    for (std::string_view a : allowed) ok = ok || it.key() == a;
    if (!ok) json_fail(source, child(path, it.key()), "unknown key");
  }
}

void check_keys(const nlohmann::json& obj, std::initializer_list<std::string_view> allowed,
                const std::string& source, const std::string& path) {
  check_keys(obj, std::span<const std::string_view>(allowed.begin(), allowed.size()), source, path);
}

double as_number(const nlohmann::json& v, const std::string& source, const std::string& path) {
  if (!v.is_number())
    json_fail(source, path, "expected a number, got " + std::string(v.type_name()));
  const double d = v.get<double>();
  if (!std::isfinite(d)) json_fail(source, path, "expected a finite number");
  return d;
}

int as_int(const nlohmann::json& v, const std::string& source, const std::string& path) {
  if (!v.is_number_integer())
    json_fail(source, path, "expected an integer, got " + std::string(v.type_name()));
  const auto i = v.get<long long>();
  if (i < -2147483647LL || i > 2147483647LL) json_fail(source, path, "integer out of range");
  return static_cast<int>(i);
}

std::string as_string(const nlohmann::json& v, const std::string& source, const std::string& path) {
  if (!v.is_string())
    json_fail(source, path, "expected a string, got " + std::string(v.type_name()));
  return v.get<std::string>();
}

}  // namespace navenv
