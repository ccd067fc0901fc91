// Tests of agent/src/elementwise.cpp: every vector path this CPU runs gives the generic path's
// (the Eigen code's) bits on every pass, shape, alignment and special value, and the passes
// follow the matrix kernel's instruction set. (A one-off program checked the vector tanh on all
// 2^32 floats; here every 97th bit pattern is.)
#include <catch2/catch.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "../../agent/src/elementwise.hpp"
#include "../../agent/src/gemm.hpp"
#include "navenv/agent/mlp.hpp"
#include "navenv/util/rng.hpp"

namespace ew = navenv::agent::elementwise;
namespace gemm = navenv::agent::gemm;
using ew::Isa;

namespace {
struct KernelGuard {
  ~KernelGuard() { gemm::select_kernel("auto"); }
};

const char* name_of(Isa isa) {
  return isa == Isa::avx512 ? "avx512" : isa == Isa::avx2 ? "avx2" : "generic";
}

std::vector<Isa> vector_isas() {
  std::vector<Isa> v;
  for (Isa isa : {Isa::avx2, Isa::avx512})
    if (ew::supported(isa)) v.push_back(isa);
  if (v.empty()) WARN("this CPU has no AVX2: only the generic path runs");
  return v;
}

// Same bits, or both NaN (the NaN payloads are not pinned: the compiler may swap an add's
// operands).
bool same(float a, float b) {
  return std::bit_cast<std::uint32_t>(a) == std::bit_cast<std::uint32_t>(b) ||
         (std::isnan(a) && std::isnan(b));
}
int count_differ(const std::vector<float>& a, const std::vector<float>& b) {
  REQUIRE(a.size() == b.size());
  int n = 0;
  for (std::size_t i = 0; i < a.size(); ++i) n += !same(a[i], b[i]);
  return n;
}

// Values tanh and the other passes treat apart: zeros, denormals, the tiny-input threshold, the
// clamp, infinities and NaNs (quiet, signalling, negative, with payloads).
std::vector<float> special_values() {
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<float> base{0.0f,
                          std::numeric_limits<float>::denorm_min(),
                          1e-40f,
                          std::numeric_limits<float>::min(),
                          1e-20f,
                          0.0004f,
                          std::nextafter(0.0004f, 0.0f),
                          std::nextafter(0.0004f, 1.0f),
                          0.5f,
                          1.0f,
                          7.90531110763549805f,
                          std::nextafter(7.90531110763549805f, 0.0f),
                          std::nextafter(7.90531110763549805f, inf),
                          7.99881172180175781f,
                          9.0f,
                          88.0f,
                          1e30f,
                          std::numeric_limits<float>::max(),
                          inf,
                          std::numeric_limits<float>::quiet_NaN(),
                          std::numeric_limits<float>::signaling_NaN(),
                          std::bit_cast<float>(0x7fc12345u),
                          std::bit_cast<float>(0x7f800001u)};
  std::vector<float> v;
  for (float x : base) {
    v.push_back(x);
    v.push_back(-x);
  }
  return v;
}

// Normals of assorted scales with the special values sprinkled in.
std::vector<float> random_values(navenv::Rng& rng, std::size_t n, bool specials) {
  static const std::vector<float> sp = special_values();
  std::vector<float> v(n);
  for (float& x : v) {
    const double u = rng.uniform();
    if (specials && u < 0.05)
      x = sp[static_cast<std::size_t>(rng.uniform() * static_cast<double>(sp.size())) % sp.size()];
    else
      x = static_cast<float>(rng.normal() * (u < 0.5 ? 1.0 : 4.0));
  }
  return v;
}
}  // namespace

