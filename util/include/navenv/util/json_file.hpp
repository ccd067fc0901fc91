#pragma once
/// @file json_file.hpp
/// Strict JSON at the edge: reading and atomically writing JSON files, and the helpers that
/// parse fields with errors of one form, "<source>: <field path>: <what>", e.g.
/// "c.json: reward.w_gaol: unknown key" or "d.json: splits.train[2].goal.theta: missing key".

#include <initializer_list>
#include <span>
#include <string>
#include <string_view>

#include <nlohmann/json_fwd.hpp>

namespace navenv {

/// The deepest nesting of arrays and objects accepted: 64 (the shipped files nest at most 5).
inline constexpr int kMaxJsonDepth = 64;

/// Parses JSON text in time and memory linear in its size. Throws std::runtime_error
/// "<source>: invalid JSON: ...", for a key that appears twice in one object "<source>: <field
/// path>: duplicate key", and for an array or object nested deeper than kMaxJsonDepth
/// "<source>: <field path>: nesting deeper than 64" (the path of the first one too deep).
nlohmann::json parse_json_text(const std::string& text, const std::string& source);
/// Reads a JSON file with read_input_file (navenv/util/input_file.hpp: a regular file of at most
/// kMaxInputFileBytes; an empty path is refused) and parses it with parse_json_text; throws
/// either's errors. `what` says what the file was meant to be ("dataset").
nlohmann::json read_json_file(const std::string& path, const std::string& what = "");
/// Writes j.dump() and a newline with write_file_atomic (navenv/util/atomic_file.hpp).
void write_json_atomic(const nlohmann::json& j, const std::string& path);

/// Throws std::runtime_error "<source>: <path>: <what>".
[[noreturn]] void json_fail(const std::string& source, const std::string& path,
                            const std::string& what);
/// obj[key]; "missing key" when absent, "expected an object" when `obj` is not one. `path` is
/// the field path of `obj` ("" at the top level).
const nlohmann::json& require(const nlohmann::json& obj, const char* key, const std::string& source,
                              const std::string& path);
/// Refuses keys outside `allowed` ("unknown key"): a typo must not silently fall back to a
/// default. Also throws when `obj` is not an object.
void check_keys(const nlohmann::json& obj, std::span<const std::string_view> allowed,
                const std::string& source, const std::string& path);
void check_keys(const nlohmann::json& obj, std::initializer_list<std::string_view> allowed,
                const std::string& source, const std::string& path);

/// A finite number; `path` is the value's own field path.
double as_number(const nlohmann::json& v, const std::string& source, const std::string& path);
/// An integer that fits an int.
int as_int(const nlohmann::json& v, const std::string& source, const std::string& path);
std::string as_string(const nlohmann::json& v, const std::string& source, const std::string& path);

}  // namespace navenv
