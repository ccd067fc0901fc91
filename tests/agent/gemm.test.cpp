// Tests of agent/src/gemm.cpp: every kernel this CPU runs gives, for every shape, stride and
// mode, the bits of the documented sum (t in order, one product at a time, FMA or not), and the
// kernel is chosen and refused by name.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <vector>

#include "../../agent/src/gemm.hpp"
#include "navenv/agent/mlp.hpp"
#include "navenv/util/rng.hpp"

namespace gemm = navenv::agent::gemm;

namespace {
// Restores the automatic choice when a test case ends.
struct KernelGuard {
  ~KernelGuard() { gemm::select_kernel("auto"); }
};

std::vector<std::string> runnable_kernels() {
  std::vector<std::string> k{"generic"};
  if (gemm::select_kernel("avx2-fma")) k.push_back("avx2-fma");
  if (gemm::select_kernel("avx512")) k.push_back("avx512");
  gemm::select_kernel("auto");
  return k;
}

// The sum gemm() documents, term by term; volatile keeps the compiler from fusing the generic
// kernel's multiply and add.
float reference(int k, const float* x, std::ptrdiff_t xs, const float* y, std::ptrdiff_t ys,
                float start, bool fma) {
  float acc = start;
  for (int t = 0; t < k; ++t) {
    if (fma) {
      acc = std::fma(x[t * xs], y[t * ys], acc);
    } else {
      volatile float p = x[t * xs] * y[t * ys];
      acc = acc + p;
    }
  }
  return acc;
}
}  // namespace

TEST_CASE("gemm gives the in-order sum's bits on every kernel, shape, layout and mode", "[gemm]") {
  KernelGuard guard;
  navenv::Rng rng(11);
  for (const std::string& name : runnable_kernels()) {
    REQUIRE(gemm::select_kernel(name.c_str()));
    CHECK(std::string(gemm::kernel_name()) == name);
    const bool fma = name != "generic";
    for (int m : {1, 2, 15, 16, 17, 31, 32, 33, 64, 70})
      for (int n : {1, 5, 6, 7, 8, 9, 13, 32})
        for (int k : {1, 3, 49, 64}) {
          // X (m x k) and Y (n x k), each stored column-major (rs = 1) or transposed (cs = 1).
          std::vector<float> x(static_cast<std::size_t>(m * k)), y(static_cast<std::size_t>(n * k));
          for (float& v : x) v = static_cast<float>(rng.normal());
          for (float& v : y) v = static_cast<float>(rng.normal());
          for (int layout = 0; layout < 4; ++layout) {
            const bool xt = layout & 1, yt = layout & 2;
            const gemm::View<float> xv{x.data(), xt ? k : 1, xt ? 1 : m};
            const gemm::View<float> yv{y.data(), yt ? k : 1, yt ? 1 : n};
            for (bool acc : {false, true}) {
              const std::ptrdiff_t ldc = m + 3;  // a padded C: the rows past m stay untouched
              std::vector<float> c(static_cast<std::size_t>(ldc * n));
              for (float& v : c) v = static_cast<float>(rng.normal());
              const std::vector<float> before = c;
              std::vector<float> xp(gemm::x_pack_size(m, k)), yp(gemm::y_pack_size(n, k));
              gemm::gemm<float>(m, n, k, xv, yv, c.data(), ldc, acc, xp.data(), yp.data());
              int wrong = 0;
              for (int j = 0; j < n; ++j)
                for (int i = 0; i < ldc; ++i) {
                  const std::size_t at = static_cast<std::size_t>(j * ldc + i);
                  float want = before[at];
                  if (i < m)
                    want = reference(k, xv.p + i * xv.rs, xv.cs, yv.p + j * yv.rs, yv.cs,
                                     acc ? before[at] : 0.0f, fma);
                  wrong += c[at] != want;
                }
              INFO(name << " m " << m << " n " << n << " k " << k << " layout " << layout
                        << " accumulate " << acc);
              CHECK(wrong == 0);
            }
          }
        }
  }
}