TEST_CASE("the vector tanh gives Eigen's bits on every 97th float and the special values",
          "[elementwise]") {
  const std::vector<float> sp = special_values();
  for (Isa isa : vector_isas()) {
    constexpr std::size_t kChunk = 1 << 20;
    std::vector<float> a(kChunk), b(kChunk);
    long long wrong = 0, checked = 0;
    for (std::uint64_t start = 0; start < (1ull << 32); start += 97ull * kChunk) {
      std::size_t n = 0;
      for (std::uint64_t u = start; u < (1ull << 32) && n < kChunk; u += 97, ++n)
        a[n] = std::bit_cast<float>(static_cast<std::uint32_t>(u));
      std::copy(a.begin(), a.begin() + static_cast<std::ptrdiff_t>(n), b.begin());
      ew::tanh_inplace(Isa::generic, a.data(), n);
      ew::tanh_inplace(isa, b.data(), n);
      for (std::size_t i = 0; i < n; ++i) wrong += !same(a[i], b[i]);
      checked += static_cast<long long>(n);
    }
    std::vector<float> x = sp, y = sp;
    ew::tanh_inplace(Isa::generic, x.data(), x.size());
    ew::tanh_inplace(isa, y.data(), y.size());
    INFO(name_of(isa) << ": " << checked << " bit patterns");
    CHECK(checked > 44000000);
    CHECK(wrong == 0);
    CHECK(count_differ(x, y) == 0);
  }
}

TEST_CASE("bias + tanh gives the generic bits on every vector path and shape", "[elementwise]") {
  navenv::Rng rng(17);
  for (Isa isa : vector_isas())
    for (int rows : {1, 2, 3, 7, 8, 16, 64, 65})
      for (int cols : {1, 3, 256})
        for (bool apply_tanh : {false, true}) {
          const std::size_t n = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
          // One float past the block on each side: the passes must leave it alone.
          std::vector<float> z = random_values(rng, n + 2, true);
          const std::vector<float> bias = random_values(rng, static_cast<std::size_t>(rows), true);
          std::vector<float> want = z;
          ew::bias_tanh(Isa::generic, want.data() + 1, rows, cols, bias.data(), apply_tanh);
          ew::bias_tanh(isa, z.data() + 1, rows, cols, bias.data(), apply_tanh);
          INFO(name_of(isa) << " rows " << rows << " cols " << cols << " tanh " << apply_tanh);
          CHECK(count_differ(z, want) == 0);
        }
}

TEST_CASE("the generic bias + tanh is the per-column Eigen code it replaced", "[elementwise]") {
  // The forward's old code: each column through an aligned scratch column padded to 16.
  navenv::Rng rng(23);
  for (int rows : {1, 7, 64, 65}) {
    const int cols = 33;
    std::vector<float> z = random_values(rng, static_cast<std::size_t>(rows * cols), true);
    const std::vector<float> bias = random_values(rng, static_cast<std::size_t>(rows), true);
    std::vector<float> want = z;
    Eigen::VectorXf col = Eigen::VectorXf::Zero((rows + 15) / 16 * 16);
    const Eigen::Map<const Eigen::VectorXf> b(bias.data(), rows);
    for (int j = 0; j < cols; ++j) {
      Eigen::Map<Eigen::VectorXf> zj(want.data() + j * rows, rows);
      col.head(rows) = zj + b;
      col = col.array().tanh().matrix();
      zj = col.head(rows);
    }
    ew::bias_tanh(Isa::generic, z.data(), rows, cols, bias.data(), true);
    INFO("rows " << rows);
    CHECK(count_differ(z, want) == 0);
  }
}

TEST_CASE("the tanh derivative gives the generic bits on every vector path", "[elementwise]") {
  navenv::Rng rng(29);
  for (Isa isa : vector_isas())
    for (std::size_t n : {1, 2, 7, 8, 15, 16, 17, 64, 65, 1000}) {
      std::vector<float> dz = random_values(rng, n + 1, true);
      std::vector<float> h = random_values(rng, n + 1, true);
      for (std::size_t i = 0; i < n; i += 3) h[i] = std::tanh(h[i]);
      std::vector<float> want = dz;
      ew::tanh_backward(Isa::generic, want.data(), h.data(), n);
      ew::tanh_backward(isa, dz.data(), h.data(), n);
      INFO(name_of(isa) << " n " << n);
      CHECK(count_differ(dz, want) == 0);
    }
}

