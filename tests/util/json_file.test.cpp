// Strict JSON files: errors name the file and the field path, one wording for unknown and
// missing keys; write_json_atomic writes dump() and a newline.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include <nlohmann/json.hpp>

#include "error_of.hpp"
#include "navenv/util/json_file.hpp"

namespace fs = std::filesystem;
using namespace navenv;
using nlohmann::json;

TEST_CASE("read_json_file and write_json_atomic") {
  const fs::path dir =
      fs::temp_directory_path() / ("navenv-test-json-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string p = (dir / "c.json").string();
  const json j = {{"b", {1, 2.5, "x"}}, {"a", nullptr}};
  write_json_atomic(j, p);
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  CHECK(ss.str() == j.dump() + "\n");
  CHECK(read_json_file(p) == j);

  const std::string missing = (dir / "none.json").string();
  CHECK(error_of([&] { read_json_file(missing); }) == missing + ": cannot open");
  CHECK(error_of([&] { read_json_file(missing, "dataset"); }) == missing + ": cannot open dataset");
  std::ofstream(p) << "{ not json";
  CHECK_THAT(error_of([&] { read_json_file(p); }), Catch::StartsWith(p + ": invalid JSON: "));
  fs::remove_all(dir);
}

TEST_CASE("unknown and missing keys name the file and the key path") {
  const json j = json::parse(R"({"maps": [{"obstacles": [], "speed": 1}], "name": "n"})");
  CHECK(error_of([&] { check_keys(j, {"maps"}, "f.json", ""); }) == "f.json: name: unknown key");
  CHECK_NOTHROW(check_keys(j, {"maps", "name"}, "f.json", ""));
  CHECK(error_of([&] { check_keys(j["maps"][0], {"obstacles"}, "f.json", "maps[0]"); }) ==
        "f.json: maps[0].speed: unknown key");
  static constexpr std::string_view kAllowed[] = {"maps"};
  CHECK(error_of([&] { check_keys(j, kAllowed, "f.json", ""); }) == "f.json: name: unknown key");
  CHECK(error_of([&] { check_keys(json::array(), {"a"}, "f.json", ""); }) ==
        "f.json: (top level): expected an object");

  CHECK(&require(j, "name", "f.json", "") == &j["name"]);
  CHECK(error_of([&] { require(j, "splits", "f.json", ""); }) == "f.json: splits: missing key");
  CHECK(error_of([&] { require(j["maps"][0], "bounds", "f.json", "maps[0]"); }) ==
        "f.json: maps[0].bounds: missing key");
  CHECK(error_of([&] { require(j["maps"], "x", "f.json", "maps"); }) ==
        "f.json: maps: expected an object");
}

TEST_CASE("typed values") {
  CHECK(as_number(json(2.5), "s", "p") == 2.5);
  CHECK(as_number(json(3), "s", "p") == 3.0);
  CHECK(error_of([] { as_number(json("2"), "s", "a.b"); }) ==
        "s: a.b: expected a number, got string");
  CHECK(as_int(json(-7), "s", "p") == -7);
  CHECK(error_of([] { as_int(json(1.5), "s", "p"); }) == "s: p: expected an integer, got number");
  CHECK(error_of([] { as_int(json(1LL << 40), "s", "p"); }) == "s: p: integer out of range");
  CHECK(as_string(json("x"), "s", "p") == "x");
  CHECK(error_of([] { as_string(json(1), "s", "p"); }) == "s: p: expected a string, got number");
  CHECK(error_of([] { json_fail("s", "p", "what"); }) == "s: p: what");
}

TEST_CASE("a key given twice in one object is refused, naming the file and the key path") {
  CHECK(error_of([] { parse_json_text(R"({"a": 1, "a": 2})", "f.json"); }) ==
        "f.json: a: duplicate key");
  CHECK(error_of([] {
          parse_json_text(R"({"maps": [{"x": 1}, {"o": [], "o": []}]})", "f.json");
        }) == "f.json: maps[1].o: duplicate key");
  CHECK(error_of([] {
          parse_json_text(R"({"s": {"t": [[1, 2], {"k": {"v": 1, "v": 1}}]}})", "f.json");
        }) == "f.json: s.t[1].k.v: duplicate key");
  // The same key in different objects is fine, and so are values that look like keys.
  const json j = parse_json_text(R"({"a": {"a": 1}, "b": [{"a": 1}, {"a": "a"}], "c": "a"})", "f");
  CHECK(j["b"][1]["a"] == "a");
  CHECK(parse_json_text("[1, [2, 3], {}]", "f") == json::parse("[1, [2, 3], {}]"));
  CHECK_THAT(error_of([] { parse_json_text("{\"a\": 1,", "f.json"); }),
             Catch::StartsWith("f.json: invalid JSON: "));
}

TEST_CASE("a directory given as a JSON file is named as one") {
  const fs::path dir =
      fs::temp_directory_path() / ("navenv-test-json-dir-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  CHECK(error_of([&] { read_json_file(dir.string(), "dataset"); }) ==
        dir.string() + ": is a directory, not a dataset");
  CHECK(error_of([&] { read_json_file(dir.string()); }) ==
        dir.string() + ": is a directory, not a file");
  const std::string p = (dir / "dup.json").string();
  std::ofstream(p) << R"({"name": "x", "name": "y"})";
  CHECK(error_of([&] { read_json_file(p); }) == p + ": name: duplicate key");
  fs::remove_all(dir);
}

TEST_CASE("nesting is refused past kMaxJsonDepth, naming the path of the first level too deep") {
  const auto nested = [](int depth, const std::string& open, const std::string& close) {
    std::string s;
    for (int i = 0; i < depth; ++i) s += open;
    s += "1";
    for (int i = 0; i < depth; ++i) s += close;
    return s;
  };
  CHECK(kMaxJsonDepth == 64);
  CHECK_NOTHROW(parse_json_text(nested(kMaxJsonDepth, "[", "]"), "f.json"));
  CHECK_NOTHROW(parse_json_text(nested(kMaxJsonDepth, "{\"a\": ", "}"), "f.json"));
  std::string arrays;
  for (int i = 0; i < kMaxJsonDepth; ++i) arrays += "[0]";
  CHECK(error_of([&] { parse_json_text(nested(kMaxJsonDepth + 1, "[", "]"), "f.json"); }) ==
        "f.json: " + arrays + ": nesting deeper than 64");
  // The path counts the elements before it: [7, [0, 1, {"k": {...}}]].
  std::string mixed = "[7, [0, 1, {\"k\": " + nested(kMaxJsonDepth - 2, "{\"a\": ", "}") + "}]]";
  std::string path = "[1][2].k";
  // Level 65 is the 62nd object of `nested`: its path has 3 + 61 components.
  for (int i = 0; i < kMaxJsonDepth - 3; ++i) path += ".a";
  CHECK(error_of([&] { parse_json_text(mixed, "f.json"); }) ==
        "f.json: " + path + ": nesting deeper than 64");
}

TEST_CASE("deep input is refused in time and memory linear in its size") {
  // 4 MB of '[' once took memory quadratic in the depth (a path string per open container):
  // terabytes. Now the parse stops at depth 65, after 65 bytes.
  for (const std::string open : {"[", "{\"k\":", "[{\"a\":[1,"}) {
    std::string text;
    while (text.size() < (std::size_t{4} << 20)) text += open;
    CHECK_THAT(error_of([&] { parse_json_text(text, "deep.json"); }),
               Catch::Contains(": nesting deeper than 64"));
  }
  // Wide is not deep: a million elements in one array parse.
  std::string wide = "[";
  for (int i = 0; i < 1000000; ++i) wide += i == 0 ? "[]" : ",[]";
  CHECK(parse_json_text(wide + "]", "wide.json").size() == 1000000);
}