TEST_CASE("an Mlp's sample output is bit-identical in any batch on every kernel", "[gemm]") {
  KernelGuard guard;
  for (const std::string& name : runnable_kernels()) {
    REQUIRE(gemm::select_kernel(name.c_str()));
    navenv::Rng rng(5);
    navenv::agent::Mlp<float> net({49, 70, 33, 2}, 300);
    net.init_orthogonal(rng, std::sqrt(2.0), 1.0);
    for (float& p : net.params()) p += 0.05f * static_cast<float>(rng.normal());
    std::vector<float> x(49 * 300);
    for (float& v : x) v = static_cast<float>(rng.normal());
    const auto all = net.forward(x.data(), 300);
    const std::vector<float> ref(all.data(), all.data() + all.size());
    int wrong = 0;
    for (int batch : {1, 2, 5, 6, 7, 64, 131})
      for (int start : {0, 1, 300 - batch}) {
        const auto part = net.forward(x.data() + 49 * start, batch);
        for (int j = 0; j < batch; ++j)
          for (int a = 0; a < 2; ++a)
            wrong += part(a, j) != ref[static_cast<std::size_t>(2 * (start + j) + a)];
      }
    INFO(name);
    CHECK(wrong == 0);
  }
}

TEST_CASE("the kernels agree to rounding, and an unknown kernel is refused", "[gemm]") {
  KernelGuard guard;
  const auto kernels = runnable_kernels();
  if (kernels.size() < 2) {
    WARN("this CPU has no AVX2 + FMA: only the generic kernel is tested");
  } else {
    navenv::Rng rng(3);
    const int m = 64, n = 40, k = 256;
    std::vector<float> x(m * k), y(n * k), xp(gemm::x_pack_size(m, k)), yp(gemm::y_pack_size(n, k));
    for (float& v : x) v = static_cast<float>(rng.normal());
    for (float& v : y) v = static_cast<float>(rng.normal());
    std::vector<float> c[2];
    for (int i = 0; i < 2; ++i) {
      REQUIRE(gemm::select_kernel(kernels[static_cast<std::size_t>(i)].c_str()));
      c[i].assign(m * n, 0.0f);
      gemm::gemm<float>(m, n, k, {x.data(), 1, m}, {y.data(), 1, n}, c[i].data(), m, false,
                        xp.data(), yp.data());
    }
    int differ = 0;
    for (std::size_t i = 0; i < c[0].size(); ++i) {
      differ += c[0][i] != c[1][i];
      CHECK(c[0][i] == Approx(c[1][i]).margin(1e-4).epsilon(1e-5));
    }
    CHECK(differ > 0);  // FMA rounds once per term: the kernels are told apart by their bytes
  }
  CHECK_FALSE(gemm::select_kernel("avx1024"));
  CHECK_FALSE(gemm::select_kernel(""));
}

TEST_CASE("avx512 and avx2-fma give the same bytes through a network's forward and backward",
          "[gemm]") {
  KernelGuard guard;
  const auto kernels = runnable_kernels();
  if (kernels.back() != "avx512") {
    WARN("this CPU has no AVX-512: avx512 is not tested");
    return;
  }
  std::vector<float> out[2], grads[2], dx[2];
  for (int i = 0; i < 2; ++i) {
    REQUIRE(gemm::select_kernel(i == 0 ? "avx2-fma" : "avx512"));
    navenv::Rng rng(9);
    navenv::agent::Mlp<float> net({49, 64, 64, 2}, 256);
    net.init_orthogonal(rng, std::sqrt(2.0), 0.01);
    std::vector<float> x(49 * 256), dy(2 * 256);
    for (float& v : x) v = static_cast<float>(rng.normal());
    for (float& v : dy) v = static_cast<float>(rng.normal());
    const auto y = net.forward(x.data(), 256);
    out[i].assign(y.data(), y.data() + y.size());
    dx[i].resize(x.size());
    net.zero_grad();
    net.backward(dy.data(), dx[i].data());
    grads[i].assign(net.grads().begin(), net.grads().end());
  }
  CHECK(out[0] == out[1]);
  CHECK(grads[0] == grads[1]);
  CHECK(dx[0] == dx[1]);
}