// The order Eigen sums `gb += dz.rowwise().sum()` in, row by row (PartialReduxEvaluator.h,
// AssignEvaluator.h): rows before gb's first 16-byte boundary and after the last whole packet of
// 4 one column at a time, the rest (c0) + ((c1 + c2) + (c3 + c4)) + ... then the leftovers.
float eigen_row_sum(const float* dz, int rows, int cols, int r, bool packet) {
  auto at = [&](int c) { return dz[static_cast<std::size_t>(c) * rows + r]; };
  float s = at(0);
  int i = 1;
  if (packet)
    for (const int size4 = (cols - 1) & ~3; i < size4; i += 4)
      s = s + ((at(i) + at(i + 1)) + (at(i + 2) + at(i + 3)));
  for (; i < cols; ++i) s = s + at(i);
  return s;
}

TEST_CASE("the bias gradient sums in Eigen's order on every vector path, shape and alignment",
          "[elementwise]") {
  navenv::Rng rng(31);
  std::vector<Isa> isas = vector_isas();
  isas.insert(isas.begin(), Isa::generic);
  int tree_differs = 0;  // rows where the packet order's bits are not the plain sum's
  for (Isa isa : isas)
    for (int rows : {1, 2, 3, 4, 5, 7, 8, 9, 12, 16, 17, 20, 64, 65, 67})
      for (int cols : {1, 2, 3, 4, 5, 6, 7, 8, 9, 13, 256})
        for (int offset = 0; offset < 4; ++offset) {  // gb's address mod 16 bytes picks the order
          const std::size_t n = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
          // Mixed scales, so a different summation order shows in the bits.
          std::vector<float> dz = random_values(rng, n, false);
          for (std::size_t i = 0; i < n; i += 5) dz[i] *= 1e3f;
          std::vector<float> store(static_cast<std::size_t>(rows) + 8);  // 16-byte aligned
          for (float& g : store) g = static_cast<float>(rng.normal());
          const std::vector<float> before = store;
          ew::add_row_sums(isa, store.data() + offset, dz.data(), rows, cols);
          const int first = std::min(rows, (4 - offset) % 4);
          const int last = first + (rows - first) / 4 * 4;
          std::vector<float> want = before;
          for (int r = 0; r < rows; ++r) {
            const bool packet = r >= first && r < last;
            float& w = want[static_cast<std::size_t>(offset + r)];
            const float g = w;
            w = g + eigen_row_sum(dz.data(), rows, cols, r, packet);
            if (packet)
              tree_differs += !same(w, g + eigen_row_sum(dz.data(), rows, cols, r, false));
          }
          INFO(name_of(isa) << " rows " << rows << " cols " << cols << " offset " << offset);
          CHECK(reinterpret_cast<std::uintptr_t>(store.data()) % 16 == 0);
          CHECK(count_differ(store, want) == 0);
        }
  CHECK(tree_differs > 100);  // the data tells the two orders apart
}

TEST_CASE("the Adam step gives the generic bits on every vector path", "[elementwise]") {
  navenv::Rng rng(37);
  for (Isa isa : vector_isas())
    for (std::size_t n : {1, 7, 8, 15, 16, 17, 100, 1000})
      for (float grad_scale : {1.0f, 0.37f}) {
        std::vector<float> p = random_values(rng, n, true), m(n, 0.0f), v(n, 0.0f);
        std::vector<float> wp = p, wm = m, wv = v;
        for (int t = 1; t <= 3; ++t) {  // three steps: m and v non-zero, bias corrections vary
          const std::vector<float> g = random_values(rng, n, t == 3);
          const double bc1 = 1.0 - std::pow(0.9, t), bc2 = 1.0 - std::pow(0.999, t);
          const ew::AdamCoeffs<float> c{0.9f,
                                        0.999f,
                                        static_cast<float>(3e-4 / bc1),
                                        static_cast<float>(1.0 / std::sqrt(bc2)),
                                        1e-5f,
                                        grad_scale};
          ew::adam_update(Isa::generic, wp.data(), g.data(), wm.data(), wv.data(), n, c);
          ew::adam_update(isa, p.data(), g.data(), m.data(), v.data(), n, c);
        }
        INFO(name_of(isa) << " n " << n << " grad_scale " << grad_scale);
        CHECK(count_differ(p, wp) == 0);
        CHECK(count_differ(m, wm) == 0);
        CHECK(count_differ(v, wv) == 0);
      }
}

