#include "gemm.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define NAVENV_GEMM_X86 1
#endif

namespace navenv::agent::gemm {

namespace {

// A register tile: R x NR accumulators over k rank-1 steps. Column t of X's panel is at
// x + t * ldx (R values), Y's packed panel holds NR values per t. The tile is column-major at c
// (leading dimension ldc); it starts from c when load_c is set, else from 0.
template <class T>
using Micro = void (*)(int k, const T* x, std::ptrdiff_t ldx, const T* yp, T* c, std::ptrdiff_t ldc,
                       bool load_c);
// The same for one column, y(t) at y[t * ys]: the leftover columns and single samples.
template <class T>
using Micro1 = void (*)(int k, const T* x, std::ptrdiff_t ldx, const T* y, std::ptrdiff_t ys, T* c,
                        bool load_c);

template <class T>
void pack_x_panel(int i0, int mr, int k, View<T> x, int R, T* out);

template <class T>
struct Kernel {
  const char* name;
  int R, NR;
  Micro<T> micro;
  Micro1<T> micro1;   // R rows
  Micro1<T> micro1w;  // 4 R rows: more independent sums for single samples
};

// Portable: one multiply and one add per term (the library is built without FP contraction).
template <class T, int R, int NR>
void micro_generic(int k, const T* x, std::ptrdiff_t ldx, const T* yp, T* c, std::ptrdiff_t ldc,
                   bool load_c) {
  T acc[NR][R];
  for (int j = 0; j < NR; ++j)
    for (int r = 0; r < R; ++r) acc[j][r] = load_c ? c[j * ldc + r] : T(0);
  for (int t = 0; t < k; ++t, x += ldx, yp += NR)
    for (int j = 0; j < NR; ++j) {
      const T b = yp[j];
      for (int r = 0; r < R; ++r) acc[j][r] = acc[j][r] + x[r] * b;
    }
  for (int j = 0; j < NR; ++j)
    for (int r = 0; r < R; ++r) c[j * ldc + r] = acc[j][r];
}

template <class T, int R>
void micro1_generic(int k, const T* x, std::ptrdiff_t ldx, const T* y, std::ptrdiff_t ys, T* c,
                    bool load_c) {
  T acc[R];
  for (int r = 0; r < R; ++r) acc[r] = load_c ? c[r] : T(0);
  for (int t = 0; t < k; ++t, x += ldx, y += ys) {
    const T b = *y;
    for (int r = 0; r < R; ++r) acc[r] = acc[r] + x[r] * b;
  }
  for (int r = 0; r < R; ++r) c[r] = acc[r];
}

template <class T, int R>
void micro1w_generic(int k, const T* x, std::ptrdiff_t ldx, const T* y, std::ptrdiff_t ys, T* c,
                     bool load_c) {
  micro1_generic<T, 4 * R>(k, x, ldx, y, ys, c, load_c);
}

#ifdef NAVENV_GEMM_X86
#define NAVENV_AVX2 __attribute__((target("avx2,fma")))
// 16 x 6 floats in 12 ymm registers (Haswell's classic shape): per t, two loads of X, six
// broadcasts of Y and twelve FMAs, which keeps both FMA ports busy.
NAVENV_AVX2 void micro_avx2(int k, const float* x, std::ptrdiff_t ldx, const float* yp, float* c,
                            std::ptrdiff_t ldc, bool load_c) {
  __m256 acc[6][2];  // unrolled below, so it lives in registers
#pragma GCC unroll 6
  for (int j = 0; j < 6; ++j)
    for (int h = 0; h < 2; ++h)
      acc[j][h] = load_c ? _mm256_loadu_ps(c + j * ldc + 8 * h) : _mm256_setzero_ps();
  for (int t = 0; t < k; ++t, x += ldx, yp += 6) {
    const __m256 xa = _mm256_loadu_ps(x), xb = _mm256_loadu_ps(x + 8);
#pragma GCC unroll 6
    for (int j = 0; j < 6; ++j) {
      const __m256 y = _mm256_broadcast_ss(yp + j);
      acc[j][0] = _mm256_fmadd_ps(xa, y, acc[j][0]);
      acc[j][1] = _mm256_fmadd_ps(xb, y, acc[j][1]);
    }
  }
#pragma GCC unroll 6
  for (int j = 0; j < 6; ++j)
    for (int h = 0; h < 2; ++h) _mm256_storeu_ps(c + j * ldc + 8 * h, acc[j][h]);
}

// One column (16 rows: two independent chains).
NAVENV_AVX2 void micro1_avx2(int k, const float* x, std::ptrdiff_t ldx, const float* y,
                             std::ptrdiff_t ys, float* c, bool load_c) {
  __m256 a = load_c ? _mm256_loadu_ps(c) : _mm256_setzero_ps();
  __m256 b = load_c ? _mm256_loadu_ps(c + 8) : _mm256_setzero_ps();
  for (int t = 0; t < k; ++t, x += ldx, y += ys) {
    const __m256 v = _mm256_broadcast_ss(y);
    a = _mm256_fmadd_ps(_mm256_loadu_ps(x), v, a);
    b = _mm256_fmadd_ps(_mm256_loadu_ps(x + 8), v, b);
  }
  _mm256_storeu_ps(c, a);
  _mm256_storeu_ps(c + 8, b);
}

// One column, 64 rows: eight chains keep both FMA ports busy despite the FMA latency.
NAVENV_AVX2 void micro1w_avx2(int k, const float* x, std::ptrdiff_t ldx, const float* y,
                              std::ptrdiff_t ys, float* c, bool load_c) {
  __m256 a[8];
  for (int r = 0; r < 8; ++r) a[r] = load_c ? _mm256_loadu_ps(c + 8 * r) : _mm256_setzero_ps();
  for (int t = 0; t < k; ++t, x += ldx, y += ys) {
    const __m256 v = _mm256_broadcast_ss(y);
    for (int r = 0; r < 8; ++r) a[r] = _mm256_fmadd_ps(_mm256_loadu_ps(x + 8 * r), v, a[r]);
  }
  for (int r = 0; r < 8; ++r) _mm256_storeu_ps(c + 8 * r, a[r]);
}

// Peak probe: twelve independent FMA chains per iteration (192 flops), nothing from memory.
NAVENV_AVX2 float peak_loop_avx2(long iters) {
  const __m256 m = _mm256_set1_ps(0.9999999f), a = _mm256_set1_ps(1e-7f);
  __m256 v[12];
  for (int r = 0; r < 12; ++r) v[r] = _mm256_set1_ps(1.0f + 0.01f * static_cast<float>(r));
  for (long i = 0; i < iters; ++i)
    for (int r = 0; r < 12; ++r) v[r] = _mm256_fmadd_ps(v[r], m, a);
  __m256 sum = v[0];
  for (int r = 1; r < 12; ++r) sum = _mm256_add_ps(sum, v[r]);
  float out[8];
  _mm256_storeu_ps(out, sum);
  return out[0];
}
constexpr Kernel<float> kAvx2{"avx2-fma", 16, 6, micro_avx2, micro1_avx2, micro1w_avx2};

bool cpu_has_avx2_fma() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
}

// AVX-512: a 32 x 8 tile in 16 zmm accumulators (per t two loads of X, eight broadcasts, sixteen
// FMAs). Y is read where it lies, y(t, c) = y[c * yrs + t * ycs], so nothing is packed for it
// (packing Y cost as much as a third of the products at 64 x 64), and rows past mr are masked
// off, so the output layers (1 or 2 rows) and edge panels need no copies. Each element is still
// one FMA per t in order from 0 or C: the bytes of avx2-fma, whatever the tile.
#define NAVENV_AVX512 __attribute__((target("avx512f,avx512vl,avx512dq,avx512bw,fma")))
template <int H, int NC>  // H: 16-row halves in use (1 or 2); NC: columns (1..8)
NAVENV_AVX512 void micro_avx512(int k, const float* x, std::ptrdiff_t ldx, __mmask16 m0,
                                __mmask16 m1, const float* y, std::ptrdiff_t yrs,
                                std::ptrdiff_t ycs, float* c, std::ptrdiff_t ldc, bool load_c) {
  __m512 acc[NC][H];
  const float* yc[NC];
#pragma GCC unroll 8
  for (int j = 0; j < NC; ++j) {
    yc[j] = y + j * yrs;
    acc[j][0] = load_c ? _mm512_maskz_loadu_ps(m0, c + j * ldc) : _mm512_setzero_ps();
    if constexpr (H == 2)
      acc[j][1] = load_c ? _mm512_maskz_loadu_ps(m1, c + j * ldc + 16) : _mm512_setzero_ps();
  }
  std::ptrdiff_t yt = 0;
  for (int t = 0; t < k; ++t, x += ldx, yt += ycs) {
    const __m512 xa = _mm512_maskz_loadu_ps(m0, x);
    __m512 xb;
    if constexpr (H == 2) xb = _mm512_maskz_loadu_ps(m1, x + 16);
#pragma GCC unroll 8
    for (int j = 0; j < NC; ++j) {
      const __m512 b = _mm512_set1_ps(yc[j][yt]);
      acc[j][0] = _mm512_fmadd_ps(xa, b, acc[j][0]);
      if constexpr (H == 2) acc[j][1] = _mm512_fmadd_ps(xb, b, acc[j][1]);
    }
  }
#pragma GCC unroll 8
  for (int j = 0; j < NC; ++j) {
    _mm512_mask_storeu_ps(c + j * ldc, m0, acc[j][0]);
    if constexpr (H == 2) _mm512_mask_storeu_ps(c + j * ldc + 16, m1, acc[j][1]);
  }
}

using Micro512 = void (*)(int, const float*, std::ptrdiff_t, __mmask16, __mmask16, const float*,
                          std::ptrdiff_t, std::ptrdiff_t, float*, std::ptrdiff_t, bool);
template <int H, int... NC>
constexpr std::array<Micro512, sizeof...(NC)> micro512_table(std::integer_sequence<int, NC...>) {
  return {micro_avx512<H, NC + 1>...};
}
constexpr auto kMicro512One = micro512_table<1>(std::make_integer_sequence<int, 8>{});
constexpr auto kMicro512Two = micro512_table<2>(std::make_integer_sequence<int, 8>{});

// A transposed X panel (x.rs != 1: W^T in the input gradient) into 32-row columns, t by t:
// each t gathers the panel's rows (they stay in L1 as t advances) and writes one contiguous
// column, where the scalar packer's row-by-row writes spread over the whole panel.
NAVENV_AVX512 void pack_x_panel_avx512(int i0, int mr, int k, View<float> x, __mmask16 m0,
                                       __mmask16 m1, float* out) {
  const __m512i lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  const __m512i idx = _mm512_mullo_epi32(lane, _mm512_set1_epi32(static_cast<int>(x.rs)));
  const float* base0 = x.p + i0 * x.rs;
  const float* base1 = mr > 16 ? base0 + 16 * x.rs : base0;
  for (int t = 0; t < k; ++t, out += 32) {
    const std::ptrdiff_t at = t * x.cs;
    _mm512_storeu_ps(out, _mm512_mask_i32gather_ps(_mm512_setzero_ps(), m0, idx, base0 + at, 4));
    _mm512_storeu_ps(out + 16,
                     mr > 16 ? _mm512_mask_i32gather_ps(_mm512_setzero_ps(), m1, idx, base1 + at, 4)
                             : _mm512_setzero_ps());
  }
}

NAVENV_AVX512 void gemm_avx512(int m, int n, int k, View<float> x, View<float> y, float* c,
                               std::ptrdiff_t ldc, bool accumulate, float* xpack) {
  constexpr int R = 32, NR = 8;
  for (int i0 = 0; i0 < m; i0 += R) {
    const int mr = std::min(R, m - i0);
    const __mmask16 m0 = static_cast<__mmask16>(mr >= 16 ? 0xFFFF : (1u << mr) - 1);
    const __mmask16 m1 = static_cast<__mmask16>(mr >= 32  ? 0xFFFF
                                                : mr > 16 ? (1u << (mr - 16)) - 1
                                                          : 0);
    const float* xp;
    std::ptrdiff_t ldx;
    if (x.rs == 1) {  // masked loads read only the panel's rows: in place even at the edge
      xp = x.p + i0;
      ldx = x.cs;
    } else if (x.rs <= (1 << 26)) {  // the gather's 32-bit offsets reach 15 rows
      pack_x_panel_avx512(i0, mr, k, x, m0, m1, xpack);
      xp = xpack;
      ldx = R;
    } else {
      pack_x_panel(i0, mr, k, x, R, xpack);
      xp = xpack;
      ldx = R;
    }
    const auto& table = mr > 16 ? kMicro512Two : kMicro512One;
    for (int j0 = 0; j0 < n; j0 += NR) {
      const int nc = std::min(NR, n - j0);
      table[static_cast<std::size_t>(nc - 1)](k, xp, ldx, m0, m1, y.p + j0 * y.rs, y.rs, y.cs,
                                              c + j0 * ldc + i0, ldc, accumulate);
    }
  }
}

// Peak probe: sixteen independent zmm FMA chains per iteration (512 flops), nothing from memory.
NAVENV_AVX512 float peak_loop_avx512(long iters) {
  const __m512 m = _mm512_set1_ps(0.9999999f), a = _mm512_set1_ps(1e-7f);
  __m512 v[16];
  for (int r = 0; r < 16; ++r) v[r] = _mm512_set1_ps(1.0f + 0.01f * static_cast<float>(r));
  for (long i = 0; i < iters; ++i)
    for (int r = 0; r < 16; ++r) v[r] = _mm512_fmadd_ps(v[r], m, a);
  __m512 sum = v[0];
  for (int r = 1; r < 16; ++r) sum = _mm512_add_ps(sum, v[r]);
  float out[16];  // (GCC 12's _mm512_reduce_add_ps trips -Wuninitialized)
  _mm512_storeu_ps(out, sum);
  return out[0];
}
// The AVX-512 entry's micro kernels are the AVX2 ones: gemm() routes whole products to
// gemm_avx512 and never calls them; they only give the entry a complete shape.
constexpr Kernel<float> kAvx512{"avx512", 32, 8, micro_avx2, micro1_avx2, micro1w_avx2};

bool cpu_has_avx512() {
  __builtin_cpu_init();
  return cpu_has_avx2_fma() && __builtin_cpu_supports("avx512f") &&
         __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512dq") &&
         __builtin_cpu_supports("avx512bw");
}
#else
bool cpu_has_avx2_fma() { return false; }
bool cpu_has_avx512() { return false; }
#endif

// The generic kernel's peak: multiplies and adds on 4-float SSE vectors, twelve chains (96 flops).
typedef float V4 __attribute__((vector_size(16)));
float peak_loop_generic(long iters) {
  const V4 m = {0.9999999f, 0.9999999f, 0.9999999f, 0.9999999f}, a = {1e-7f, 1e-7f, 1e-7f, 1e-7f};
  V4 v[12];
  for (int r = 0; r < 12; ++r) v[r] = V4{1.0f, 1.0f, 1.0f, 1.0f} + 0.01f * static_cast<float>(r);
  for (long i = 0; i < iters; ++i)
    for (int r = 0; r < 12; ++r) {
      v[r] = v[r] * m + a;
#ifdef NAVENV_GEMM_X86
      __asm__ volatile("" : "+x"(v[r]));  // keeps the compiler from folding the loop away
#endif
    }
  V4 sum = v[0];
  for (int r = 1; r < 12; ++r) sum += v[r];
  return sum[0];
}

constexpr Kernel<float> kGenericF{"generic",
                                  8,
                                  4,
                                  micro_generic<float, 8, 4>,
                                  micro1_generic<float, 8>,
                                  micro1w_generic<float, 8>};
constexpr Kernel<double> kGenericD{"generic",
                                   8,
                                   4,
                                   micro_generic<double, 8, 4>,
                                   micro1_generic<double, 8>,
                                   micro1w_generic<double, 8>};

const Kernel<float>* kernel_by_name(const std::string& name) {
  if (name == "generic") return &kGenericF;
#ifdef NAVENV_GEMM_X86
  if (name == "avx512") return cpu_has_avx512() ? &kAvx512 : nullptr;
  if (name == "avx2-fma") return cpu_has_avx2_fma() ? &kAvx2 : nullptr;
  if (name == "auto" && cpu_has_avx512()) return &kAvx512;
  if (name == "auto" && cpu_has_avx2_fma()) return &kAvx2;
#endif
  if (name == "auto") return &kGenericF;
  return nullptr;
}

const Kernel<float>* initial_kernel() {
  const char* env = std::getenv("NAVENV_KERNEL");
  const std::string want = env != nullptr && *env != '\0' ? env : "auto";
  if (want == "auto") {
    const Kernel<float>* k = kernel_by_name("auto");
    return k != nullptr ? k : &kGenericF;
  }
  if (want != "generic" && want != "avx2-fma" && want != "avx512")
    throw std::runtime_error("NAVENV_KERNEL=" + want +
                             ": expected auto, avx512, avx2-fma or generic");
  const Kernel<float>* k = kernel_by_name(want);
  if (k == nullptr)
    throw std::runtime_error("NAVENV_KERNEL=" + want + ": this CPU lacks " +
                             (want == "avx512" ? "AVX-512 (F, VL, DQ, BW)" : "AVX2 or FMA"));
  return k;
}

std::atomic<const Kernel<float>*> g_float{nullptr};

const Kernel<float>& float_kernel() {
  const Kernel<float>* k = g_float.load(std::memory_order_acquire);
  if (k == nullptr) {
    static const Kernel<float>* first = initial_kernel();
    k = first;
    const Kernel<float>* expected = nullptr;
    g_float.compare_exchange_strong(expected, k, std::memory_order_acq_rel);
    k = g_float.load(std::memory_order_acquire);
  }
  return *k;
}

template <class T>
const Kernel<T>& kernel_for();
template <>
const Kernel<float>& kernel_for<float>() {
  return float_kernel();
}
template <>
const Kernel<double>& kernel_for<double>() {
  return kGenericD;
}

// Rows [i0, i0 + mr) of X (m x k) as one panel of k columns of R values, rows past mr zero.
template <class T>
void pack_x_panel(int i0, int mr, int k, View<T> x, int R, T* out) {
  if (x.rs == 1) {
    for (int t = 0; t < k; ++t, out += R) {
      std::memcpy(out, x.p + i0 + t * x.cs, sizeof(T) * static_cast<std::size_t>(mr));
      std::fill(out + mr, out + R, T(0));
    }
    return;
  }
  for (int r = 0; r < mr; ++r) {  // a transposed read: along each row, t by t
    const T* src = x.p + (i0 + r) * x.rs;
    for (int t = 0; t < k; ++t) out[t * R + r] = src[t * x.cs];
  }
  for (int r = mr; r < R; ++r)
    for (int t = 0; t < k; ++t) out[t * R + r] = T(0);
}

// Y (n x k) into ceil(n / NR) panels of k steps of NR values, columns past n zero.
template <class T>
void pack_y(int n, int k, View<T> y, int NR, T* out) {
  for (int j0 = 0; j0 < n; j0 += NR, out += static_cast<std::ptrdiff_t>(k) * NR) {
    const int nc = std::min(NR, n - j0);
    if (y.rs == 1) {  // the panel's NR values of one t are adjacent
      for (int t = 0; t < k; ++t) {
        const T* src = y.p + j0 + t * y.cs;
        for (int c = 0; c < NR; ++c) out[t * NR + c] = c < nc ? src[c] : T(0);
      }
    } else {
      for (int c = 0; c < nc; ++c) {
        const T* src = y.p + (j0 + c) * y.rs;
        for (int t = 0; t < k; ++t) out[t * NR + c] = src[t * y.cs];
      }
      for (int c = nc; c < NR; ++c)
        for (int t = 0; t < k; ++t) out[t * NR + c] = T(0);
    }
  }
}

}  // namespace

