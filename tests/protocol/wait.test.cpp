// Doorbells and liveness: the futex sleep path hands over every message, on_slice can give up,
// and a dead or reused pid is told from a live one.
#include <catch2/catch.hpp>

#include <memory>
#include <thread>

#include "harness.hpp"
#include "navenv/protocol/layout.hpp"
#include "navenv/protocol/wait.hpp"

using namespace navenv::protocol;

namespace {

struct Channel {
  ShmRing<Request, 8> ring;
  Doorbell bell;
};

}  // namespace

TEST_CASE("ping-pong through two rings with sleeping waiters loses no wakeup", "[wait][threads]") {
  // spin 0: every wait goes through the sleepers count and the futex.
  const auto spin = GENERATE(std::chrono::nanoseconds(0), std::chrono::nanoseconds(20000));
  auto ab = std::make_unique<Channel>();
  auto ba = std::make_unique<Channel>();
  ab->ring.reset();
  ba->ring.reset();
  constexpr int n = 2000;
  auto forever = [] { return true; };
  std::thread echo([&] {
    for (int i = 0; i < n; ++i) {
      wait_on(
          ab->bell, [&] { return ab->ring.readable(); }, forever, spin);
      Request r = *ab->ring.front();
      ab->ring.pop();
      r.seq += 1;
      while (!ba->ring.try_push(r)) cpu_relax();
      ring_bell(ba->bell);
    }
  });
  bool in_order = true;
  for (int i = 0; i < n; ++i) {
    while (!ab->ring.try_push({1, i, static_cast<std::uint64_t>(2 * i), 0})) cpu_relax();
    ring_bell(ab->bell);
    wait_on(
        ba->bell, [&] { return ba->ring.readable(); }, forever, spin);
    const Request r = *ba->ring.front();
    ba->ring.pop();
    in_order = in_order && r.group == i && r.seq == static_cast<std::uint64_t>(2 * i + 1);
  }
  echo.join();
  CHECK(in_order);
  CHECK(ab->bell.sleepers.load() == 0);
  CHECK(ba->bell.sleepers.load() == 0);
}

TEST_CASE("a wait gives up when on_slice says so", "[wait]") {
  Doorbell bell{};
  int slices = 0;
  const bool got = wait_on(
      bell, [] { return false; }, [&] { return ++slices < 3; }, std::chrono::nanoseconds(1000));
  CHECK_FALSE(got);
  CHECK(slices == 3);
  CHECK(bell.sleepers.load() == 0);
}

TEST_CASE("ring_bell_always wakes a sleeper at once", "[wait][threads]") {
  auto bell = std::make_unique<Doorbell>();
  std::atomic<bool> flag{false};
  std::thread t([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    flag.store(true, std::memory_order_release);
    ring_bell_always(*bell);
  });
  const bool got = wait_on(
      *bell, [&] { return flag.load(std::memory_order_acquire); }, [] { return true; },
      std::chrono::nanoseconds(0));
  t.join();
  CHECK(got);
}

TEST_CASE("process liveness uses the start time against pid reuse", "[wait]") {
  const int me = static_cast<int>(::getpid());
  const std::uint64_t start = process_start_time(me);
  CHECK(start > 0);
  CHECK(process_alive(me, start));
  CHECK(process_alive(me, 0));
  CHECK_FALSE(process_alive(me, start + 1));  // same pid, another start time: a reused pid
  CHECK_FALSE(process_alive(testing::dead_pid(), 0));
  CHECK_FALSE(process_alive(0, 0));
  CHECK(process_start_time(testing::dead_pid()) == 0);
}

TEST_CASE("a killed child that is not yet reaped counts as dead", "[wait]") {
  navenv::ChildProcess child = navenv::ChildProcess::spawn("/bin/sleep", {"100"});
  const pid_t pid = child.pid();
  const std::uint64_t start = process_start_time(pid);
  CHECK(process_alive(pid, start));
  child.signal(SIGKILL);
  // A zombie until waitpid: kill(pid, 0) still succeeds, /proc says 'Z'.
  bool dead = false;
  for (int i = 0; i < 400 && !dead; ++i) {
    dead = !process_alive(pid, start);
    if (!dead) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  CHECK(dead);
  CHECK(::kill(pid, 0) == 0);
  CHECK(child.wait().signal() == SIGKILL);
}
