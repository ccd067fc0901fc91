// Segment creation, attachment and refusal: version and layout mismatches, live and stale
// owners.
#include <catch2/catch.hpp>

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstddef>
#include <cstdio>
#include <cstring>

#include "harness.hpp"
#include "navenv/protocol/client.hpp"
#include "navenv/protocol/segment.hpp"
#include "navenv/protocol/wait.hpp"

using namespace navenv::protocol;
using Catch::Matchers::Contains;

namespace {

// A small server (2 envs, obs 3, actions 2) that logs nothing.
ServerOptions quiet_options(const std::string& name) {
  ServerOptions o;
  o.name = name;
  o.num_envs = 2;
  o.obs_dim = 3;
  o.action_dim = 2;
  o.log = [](const std::string&) {};
  return o;
}

ClientOptions quick() {
  ClientOptions o;
  o.connect_timeout = std::chrono::milliseconds(2000);
  o.request_timeout = std::chrono::milliseconds(5000);
  return o;
}

// Removes a test's segment however the test ends.
struct RemoveAtEnd {
  std::string name;
  ~RemoveAtEnd() { Segment::remove(name); }
};

// A segment that looks like a ready server with the given identity.
Segment forge(const std::string& name, int pid, std::uint32_t version, std::uint64_t hash) {
  auto seg = Segment::create(name, 4096 * 4);
  REQUIRE(seg);
  auto* h = new (seg->base()) Header();
  h->prefix.server_pid = pid;
  h->prefix.server_start_time = process_start_time(pid);
  h->prefix.version = version;
  h->prefix.magic = kMagic;
  h->prefix.layout_hash = hash;
  h->prefix.header_bytes = sizeof(Header);
  h->prefix.state.store(kReady);
  return std::move(*seg);
}

}  // namespace

TEST_CASE("server names are validated", "[segment]") {
  CHECK(shm_object_name("abc-1.x_y") == "navenv-abc-1.x_y");
  CHECK(shm_path("a") == "/dev/shm/navenv-a");
  CHECK_THROWS_WITH(shm_object_name(""), Contains("1 to 200 characters"));
  CHECK_THROWS_WITH(shm_object_name("a/b"), Contains("only letters"));
  CHECK_THROWS_WITH(shm_object_name(std::string(201, 'a')), Contains("1 to 200"));
}

TEST_CASE("create, open and remove a segment", "[segment]") {
  const std::string name = testing::unique_name("seg");
  RemoveAtEnd cleanup{name};
  {
    auto a = Segment::create(name, 8192);
    REQUIRE(a);
    CHECK(a->size() == 8192);
    CHECK_FALSE(Segment::create(name, 8192));  // exclusive
    auto b = Segment::open(name);
    REQUIRE(b);
    a->base()[100] = std::byte{42};
    CHECK(b->base()[100] == std::byte{42});  // the same memory
    CHECK(testing::shm_exists(name));
  }
  CHECK(Segment::remove(name));
  CHECK_FALSE(Segment::remove(name));
  CHECK_FALSE(Segment::open(name));
}

TEST_CASE("a version or layout mismatch is refused naming both", "[segment]") {
  const std::string name = testing::unique_name("version");
  RemoveAtEnd cleanup{name};
  const int me = static_cast<int>(::getpid());
  SECTION("protocol version") {
    Segment seg = forge(name, me, 99, layout_hash());
    CHECK_THROWS_WITH(
        Client(name, quick()),
        Contains("navenv server '" + name + "' (pid " + std::to_string(me) + ")") &&
            Contains("protocol version 99") &&
            Contains("this client speaks version " + std::to_string(kProtocolVersion)));
  }
  SECTION("layout") {
    Segment seg = forge(name, me, kProtocolVersion, 0x1234);
    CHECK_THROWS_WITH(Client(name, quick()), Contains("has layout 0x0000000000001234") &&
                                                 Contains("this client has layout 0x"));
  }
  SECTION("not a navenv segment") {
    Segment seg = forge(name, me, kProtocolVersion, layout_hash());
    seg.header().prefix.magic = 7;
    CHECK_THROWS_WITH(Client(name, quick()), Contains("not a navenv segment"));
  }
}

TEST_CASE("a second server on a live name is refused naming the live pid", "[segment]") {
  const std::string name = testing::unique_name("live");
  testing::ThreadServer first(name, 2, 1);
  const ServerOptions o = quiet_options(name);
  CHECK_THROWS_WITH(Server(o), Contains("navenv server '" + name + "' is already running (pid " +
                                        std::to_string(::getpid()) + ",") &&
                                   Contains("stop it or choose another --name"));
  CHECK(testing::shm_exists(name));  // the first server's segment is untouched
  Client c(name, quick());
  c.reset();
}

TEST_CASE("a stale segment of a dead server is reclaimed and said so", "[segment]") {
  const std::string name = testing::unique_name("stale");
  RemoveAtEnd cleanup{name};
  const int dead = testing::dead_pid();
  {
    Segment seg = forge(name, dead, kProtocolVersion, layout_hash());
    // A client waits for a restart until its timeout, then names the dead owner.
    ClientOptions o = quick();
    o.connect_timeout = std::chrono::milliseconds(200);
    CHECK_THROWS_WITH(Client(name, o),
                      Contains("navenv server '" + name + "' (pid " + std::to_string(dead) +
                               ") died (stale segment " + shm_path(name) + ")"));
  }
  testing::ThreadServer srv(name, 2, 1);
  CHECK(srv.logged("reclaimed stale segment " + shm_path(name) + " of dead server pid " +
                   std::to_string(dead)));
  Client c(name, quick());
  c.reset();
}

