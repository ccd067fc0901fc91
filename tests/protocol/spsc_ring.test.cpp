#include <catch2/catch.hpp>

#include <cstddef>
#include <memory>
#include <thread>

#include "navenv/protocol/layout.hpp"
#include "navenv/protocol/spsc_ring.hpp"

using navenv::protocol::ShmRing;

namespace {

struct Item {
  std::uint64_t value;
  std::uint32_t check;
  std::uint32_t pad;
};

// The layout the other side of the segment relies on (also static_asserted in the header).
using Ring8 = ShmRing<Item, 8>;
static_assert(offsetof(Ring8, write_idx) == 0);
static_assert(offsetof(Ring8, read_idx) == 64);
static_assert(offsetof(Ring8, slots) == 128);
static_assert(sizeof(Ring8) == 128 + 8 * sizeof(Item));
static_assert(std::is_standard_layout_v<Ring8>);

template <std::size_t N>
std::unique_ptr<ShmRing<Item, N>> make_ring() {
  auto r = std::make_unique<ShmRing<Item, N>>();
  r->reset();
  return r;
}

}  // namespace

TEST_CASE("ring starts empty and refuses pushes when full", "[ring]") {
  auto r = make_ring<4>();
  CHECK(r->front() == nullptr);
  CHECK_FALSE(r->readable());
  CHECK(r->writable());
  for (std::uint64_t i = 0; i < 4; ++i) CHECK(r->try_push({i, 0, 0}));
  CHECK(r->size() == 4);
  CHECK_FALSE(r->writable());
  CHECK_FALSE(r->try_push({99, 0, 0}));
  REQUIRE(r->front() != nullptr);
  CHECK(r->front()->value == 0);
  r->pop();
  CHECK(r->writable());
  CHECK(r->try_push({4, 0, 0}));
  for (std::uint64_t i = 1; i <= 4; ++i) {
    REQUIRE(r->front() != nullptr);
    CHECK(r->front()->value == i);
    r->pop();
  }
  CHECK(r->front() == nullptr);
}

TEST_CASE("ring keeps order across many wraparounds", "[ring]") {
  auto r = make_ring<8>();
  std::uint64_t next_in = 0, next_out = 0;
  // Uneven batch sizes so that the indices cross the slot boundary at every offset.
  for (int round = 0; round < 1000; ++round) {
    const int batch = 1 + round % 8;
    for (int i = 0; i < batch; ++i) REQUIRE(r->try_push({next_in++, 0, 0}));
    for (int i = 0; i < batch; ++i) {
      const Item* it = r->front();
      REQUIRE(it != nullptr);
      REQUIRE(it->value == next_out++);
      r->pop();
    }
  }
  CHECK(r->front() == nullptr);
  CHECK(r->write_idx.load() == next_in);
  CHECK(r->read_idx.load() == next_in);
}

TEST_CASE("reset empties a ring", "[ring]") {
  auto r = make_ring<4>();
  r->try_push({1, 0, 0});
  r->try_push({2, 0, 0});
  r->reset();
  CHECK(r->front() == nullptr);
  CHECK(r->size() == 0);
  CHECK(r->try_push({3, 0, 0}));
  CHECK(r->front()->value == 3);
}

TEST_CASE("ring hands over every item between two threads in order", "[ring][threads]") {
  auto r = make_ring<16>();
  constexpr std::uint64_t n = 200000;
  std::thread producer([&] {
    for (std::uint64_t i = 0; i < n; ++i) {
      const Item it{i, static_cast<std::uint32_t>(i * 2654435761u), 0};
      while (!r->try_push(it)) std::this_thread::yield();
    }
  });
  std::uint64_t expect = 0;
  bool ok = true;
  while (expect < n) {
    const Item* it = r->front();
    if (!it) {
      std::this_thread::yield();
      continue;
    }
    ok = ok && it->value == expect && it->check == static_cast<std::uint32_t>(expect * 2654435761u);
    r->pop();
    ++expect;
  }
  producer.join();
  CHECK(ok);
  CHECK(r->front() == nullptr);
}

TEST_CASE("protocol rings use the shared layout", "[ring][layout]") {
  using navenv::protocol::CompletionRing;
  using navenv::protocol::RequestRing;
  CHECK(RequestRing::capacity > static_cast<std::size_t>(navenv::protocol::kMaxGroups));
  CHECK(offsetof(RequestRing, slots) == 128);
  CHECK(offsetof(CompletionRing, slots) == 128);
  CHECK(sizeof(navenv::protocol::Request) == 24);  // protocol v2: + seed
  CHECK(sizeof(navenv::protocol::Completion) == 256);
}
