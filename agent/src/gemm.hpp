#pragma once
// The learner's one matrix product, C (m x n) = [C +] X (m x k) Y^T (n x k), with kernels picked
// at run time: AVX-512 where cpuid has F, VL, DQ and BW, else AVX2 + FMA, else portable code
// (NAVENV_KERNEL=avx512, avx2-fma or generic forces one). Every element is summed over
// t = 0..k-1 in order, one product at a time, from 0 (or from C), whatever m, n or the element's
// position. A sample's output is therefore bit-identical in any batch, so acting and the update
// see the same log-probs. avx512 and avx2-fma round once per product-and-add (FMA), so they give
// the same bytes (they differ in tile shape and speed only); generic rounds twice.

#include <cstddef>

namespace navenv::agent::gemm {

/// Element (r, c) of a strided matrix is p[r * rs + c * cs].
template <class T>
struct View {
  const T* p;
  std::ptrdiff_t rs, cs;
};

/// Largest register tile of any kernel: packing buffers are sized with these.
inline constexpr int kMaxRows = 32, kMaxCols = 8;

/// Floats of packing space gemm() needs for X (m x k: one panel of R rows at a time) and Y
/// (n x k: NR-wide panels, which pad n to at most n + NR - 1), for any kernel.
inline std::size_t x_pack_size(int /*m*/, int k) {
  return static_cast<std::size_t>(kMaxRows) * static_cast<std::size_t>(k);
}
inline std::size_t y_pack_size(int n, int k) {
  return static_cast<std::size_t>(n + kMaxCols - 1) * static_cast<std::size_t>(k);
}

/// C(i, j) = (accumulate ? C(i, j) : 0) + sum_t X(i, t) Y(j, t); C is column-major with leading
/// dimension ldc. xpack and ypack hold x_pack_size(m, k) and y_pack_size(n, k) values.
template <class T>
void gemm(int m, int n, int k, View<T> x, View<T> y, T* c, std::ptrdiff_t ldc, bool accumulate,
          T* xpack, T* ypack);

/// The float kernel in use: "avx512", "avx2-fma" or "generic".
const char* kernel_name();
/// The instruction set of the float kernel in use, for the passes outside the products
/// (elementwise.cpp) that dispatch with it.
enum class Isa { generic, avx2, avx512 };
Isa isa();
/// FLOP/s of one thread running only `which`'s multiply-adds (16-float FMAs for avx512, 8-float
/// FMAs for avx2, 4-float multiplies and adds for generic), from registers, for about `seconds`:
/// the peaks the learner's rate is compared with. 0 if this CPU cannot run them.
double peak_flops(double seconds, Isa which);
/// Picks the float kernel by name ("avx512", "avx2-fma", "generic" or "auto"); false if this CPU
/// cannot run it. For tests and benchmarks; not to be called while a product runs.
bool select_kernel(const char* name);

}  // namespace navenv::agent::gemm
