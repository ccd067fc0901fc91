// The vector tanh of agent/src/elementwise.cpp against Eigen's own float tanh on all 2^32 bit
// patterns, on every path this CPU runs. The vector paths repeat the operations of Eigen 3.4's
// packet tanh (its constants, its order, no FMA); a new Eigen could change them, and this test
// then names the first patterns that differ. NaN results may differ in payload only.
#include <Eigen/Core>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <vector>

#include "../../agent/src/elementwise.hpp"

namespace ew = navenv::agent::elementwise;
using ew::Isa;

int main() {
  constexpr std::size_t kChunk = std::size_t{1} << 22;
  Eigen::ArrayXf in(static_cast<Eigen::Index>(kChunk)), ref(static_cast<Eigen::Index>(kChunk));
  std::vector<float> out(kChunk);
  struct Path {
    const char* name;
    Isa isa;
    long long differ = 0;
  };
  std::vector<Path> paths{{"generic", Isa::generic}};
  if (ew::supported(Isa::avx2)) paths.push_back({"avx2", Isa::avx2});
  if (ew::supported(Isa::avx512)) paths.push_back({"avx512", Isa::avx512});
  for (std::uint64_t start = 0; start < (std::uint64_t{1} << 32); start += kChunk) {
    for (std::size_t i = 0; i < kChunk; ++i)
      in[static_cast<Eigen::Index>(i)] =
          std::bit_cast<float>(static_cast<std::uint32_t>(start + i));
    ref = in.tanh();
    for (Path& p : paths) {
      std::memcpy(out.data(), in.data(), kChunk * sizeof(float));
      ew::tanh_inplace(p.isa, out.data(), kChunk);
      for (std::size_t i = 0; i < kChunk; ++i) {
        const float r = ref[static_cast<Eigen::Index>(i)];
        if (std::bit_cast<std::uint32_t>(r) == std::bit_cast<std::uint32_t>(out[i]) ||
            (std::isnan(r) && std::isnan(out[i])))
          continue;
        if (p.differ++ < 5)
          std::printf("%s: tanh of bit pattern %08llx is %a, Eigen's %a\n", p.name,
                      static_cast<unsigned long long>(start + i), out[i], r);
      }
    }
  }
  int bad = 0;
  for (const Path& p : paths) {
    std::printf("%s: %lld of 2^32 differ from Eigen's tanh\n", p.name, p.differ);
    bad += p.differ != 0;
  }
  return bad == 0 ? 0 : 1;
}