TEST_CASE("the passes run on the matrix kernel's instruction set", "[elementwise]") {
  KernelGuard guard;
  REQUIRE(gemm::select_kernel("generic"));
  CHECK(gemm::isa() == Isa::generic);
  if (gemm::select_kernel("avx2-fma")) {
    CHECK(gemm::isa() == Isa::avx2);
    CHECK(ew::supported(Isa::avx2));
  }
  if (gemm::select_kernel("avx512")) {  // (once gemm has the kernel)
    CHECK(gemm::isa() == Isa::avx512);
    CHECK(ew::supported(Isa::avx512));
  }
  // And an Mlp forward, backward and Adam step on each kernel give the bytes of the kernel's
  // products with the generic passes around them.
  for (const char* kernel : {"generic", "avx2-fma", "avx512"}) {
    if (!gemm::select_kernel(kernel)) continue;
    navenv::Rng rng(41);
    const int in = 5, hid = 67, out = 2, batch = 37;
    navenv::agent::Mlp<float> net({in, hid, out}, batch);
    net.init_orthogonal(rng, std::sqrt(2.0), 1.0);
    for (float& p : net.params()) p += 0.05f * static_cast<float>(rng.normal());
    std::vector<float> x(in * batch), dy(out * batch);
    for (float& v : x) v = static_cast<float>(rng.normal());
    for (float& v : dy) v = static_cast<float>(rng.normal());
    const auto y = net.forward(x.data(), batch);
    const std::vector<float> got_y(y.data(), y.data() + y.size());
    net.zero_grad();
    net.backward(dy.data());
    const std::vector<float> got_g(net.grads().begin(), net.grads().end());

    // The same by hand: gemm, then the generic passes.
    const auto w0 = net.weight(0), w1 = net.weight(1);
    std::vector<float> xp(4096), yp(4096), h(static_cast<std::size_t>(hid * batch)),
        z(static_cast<std::size_t>(out * batch));
    gemm::gemm<float>(hid, batch, in, {w0.data(), 1, hid}, {x.data(), in, 1}, h.data(), hid, false,
                      xp.data(), yp.data());
    ew::bias_tanh(Isa::generic, h.data(), hid, batch, net.bias(0).data(), true);
    gemm::gemm<float>(out, batch, hid, {w1.data(), 1, out}, {h.data(), hid, 1}, z.data(), out,
                      false, xp.data(), yp.data());
    ew::bias_tanh(Isa::generic, z.data(), out, batch, net.bias(1).data(), false);
    std::vector<float> g(net.params().size(), 0.0f), dh(static_cast<std::size_t>(hid * batch));
    const std::size_t w1_off = static_cast<std::size_t>(hid * in + hid);
    const std::size_t b1_off = w1_off + static_cast<std::size_t>(out * hid);
    gemm::gemm<float>(out, hid, batch, {dy.data(), 1, out}, {h.data(), 1, hid}, g.data() + w1_off,
                      out, true, xp.data(), yp.data());
    ew::add_row_sums(Isa::generic, g.data() + b1_off, dy.data(), out, batch);
    gemm::gemm<float>(hid, batch, out, {w1.data(), out, 1}, {dy.data(), out, 1}, dh.data(), hid,
                      false, xp.data(), yp.data());
    ew::tanh_backward(Isa::generic, dh.data(), h.data(), dh.size());
    gemm::gemm<float>(hid, in, batch, {dh.data(), 1, hid}, {x.data(), 1, in}, g.data(), hid, true,
                      xp.data(), yp.data());
    ew::add_row_sums(Isa::generic, g.data() + hid * in, dh.data(), hid, batch);
    INFO(kernel);
    CHECK(count_differ(got_y, z) == 0);
    // (Both gradient buffers are vectors, 16-byte aligned: their bias sums take the same order.)
    CHECK(count_differ(got_g, g) == 0);
  }
}
