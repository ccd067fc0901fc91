#include <catch2/catch.hpp>

#include <algorithm>
#include <stdexcept>
#include <utility>
#include <vector>

#include "navenv/protocol/layout.hpp"

using namespace navenv::protocol;

TEST_CASE("envs are split into contiguous groups, larger ones first", "[layout]") {
  const Layout l = compute_layout(10, 3, 49, 2, 100);
  REQUIRE(l.num_groups == 3);
  CHECK(l.groups[0].first == 0);
  CHECK(l.groups[0].count == 4);
  CHECK(l.groups[1].first == 4);
  CHECK(l.groups[1].count == 3);
  CHECK(l.groups[2].first == 7);
  CHECK(l.groups[2].count == 3);
}

TEST_CASE("every array is 64-byte aligned, inside the segment and disjoint", "[layout]") {
  const auto [envs, groups] =
      GENERATE(std::pair{1, 1}, std::pair{8, 2}, std::pair{33, 4}, std::pair{256, 64});
  const Layout l = compute_layout(envs, groups, 49, 2, 1234);
  std::vector<std::pair<std::uint64_t, std::uint64_t>> parts;  // [begin, end)
  parts.emplace_back(0, sizeof(Header));
  parts.emplace_back(l.groups_offset,
                     l.groups_offset + sizeof(GroupDesc) * static_cast<std::uint64_t>(groups));
  parts.emplace_back(l.requests_offset, l.requests_offset + sizeof(RequestRing));
  parts.emplace_back(l.completions_offset, l.completions_offset + sizeof(CompletionRing));
  parts.emplace_back(l.spec_offset, l.spec_offset + l.spec_bytes);
  int total = 0;
  for (int g = 0; g < groups; ++g) {
    const GroupDesc& d = l.groups[static_cast<std::size_t>(g)];
    CHECK(d.first == total);
    total += d.count;
    for (int f = 0; f < kNumFields; ++f) {
      CHECK(d.offset[f] % 64 == 0);
      const auto bytes = static_cast<std::uint64_t>(d.count) *
                         static_cast<std::uint64_t>(field_width(static_cast<Field>(f), 49, 2)) *
                         field_type_bytes(kFields[f].type);
      parts.emplace_back(d.offset[f], d.offset[f] + bytes);
    }
  }
  CHECK(total == envs);
  std::sort(parts.begin(), parts.end());
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) CHECK(parts[i].second <= parts[i + 1].first);
  CHECK(parts.back().second <= l.total_bytes);
  CHECK(l.requests_offset % 64 == 0);
  CHECK(l.completions_offset % 64 == 0);
}

TEST_CASE("bad shapes are refused", "[layout]") {
  CHECK_THROWS_AS(compute_layout(0, 1, 3, 2, 0), std::invalid_argument);
  CHECK_THROWS_AS(compute_layout(4, 5, 3, 2, 0), std::invalid_argument);
  CHECK_THROWS_AS(compute_layout(1000, kMaxGroups + 1, 3, 2, 0), std::invalid_argument);
  CHECK_THROWS_AS(compute_layout(4, 0, 3, 2, 0), std::invalid_argument);
  CHECK_THROWS_AS(compute_layout(4, 2, 0, 2, 0), std::invalid_argument);
}

TEST_CASE("the layout hash is pinned: a layout change must be deliberate", "[layout]") {
  // Changing any shared struct, the ring capacity or the field table changes this hash: bump
  // kProtocolVersion, then update this value, docs/protocol.md and
  // protocol/python/navenv_client.py.
  CHECK(layout_hash() == 0xB1E1D450E586F2F3ULL);
  CHECK(kProtocolVersion == 3);
}