template <class T>
void gemm(int m, int n, int k, View<T> x, View<T> y, T* c, std::ptrdiff_t ldc, bool accumulate,
          T* xpack, T* ypack) {
  if (m <= 0 || n <= 0) return;
  const Kernel<T>& K = kernel_for<T>();
#ifdef NAVENV_GEMM_X86
  if constexpr (std::is_same_v<T, float>)
    if (&K == &kAvx512) return gemm_avx512(m, n, k, x, y, c, ldc, accumulate, xpack);
#endif
  const int R = K.R, NR = K.NR;
  const int n_full = n / NR * NR;  // columns in whole NR-wide tiles; the rest one by one
  if (n_full > 0) pack_y(n_full, k, y, NR, ypack);
  T tile[kMaxRows * kMaxCols];
  // Panel of X outermost: its R x k values stay in L1 while Y's panels stream past. X is read in
  // place when its columns are contiguous and the panel is whole, else packed.
  for (int i0 = 0; i0 < m; i0 += R) {
    const int mr = std::min(R, m - i0);
    const T* xp;
    std::ptrdiff_t ldx;
    if (x.rs == 1 && mr == R) {
      xp = x.p + i0;
      ldx = x.cs;
    } else {
      pack_x_panel(i0, mr, k, x, R, xpack);
      xp = xpack;
      ldx = R;
    }
    for (int j0 = 0; j0 < n_full; j0 += NR) {
      T* cij = c + j0 * ldc + i0;
      const T* yp = ypack + static_cast<std::ptrdiff_t>(j0) * k;
      if (mr == R) {
        K.micro(k, xp, ldx, yp, cij, ldc, accumulate);
        continue;
      }
      for (int j = 0; j < NR; ++j)
        for (int r = 0; r < R; ++r)
          tile[j * R + r] = accumulate && r < mr ? cij[j * ldc + r] : T(0);
      K.micro(k, xp, ldx, yp, tile, R, true);
      for (int j = 0; j < NR; ++j)
        std::memcpy(cij + j * ldc, tile + j * R, sizeof(T) * static_cast<std::size_t>(mr));
    }
  }
  // The columns left over, one at a time, four panels at once while X can be read in place.
  for (int j = n_full; j < n; ++j) {
    const T* yj = y.p + j * y.rs;
    int i0 = 0;
    if (x.rs == 1)
      for (; i0 + 4 * R <= m; i0 += 4 * R)
        K.micro1w(k, x.p + i0, x.cs, yj, y.cs, c + j * ldc + i0, accumulate);
    for (; i0 < m; i0 += R) {
      const int mr = std::min(R, m - i0);
      T* cij = c + j * ldc + i0;
      if (x.rs == 1 && mr == R) {
        K.micro1(k, x.p + i0, x.cs, yj, y.cs, cij, accumulate);
        continue;
      }
      pack_x_panel(i0, mr, k, x, R, xpack);
      for (int r = 0; r < R; ++r) tile[r] = accumulate && r < mr ? cij[r] : T(0);
      K.micro1(k, xpack, R, yj, y.cs, tile, true);
      std::memcpy(cij, tile, sizeof(T) * static_cast<std::size_t>(mr));
    }
  }
}

