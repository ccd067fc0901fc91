#include "navenv/util/json_file.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <nlohmann/json.hpp>

#include "navenv/util/atomic_file.hpp"

namespace navenv {
namespace {

std::string child(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}

}  // namespace

nlohmann::json parse_json_text(const std::string& text, const std::string& source) {
  // nlohmann keeps the last of repeated keys; a file saying two things is refused instead. The
  // callback sees the parse as events, so a stack of open containers gives the key's path.
  struct Frame {
    bool object = false;
    std::string path;
    std::set<std::string> keys;
    std::string key;      // object: the key being read
    std::size_t idx = 0;  // array: the element being read
  };
  struct Duplicate {
    std::string path;
  };
  std::vector<Frame> open;
  const auto child_path = [&]() -> std::string {
    if (open.empty()) return "";
    const Frame& f = open.back();
    if (f.object) return child(f.path, f.key);
    return f.path + "[" + std::to_string(f.idx) + "]";
  };
  const auto element_done = [&] {
    if (!open.empty() && !open.back().object) ++open.back().idx;
  };
  const nlohmann::json::parser_callback_t cb = [&](int, nlohmann::json::parse_event_t ev,
                                                   nlohmann::json& parsed) {
    using E = nlohmann::json::parse_event_t;
    switch (ev) {
      case E::object_start:
      case E::array_start: {
        Frame f;
        f.object = ev == E::object_start;
        f.path = child_path();
        open.push_back(std::move(f));
        break;
      }
      case E::key: {
        Frame& f = open.back();
        f.key = parsed.get<std::string>();
        if (!f.keys.insert(f.key).second) throw Duplicate{child(f.path, f.key)};
        break;
      }
      case E::value: element_done(); break;
      case E::object_end:
      case E::array_end:
        if (!open.empty()) open.pop_back();
        element_done();
        break;
    }
    return true;
  };
  try {
    return nlohmann::json::parse(text, cb);
  } catch (const Duplicate& d) {
    json_fail(source, d.path, "duplicate key");
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(source + ": invalid JSON: " + e.what());
  }
}

nlohmann::json read_json_file(const std::string& path, const std::string& what) {
  const std::string kind = what.empty() ? "file" : what;
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw std::runtime_error(path + ": is a directory, not a " + kind);
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(path + ": cannot open" + (what.empty() ? "" : " " + what));
  std::stringstream ss;
  try {
    ss << f.rdbuf();
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": cannot read " + kind + ": " + e.what());
  }
  if (f.bad()) throw std::runtime_error(path + ": cannot read " + kind);
  return parse_json_text(ss.str(), path);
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
