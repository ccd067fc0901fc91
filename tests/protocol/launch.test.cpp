// launch.hpp: navenv-server's command line, the binary lookup, and the wait for a child server.
#include <catch2/catch.hpp>

#include <stdexcept>
#include <string>
#include <vector>

#include "navenv/protocol/launch.hpp"

using namespace navenv::protocol;
using Catch::Matchers::Contains;
using Args = std::vector<std::string>;

TEST_CASE("server_args lists the set flags in a fixed order and leaves the rest out", "[launch]") {
  ServerFlags f;
  f.name = "x";
  f.dataset = "d.json";
  CHECK(server_args(f) == Args{"--name", "x", "--dataset", "d.json"});
  f.spin_us = 0;
  f.seed = 18446744073709551615ULL;
  f.split = "val";
  f.num_envs = 8;
  f.groups = 2;
  f.config = "c.json";
  f.cpu = -1;
  CHECK(server_args(f) == Args{"--name", "x", "--dataset", "d.json", "--split", "val", "--num-envs",
                               "8", "--groups", "2", "--seed", "18446744073709551615", "--config",
                               "c.json", "--cpu", "-1", "--spin-us", "0"});
}

TEST_CASE("server_args refuses a launch without a name or a dataset", "[launch]") {
  ServerFlags no_name;
  no_name.dataset = "d.json";
  CHECK_THROWS_WITH(server_args(no_name), Contains("--name"));
  ServerFlags no_dataset;
  no_dataset.name = "x";
  CHECK_THROWS_WITH(server_args(no_dataset), Contains("--dataset"));
}

TEST_CASE("server_binary names the flag of a missing binary", "[launch]") {
  CHECK_THROWS_WITH(server_binary("/nonexistent/navenv-server", "--server-bin"),
                    Contains("--server-bin /nonexistent/navenv-server: no such file"));
  CHECK(server_binary("/bin/sh") == "/bin/sh");
}

TEST_CASE("connect_when_ready retries until connect() succeeds", "[launch]") {
  navenv::ChildProcess child = navenv::ChildProcess::spawn("/bin/sleep", {"30"});
  int tries = 0;
  const int got = connect_when_ready(child, "log", 10.0, [&] {
    if (++tries < 3) throw std::runtime_error("not yet");
    return 42;
  });
  CHECK(got == 42);
  CHECK(tries == 3);
}

TEST_CASE("connect_when_ready reports a child that ended, naming its log", "[launch]") {
  navenv::ChildProcess child = navenv::ChildProcess::spawn("/bin/false", {});
  CHECK_THROWS_WITH(connect_when_ready(child, "/tmp/server.log", 10.0,
                                       []() -> int { throw std::runtime_error("no server"); }),
                    Contains("before accepting the client; see /tmp/server.log"));
}

TEST_CASE("connect_when_ready gives up after its time with connect()'s error", "[launch]") {
  navenv::ChildProcess child = navenv::ChildProcess::spawn("/bin/sleep", {"30"});
  CHECK_THROWS_WITH(connect_when_ready(child, "log", 0.05,
                                       []() -> int { throw std::runtime_error("no segment"); }),
                    Contains("did not accept the client within 0.05 s: no segment"));
}
