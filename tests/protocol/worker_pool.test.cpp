// The server's thread pool: every part runs once, each on its own thread; a worker's exception
// comes back to the caller after all parts end; one thread is a plain call.
#include <catch2/catch.hpp>

#include <atomic>
#include <mutex>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "navenv/protocol/worker_pool.hpp"

using navenv::protocol::WorkerPool;

TEST_CASE("run calls every part once, each on its own thread, part 0 on the caller's",
          "[worker_pool][threads]") {
  const int n = GENERATE(2, 3, 4);
  WorkerPool pool(n, -1);
  REQUIRE(pool.size() == n);
  for (int round = 0; round < 50; ++round) {
    std::vector<int> calls(static_cast<std::size_t>(n), 0);
    std::vector<std::thread::id> ids(static_cast<std::size_t>(n));
    pool.run([&](int i) {
      ++calls[static_cast<std::size_t>(i)];
      ids[static_cast<std::size_t>(i)] = std::this_thread::get_id();
    });
    CHECK(calls == std::vector<int>(static_cast<std::size_t>(n), 1));
    CHECK(ids[0] == std::this_thread::get_id());
    CHECK(std::set<std::thread::id>(ids.begin(), ids.end()).size() == static_cast<std::size_t>(n));
  }
}

TEST_CASE("a part's exception reaches the caller after every part has run",
          "[worker_pool][threads]") {
  WorkerPool pool(3, -1);
  std::atomic<int> ran{0};
  auto throwing = [&](int i) {
    ++ran;
    if (i == 2) throw std::runtime_error("part 2 failed");
  };
  // Rethrown as std::invalid_argument (a refused request) with the part's message.
  CHECK_THROWS_AS(pool.run(throwing), std::invalid_argument);
  CHECK(ran == 3);
  ran = 0;
  CHECK_THROWS_WITH(pool.run(throwing), "part 2 failed");
  // The first part by index wins, and the pool is usable afterwards with no error left over.
  CHECK_THROWS_WITH(pool.run([](int i) { throw std::runtime_error("part " + std::to_string(i)); }),
                    "part 0");
  int sum = 0;
  std::mutex m;
  pool.run([&](int i) {
    std::lock_guard<std::mutex> lock(m);
    sum += i;
  });
  CHECK(sum == 0 + 1 + 2);
}

TEST_CASE("one thread is a plain call: its exception passes through unchanged", "[worker_pool]") {
  WorkerPool pool(1, -1);
  REQUIRE(pool.size() == 1);
  std::thread::id where;
  pool.run([&](int i) {
    CHECK(i == 0);
    where = std::this_thread::get_id();
  });
  CHECK(where == std::this_thread::get_id());
  struct Custom {};
  CHECK_THROWS_AS(pool.run([](int) { throw Custom{}; }), Custom);
  CHECK_THROWS_AS(pool.run([](int) { throw std::runtime_error("x"); }), std::runtime_error);
}