TEST_CASE("a stale segment of another protocol version is reclaimed too", "[segment]") {
  const std::string name = testing::unique_name("stale-version");
  RemoveAtEnd cleanup{name};
  const int dead = testing::dead_pid();
  { Segment seg = forge(name, dead, 99, 0x1); }
  testing::ThreadServer srv(name, 2, 1);
  CHECK(srv.logged("of dead server pid " + std::to_string(dead)));
}

TEST_CASE("a file under the name that is no navenv segment is refused and left alone",
          "[segment]") {
  const std::string name = testing::unique_name("foreign");
  RemoveAtEnd cleanup{name};
  const ServerOptions o = quiet_options(name);
  const int dead = testing::dead_pid();
  // Someone's bytes that read as a ready segment of a dead server, but for the magic.
  std::string bytes(4096, '\x5a');
  const std::uint32_t ready = kReady;
  std::memcpy(bytes.data(), &ready, sizeof ready);
  std::memcpy(bytes.data() + offsetof(StablePrefix, server_pid), &dead, sizeof dead);
  auto write = [&](const std::string& b) {
    FILE* f = std::fopen(shm_path(name).c_str(), "wb");
    REQUIRE(f);
    std::fwrite(b.data(), 1, b.size(), f);
    std::fclose(f);
  };
  auto contents = [&] {
    std::string b(8192, '\0');
    FILE* f = std::fopen(shm_path(name).c_str(), "rb");
    REQUIRE(f);
    b.resize(std::fread(b.data(), 1, b.size(), f));
    std::fclose(f);
    return b;
  };
  write(bytes);
  CHECK_THROWS_WITH(
      Server(o), Contains("cannot create navenv server '" + name + "': segment " + shm_path(name) +
                          " is not a navenv segment (bad magic); "
                          "left it alone"));
  CHECK(contents() == bytes);
  // A parent cleaning up after a dead server child does not take it either.
  CHECK_FALSE(Segment::remove_if_server(name, dead));
  CHECK(contents() == bytes);
  CHECK_THROWS_WITH(Client(name, quick()), Contains("is not a navenv segment (bad magic)"));
  // Too small to hold the prefix.
  write("tiny");
  CHECK_THROWS_WITH(Server(o), Contains("segment " + shm_path(name) +
                                        " is not a navenv segment (4 bytes, less than its 40-byte "
                                        "prefix); left it alone"));
  CHECK(contents() == "tiny");
}

TEST_CASE("a client that died while attaching does not block the slot", "[segment]") {
  const std::string name = testing::unique_name("half-attached");
  testing::ThreadServer srv(name, 2, 1);
  {
    auto seg = Segment::open(name);
    REQUIRE(seg);
    seg->header().client_pid.store(testing::dead_pid());  // took the slot, never announced itself
  }
  Client c(name, quick());  // waits until the server frees the slot
  c.reset();
  CHECK(srv.logged("died while attaching"));
}

TEST_CASE("segments are private to their user: mode 0600 whatever the umask", "[segment]") {
  const std::string name = testing::unique_name("mode");
  RemoveAtEnd cleanup{name};
  const mode_t old = ::umask(0);
  auto seg = Segment::create(name, 4096);
  ::umask(old);
  REQUIRE(seg);
  struct stat st {};
  REQUIRE(::stat(shm_path(name).c_str(), &st) == 0);
  CHECK((st.st_mode & 0777) == 0600);
}

TEST_CASE("another user's client gets permission denied naming the segment", "[segment]") {
  if (::getuid() != 0) {
    WARN("not root: cannot run a client as another user; skipped");
    return;
  }
  const std::string name = testing::unique_name("other-user");
  Server server(quiet_options(name));  // not serving: this process has no other thread to fork with
  int pipe_fd[2];
  REQUIRE(::pipe(pipe_fd) == 0);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(pipe_fd[0]);
    std::string what = "connected";
    if (::setgid(65534) != 0 || ::setuid(65534) != 0) {
      what = "setuid failed";
    } else {
      try {
        Client c(name, quick());
      } catch (const std::exception& e) {
        what = e.what();
      }
    }
    [[maybe_unused]] const ssize_t n = ::write(pipe_fd[1], what.data(), what.size());
    ::_exit(0);
  }
  ::close(pipe_fd[1]);
  std::string what;
  char buf[512];
  for (ssize_t n; (n = ::read(pipe_fd[0], buf, sizeof buf)) > 0;)
    what.append(buf, static_cast<std::size_t>(n));
  ::close(pipe_fd[0]);
  ::waitpid(pid, nullptr, 0);
  CHECK_THAT(what, Contains("cannot open shared memory " + shm_path(name) + ": permission denied"));
  CHECK_THAT(what, Contains("belongs to uid 0"));
}

TEST_CASE("a server removes only its own segment, not one that took its name", "[segment]") {
  const std::string name = testing::unique_name("not-mine");
  RemoveAtEnd cleanup{name};
  auto a = std::make_unique<testing::ThreadServer>(name, 2, 1);
  REQUIRE(Segment::remove(name));  // someone removed A's name...
  SECTION("another server took the name") {
    testing::ThreadServer b(name, 4, 2);  // ...and B started on it
    a.reset();                            // A stops
    REQUIRE(testing::shm_exists(name));
    Client c(name, quick());  // B serves on
    CHECK(c.num_envs() == 4);
    c.reset();
    c.close();
    b.shutdown();
    CHECK(b.logged("removed " + shm_path(name)));
    CHECK_FALSE(testing::shm_exists(name));
  }
  SECTION("an unrelated object took the name") {
    auto other = Segment::create(name, 100);
    REQUIRE(other);
    a->shutdown();
    CHECK(a->logged("left " + shm_path(name) + " alone"));
    CHECK(testing::shm_exists(name));
  }
}