template void gemm<float>(int, int, int, View<float>, View<float>, float*, std::ptrdiff_t, bool,
                          float*, float*);
template void gemm<double>(int, int, int, View<double>, View<double>, double*, std::ptrdiff_t, bool,
                           double*, double*);

const char* kernel_name() { return float_kernel().name; }

Isa isa() {
  const Kernel<float>* k = &float_kernel();
  if (k == &kGenericF) return Isa::generic;
#ifdef NAVENV_GEMM_X86
  if (k == &kAvx512) return Isa::avx512;
#endif
  return Isa::avx2;
}

double peak_flops(double seconds, Isa which) {
#ifdef NAVENV_GEMM_X86
  if (which == Isa::avx512 && !cpu_has_avx512()) return 0;
  if (which == Isa::avx2 && !cpu_has_avx2_fma()) return 0;
#else
  if (which != Isa::generic) return 0;
#endif
  const double flops_per_iter = which == Isa::avx512 ? 512.0 : which == Isa::avx2 ? 192.0 : 96.0;
  auto run = [&](long iters) {
#ifdef NAVENV_GEMM_X86
    volatile float sink = which == Isa::avx512 ? peak_loop_avx512(iters)
                          : which == Isa::avx2 ? peak_loop_avx2(iters)
                                               : peak_loop_generic(iters);
#else
    volatile float sink = peak_loop_generic(iters);
#endif
    (void)sink;
  };
  using Clock = std::chrono::steady_clock;
  long iters = 1 << 16;
  for (;;) {  // grow the loop until it takes `seconds`, then report the last (longest) run
    const auto t0 = Clock::now();
    run(iters);
    const double dt = std::chrono::duration<double>(Clock::now() - t0).count();
    if (dt >= seconds || iters > (1L << 40))
      return flops_per_iter * static_cast<double>(iters) / dt;
    iters = static_cast<long>(static_cast<double>(iters) *
                              std::min(8.0, 1.2 * seconds / std::max(dt, 1e-6)));
  }
}

bool select_kernel(const char* name) {
  const Kernel<float>* k = kernel_by_name(name);
  if (k == nullptr) return false;
  g_float.store(k, std::memory_order_release);
  return true;
}

}  // namespace navenv::agent::gemm
