#include "navenv/util/json_file.hpp"

#include <cmath>
#include <set>
#include <stdexcept>
#include <vector>

#include <nlohmann/json.hpp>

#include "navenv/util/atomic_file.hpp"
#include "navenv/util/input_file.hpp"

namespace navenv {
namespace {

std::string child(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}

}  // namespace

nlohmann::json parse_json_text(const std::string& text, const std::string& source) {
  // nlohmann keeps the last of repeated keys; a file saying two things is refused instead. The
  // callback sees the parse as events, so a stack of open containers gives the key's path. A
  // frame holds only its own key or index: the path is put together when an error names it, so
  // memory stays linear in the input, and the depth check runs before nlohmann opens the
  // container, so nothing deeper than kMaxJsonDepth is ever built.
  struct Frame {
    bool object = false;
    std::set<std::string> keys;
    std::string key;      // object: the key being read
    std::size_t idx = 0;  // array: the element being read
  };
  struct Refused {
    std::string path, what;
  };
  std::vector<Frame> open;
  const auto path_here = [&] {
    std::string p;
    for (const Frame& f : open)
      p = f.object ? child(p, f.key) : p + "[" + std::to_string(f.idx) + "]";
    return p;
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
        if (open.size() == static_cast<std::size_t>(kMaxJsonDepth)) {
          const std::string p = path_here();
          throw Refused{p.empty() ? "(top level)" : p,
                        "nesting deeper than " + std::to_string(kMaxJsonDepth)};
        }
        Frame f;
        f.object = ev == E::object_start;
        open.push_back(std::move(f));
        break;
      }
      case E::key: {
        Frame& f = open.back();
        f.key = parsed.get<std::string>();
        if (!f.keys.insert(f.key).second) throw Refused{path_here(), "duplicate key"};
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
  } catch (const Refused& r) {
    json_fail(source, r.path, r.what);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(source + ": invalid JSON: " + e.what());
  }
}

nlohmann::json read_json_file(const std::string& path, const std::string& what) {
  return parse_json_text(read_input_file(path, what), path);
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
