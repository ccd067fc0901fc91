// pin_this_thread: pins the calling thread only, and names the CPU it cannot pin to.
#include <catch2/catch.hpp>

#include <thread>

#include "navenv/util/affinity.hpp"

namespace {

cpu_set_t affinity() {
  cpu_set_t set;
  CPU_ZERO(&set);
  REQUIRE(sched_getaffinity(0, sizeof set, &set) == 0);
  return set;
}

}  // namespace

TEST_CASE("pin_this_thread pins the calling thread, not the others") {
  const cpu_set_t before = affinity();
  int cpu = 0;
  while (!CPU_ISSET(cpu, &before)) ++cpu;  // the first CPU this process may use
  cpu_set_t pinned;
  CPU_ZERO(&pinned);
  int rc = -1;
  std::thread other([&] {  // Catch2 assertions are not thread-safe: record, check on this thread
    navenv::pin_this_thread(cpu);
    rc = sched_getaffinity(0, sizeof pinned, &pinned);
  });
  other.join();
  REQUIRE(rc == 0);
  CHECK(CPU_COUNT(&pinned) == 1);
  CHECK(CPU_ISSET(cpu, &pinned));
  const cpu_set_t after = affinity();
  CHECK(CPU_EQUAL(&before, &after));
}

TEST_CASE("pin_this_thread with a negative CPU leaves the thread free") {
  const cpu_set_t before = affinity();
  navenv::pin_this_thread(-1);
  const cpu_set_t after = affinity();
  CHECK(CPU_EQUAL(&before, &after));
}

TEST_CASE("pin_this_thread names a CPU that does not exist") {
  CHECK_THROWS_WITH(navenv::pin_this_thread(CPU_SETSIZE - 1),
                    Catch::Contains("--cpu 1023") && Catch::Contains("Invalid argument"));
}
