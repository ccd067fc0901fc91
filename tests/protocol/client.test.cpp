// The client library against a server thread (toy env): what a fork()ed child's copy of a
// client may do (nothing to the parent's session), and the interrupt hook of its waits.
#include <catch2/catch.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>

#include "harness.hpp"
#include "navenv/protocol/client.hpp"

using namespace navenv::protocol;
using Catch::Matchers::Contains;

namespace {

using testing::quick;

// Bit per failed check of a forked child (Catch2 cannot run there).
int child_checks(std::unique_ptr<Client> c, const std::string& name) {
  int failed = 0;
  const std::string expected = "this client of navenv server '" + name + "' (pid " +
                               std::to_string(c->server_pid()) + ") was made by pid " +
                               std::to_string(::getppid()) + "; a forked child (pid " +
                               std::to_string(::getpid()) + ") cannot use it";
  auto refused = [&](auto&& call, int bit) {
    try {
      call();
      failed |= bit;
    } catch (const std::logic_error& e) {
      if (std::string(e.what()).find(expected) == std::string::npos) failed |= bit;
    }
  };
  refused([&] { c->step(); }, 1);
  refused([&] { c->reset(); }, 2);
  refused([&] { c->submit_step(0); }, 4);
  refused([&] { c->collect(); }, 8);
  refused([&] { c->try_collect(); }, 16);
  refused([&] { c->check_owner(); }, 32);
  c->close();  // silent, and ends nothing
  c.reset();   // the destructor: only unmaps
  return failed;
}

}  // namespace

TEST_CASE("a forked child cannot use its copy of a client, and leaves the session alone",
          "[client][fork]") {
  const std::string name = testing::unique_name("fork");
  testing::ThreadServer srv(name, 4, 2);
  auto c = std::make_unique<Client>(name, quick());
  c->reset();
  c->step();
  const int steps = srv.backend().steps_served;
  const pid_t child = ::fork();
  REQUIRE(child >= 0);
  if (child == 0) ::_exit(child_checks(std::move(c), name));
  int status = 0;
  REQUIRE(::waitpid(child, &status, 0) == child);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 0);
  // The parent's session goes on: nothing was stepped, closed or written by the child.
  CHECK(srv.backend().steps_served == steps);
  CHECK(c->pending() == 0);
  c->step();
  CHECK(srv.backend().steps_served == steps + 2);
  CHECK(srv.server().sessions() == 1);
  CHECK_FALSE(srv.logged("session 1 ended"));
  c->close();
}

TEST_CASE("the interrupt hook ends a connect and a collect; close then does not wait",
          "[client][interrupt]") {
  const std::string name = testing::unique_name("interrupt");
  ClientOptions o = quick();
  o.connect_timeout = std::chrono::hours(1);
  o.request_timeout = std::chrono::hours(1);
  int calls = 0;
  bool armed = true;  // off while the test sets up, on a loaded machine that may take slices
  o.interrupt = [&] {
    if (++calls % 3 == 0 && armed) throw std::runtime_error("interrupted");
  };
  // No server: the connect's retries call the hook.
  CHECK_THROWS_WITH(Client(name, o), "interrupted");
  CHECK(calls == 3);

  testing::ThreadServer srv(name, 2, 1);
  {
    armed = false;
    Client c(name, o);
    c.reset();
    c.step();
    // Nothing in flight: the server never answers, and only the hook ends the wait.
    armed = true;
    calls = 0;
    CHECK_THROWS_WITH(c.collect(), "interrupted");
    CHECK(calls == 3);
    c.close();  // sends the close request; no wait after an interrupted one
  }
  // The server ends that session when it reads the close request, so the next client attaches.
  for (int i = 0; i < 1000 && !srv.logged("session 1 ended"); ++i)  // up to 10 s
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  REQUIRE(srv.logged("session 1 ended"));
  Client next(name, quick());
  next.reset();
  CHECK(srv.server().sessions() == 2);
}
