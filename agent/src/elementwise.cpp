#include "elementwise.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <cstring>

#include <Eigen/Core>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define NAVENV_ELEM_X86 1
#endif

namespace navenv::agent::elementwise {

namespace {

using MapF = Eigen::Map<Eigen::MatrixXf>;

// ---- Portable: the Eigen expressions Mlp<float> ran before the vector paths. ----

// Eigen's tanh on an aligned chunk padded to 16 floats: every element takes the packet path,
// as it did in the forward's old aligned scratch column, so its bits do not depend on where it
// sits (Eigen's scalar tail could differ from its packets).
constexpr int kChunk = 256;

// x[i] = tanh(x[i] + bias[(r0 + i) % rows]) (or without the bias), one chunk.
void tanh_chunk(float* x, int len, const float* bias, int rows, int r0) {
  alignas(64) float buf[kChunk];
  for (int i = 0, r = r0; i < len; ++i) {
    buf[i] = bias != nullptr ? x[i] + bias[r] : x[i];
    if (++r == rows) r = 0;
  }
  const int padded = (len + 15) / 16 * 16;
  std::fill(buf + len, buf + padded, 0.0f);
  Eigen::Map<Eigen::ArrayXf, Eigen::Aligned64> a(buf, padded);
  a = a.tanh();
  std::copy(buf, buf + len, x);
}

void bias_tanh_generic(float* z, int rows, int cols, const float* bias, bool apply_tanh) {
  const std::ptrdiff_t n = static_cast<std::ptrdiff_t>(rows) * cols;
  if (!apply_tanh) {
    for (std::ptrdiff_t i = 0; i < n; i += rows)
      for (int r = 0; r < rows; ++r) z[i + r] = z[i + r] + bias[r];
    return;
  }
  for (std::ptrdiff_t s = 0; s < n; s += kChunk)
    tanh_chunk(z + s, static_cast<int>(std::min<std::ptrdiff_t>(kChunk, n - s)), bias, rows,
               static_cast<int>(s % rows));
}

void tanh_generic(float* x, std::size_t n) {
  for (std::size_t s = 0; s < n; s += kChunk)
    tanh_chunk(x + s, static_cast<int>(std::min<std::size_t>(kChunk, n - s)), nullptr, 1, 0);
}

void tanh_backward_generic(float* dz, const float* h, std::size_t n) {
  const auto len = static_cast<Eigen::Index>(n);
  MapF d(dz, len, 1);
  Eigen::Map<const Eigen::MatrixXf> hh(h, len, 1);
  d.array() *= (1.0f - hh.array().square());
}

void add_row_sums_generic(float* gb, const float* dz, int rows, int cols) {
  MapF g(gb, rows, 1);
  Eigen::Map<const Eigen::MatrixXf> d(dz, rows, cols);
  g.col(0).noalias() += d.rowwise().sum();
}

template <class T>
void adam_loop(T* params, const T* grads, T* m, T* v, std::size_t n, const AdamCoeffs<T>& c) {
  const T b1 = c.b1, b2 = c.b2, step_size = c.step_size, inv_sqrt_bc2 = c.inv_sqrt_bc2, e = c.eps,
          grad_scale = c.grad_scale;
  for (std::size_t i = 0; i < n; ++i) {
    const T g = grad_scale == T(1) ? grads[i] : grads[i] * grad_scale;
    m[i] = b1 * m[i] + (T(1) - b1) * g;
    v[i] = b2 * v[i] + (T(1) - b2) * g * g;
    params[i] -= step_size * m[i] / (std::sqrt(v[i]) * inv_sqrt_bc2 + e);
  }
}

#ifdef NAVENV_ELEM_X86
// No "fma" here: without it the compiler cannot fuse a multiply and an add in these passes
// whatever the contraction flags.
#define NAVENV_AVX2 __attribute__((target("avx2")))
#define NAVENV_AVX512 __attribute__((target("avx512f,avx512dq,avx512bw,avx512vl")))

// The rows of gb that `gb += dz.rowwise().sum()` sums packet-wise: [first, last). Eigen's
// assignment loop (AssignEvaluator.h, LinearVectorizedTraversal) runs the rows before
// first_aligned(gb) and after the last whole packet through coeff(), a plain sum of the row.
// (Its packet: Packet4f, 16 bytes, on baseline x86-64.)
constexpr int kEigenPacket = Eigen::internal::packet_traits<float>::size;
constexpr int kEigenAlign = kEigenPacket * static_cast<int>(sizeof(float));

struct PacketRows {
  int first, last;
};
PacketRows eigen_packet_rows(const float* gb, int rows) {
  if (kEigenPacket <= 1) return {rows, rows};
  const int first = static_cast<int>(
      Eigen::internal::first_aligned<kEigenAlign>(gb, static_cast<Eigen::Index>(rows)));
  return {first, first + (rows - first) / kEigenPacket * kEigenPacket};
}

// Rows [r0, r1) (at most a packet's worth) summed one at a time along the row, as Eigen's
// coeff() path does: s = dz(r, 0) + dz(r, 1) + ..., then gb[r] + s.
void row_sums_sequential(float* gb, const float* dz, int rows, int cols, int r0, int r1) {
  float s[16];
  assert(r1 - r0 <= 16);
  for (int r = r0; r < r1; ++r) s[r - r0] = dz[r];
  for (int c = 1; c < cols; ++c) {
    const float* col = dz + static_cast<std::ptrdiff_t>(c) * rows;
    for (int r = r0; r < r1; ++r) s[r - r0] = s[r - r0] + col[r];
  }
  for (int r = r0; r < r1; ++r) gb[r] = gb[r] + s[r - r0];
}

// Eigen 3.4's generic_fast_tanh_float (MathFunctionsImpl.h) as the baseline build runs it on
// Packet4f: the clamp without FMA, pmadd(a, b, c) a multiply then an add, pmin(a, b) =
// minps(b, a) and pmax likewise (NaN passes through), the select on |a| < 0.0004.
constexpr float kClamp = 7.90531110763549805f, kTiny = 0.0004f;
constexpr float kA1 = 4.89352455891786e-03f, kA3 = 6.37261928875436e-04f,
                kA5 = 1.48572235717979e-05f, kA7 = 5.12229709037114e-08f,
                kA9 = -8.60467152213735e-11f, kA11 = 2.00018790482477e-13f,
                kA13 = -2.76076847742355e-16f;
constexpr float kB0 = 4.89352518554385e-03f, kB2 = 2.26843463243900e-03f,
                kB4 = 1.18534705686654e-04f, kB6 = 1.19825839466702e-06f;

// ---- AVX2: 8 lanes; tails through a stack buffer (masked stores are slow on some CPUs). ----

NAVENV_AVX2 inline __m256 tanh8(__m256 a) {
  const __m256 x = _mm256_max_ps(_mm256_set1_ps(-kClamp), _mm256_min_ps(_mm256_set1_ps(kClamp), a));
  const __m256 mag = _mm256_and_ps(a, _mm256_castsi256_ps(_mm256_set1_epi32(0x7fffffff)));
  const __m256 tiny = _mm256_cmp_ps(mag, _mm256_set1_ps(kTiny), _CMP_LT_OS);
  const __m256 x2 = _mm256_mul_ps(x, x);
  __m256 p = _mm256_add_ps(_mm256_mul_ps(x2, _mm256_set1_ps(kA13)), _mm256_set1_ps(kA11));
  p = _mm256_add_ps(_mm256_mul_ps(x2, p), _mm256_set1_ps(kA9));
  p = _mm256_add_ps(_mm256_mul_ps(x2, p), _mm256_set1_ps(kA7));
  p = _mm256_add_ps(_mm256_mul_ps(x2, p), _mm256_set1_ps(kA5));
  p = _mm256_add_ps(_mm256_mul_ps(x2, p), _mm256_set1_ps(kA3));
  p = _mm256_add_ps(_mm256_mul_ps(x2, p), _mm256_set1_ps(kA1));
  p = _mm256_mul_ps(x, p);
  __m256 q = _mm256_add_ps(_mm256_mul_ps(x2, _mm256_set1_ps(kB6)), _mm256_set1_ps(kB4));
  q = _mm256_add_ps(_mm256_mul_ps(x2, q), _mm256_set1_ps(kB2));
  q = _mm256_add_ps(_mm256_mul_ps(x2, q), _mm256_set1_ps(kB0));
  return _mm256_blendv_ps(_mm256_div_ps(p, q), x, tiny);
}

// z[0..8) = f(z + b) with b the bias lanes, for n <= 8 values at z (and at b).
NAVENV_AVX2 inline void bias_tanh8(float* z, const float* b, int n, bool apply_tanh) {
  if (n == 8) {
    __m256 t = _mm256_add_ps(_mm256_loadu_ps(z), _mm256_loadu_ps(b));
    _mm256_storeu_ps(z, apply_tanh ? tanh8(t) : t);
    return;
  }
  float zb[8] = {}, bb[8] = {};
  std::memcpy(zb, z, sizeof(float) * static_cast<std::size_t>(n));
  std::memcpy(bb, b, sizeof(float) * static_cast<std::size_t>(n));
  bias_tanh8(zb, bb, 8, apply_tanh);
  std::memcpy(z, zb, sizeof(float) * static_cast<std::size_t>(n));
}

NAVENV_AVX2 void bias_tanh_avx2(float* z, int rows, int cols, const float* bias, bool apply_tanh) {
  if (8 % rows == 0) {  // the output layers (1 or 2 rows): the block as one vector, bias tiled
    float tiled[8];
    for (int i = 0; i < 8; ++i) tiled[i] = bias[i % rows];
    const std::ptrdiff_t n = static_cast<std::ptrdiff_t>(rows) * cols;
    for (std::ptrdiff_t i = 0; i < n; i += 8)
      bias_tanh8(z + i, tiled, static_cast<int>(std::min<std::ptrdiff_t>(8, n - i)), apply_tanh);
    return;
  }
  for (int c = 0; c < cols; ++c, z += rows)
    for (int r = 0; r < rows; r += 8)
      bias_tanh8(z + r, bias + r, std::min(8, rows - r), apply_tanh);
}

NAVENV_AVX2 void tanh_avx2(float* x, std::size_t n) {
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8) _mm256_storeu_ps(x + i, tanh8(_mm256_loadu_ps(x + i)));
  if (i < n) {
    float buf[8] = {};
    std::memcpy(buf, x + i, sizeof(float) * (n - i));
    _mm256_storeu_ps(buf, tanh8(_mm256_loadu_ps(buf)));
    std::memcpy(x + i, buf, sizeof(float) * (n - i));
  }
}

NAVENV_AVX2 inline __m256 tanh_grad8(__m256 dz, __m256 h) {
  return _mm256_mul_ps(dz, _mm256_sub_ps(_mm256_set1_ps(1.0f), _mm256_mul_ps(h, h)));
}

NAVENV_AVX2 void tanh_backward_avx2(float* dz, const float* h, std::size_t n) {
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8)
    _mm256_storeu_ps(dz + i, tanh_grad8(_mm256_loadu_ps(dz + i), _mm256_loadu_ps(h + i)));
  if (i < n) {
    float d[8] = {}, hb[8] = {};
    std::memcpy(d, dz + i, sizeof(float) * (n - i));
    std::memcpy(hb, h + i, sizeof(float) * (n - i));
    _mm256_storeu_ps(d, tanh_grad8(_mm256_loadu_ps(d), _mm256_loadu_ps(hb)));
    std::memcpy(dz + i, d, sizeof(float) * (n - i));
  }
}

// NV vectors of 8 rows at dz (leading dimension ld) summed in the order of Eigen's
// packetwise_redux_impl: p = col 0; p += (c_i + c_i+1) + (c_i+2 + c_i+3) while i < (cols - 1)
// & ~3, then the rest one column at a time; then gb + p.
template <int NV>
NAVENV_AVX2 inline void row_sums8(float* gb, const float* dz, std::ptrdiff_t ld, int cols) {
  __m256 p[NV];
#pragma GCC unroll 8
  for (int v = 0; v < NV; ++v) p[v] = _mm256_loadu_ps(dz + 8 * v);
  const int size4 = (cols - 1) & ~3;
  int i = 1;
  for (; i < size4; i += 4) {
    const float* c0 = dz + i * ld;
#pragma GCC unroll 8
    for (int v = 0; v < NV; ++v) {
      const __m256 a = _mm256_add_ps(_mm256_loadu_ps(c0 + 8 * v), _mm256_loadu_ps(c0 + ld + 8 * v));
      const __m256 b =
          _mm256_add_ps(_mm256_loadu_ps(c0 + 2 * ld + 8 * v), _mm256_loadu_ps(c0 + 3 * ld + 8 * v));
      p[v] = _mm256_add_ps(p[v], _mm256_add_ps(a, b));
    }
  }
  for (; i < cols; ++i)
#pragma GCC unroll 8
    for (int v = 0; v < NV; ++v) p[v] = _mm256_add_ps(p[v], _mm256_loadu_ps(dz + i * ld + 8 * v));
#pragma GCC unroll 8
  for (int v = 0; v < NV; ++v)
    _mm256_storeu_ps(gb + 8 * v, _mm256_add_ps(_mm256_loadu_ps(gb + 8 * v), p[v]));
}

// The same on 4 rows (a packet region's last rows when they are not a multiple of 8).
NAVENV_AVX2 inline void row_sums4(float* gb, const float* dz, std::ptrdiff_t ld, int cols) {
  __m128 p = _mm_loadu_ps(dz);
  const int size4 = (cols - 1) & ~3;
  int i = 1;
  for (; i < size4; i += 4) {
    const float* c0 = dz + i * ld;
    const __m128 a = _mm_add_ps(_mm_loadu_ps(c0), _mm_loadu_ps(c0 + ld));
    const __m128 b = _mm_add_ps(_mm_loadu_ps(c0 + 2 * ld), _mm_loadu_ps(c0 + 3 * ld));
    p = _mm_add_ps(p, _mm_add_ps(a, b));
  }
  for (; i < cols; ++i) p = _mm_add_ps(p, _mm_loadu_ps(dz + i * ld));
  _mm_storeu_ps(gb, _mm_add_ps(_mm_loadu_ps(gb), p));
}

NAVENV_AVX2 void add_row_sums_avx2(float* gb, const float* dz, int rows, int cols) {
  const PacketRows pr = eigen_packet_rows(gb, rows);
  row_sums_sequential(gb, dz, rows, cols, 0, pr.first);
  int r = pr.first;
  for (; r + 64 <= pr.last; r += 64) row_sums8<8>(gb + r, dz + r, rows, cols);
  for (; r + 8 <= pr.last; r += 8) row_sums8<1>(gb + r, dz + r, rows, cols);
  for (; r + 4 <= pr.last; r += 4) row_sums4(gb + r, dz + r, rows, cols);
  row_sums_sequential(gb, dz, rows, cols, pr.last, rows);
}

// Adam on 8 values, in the scalar loop's order of operations.
struct AdamVec8 {
  __m256 b1, omb1, b2, omb2, step, isb, eps, gs;
};
template <bool kScale>
NAVENV_AVX2 inline void adam8(float* p, const float* g, float* m, float* v, const AdamVec8& k) {
  __m256 gv = _mm256_loadu_ps(g);
  if constexpr (kScale) gv = _mm256_mul_ps(gv, k.gs);
  const __m256 mv =
      _mm256_add_ps(_mm256_mul_ps(k.b1, _mm256_loadu_ps(m)), _mm256_mul_ps(k.omb1, gv));
  const __m256 vv = _mm256_add_ps(_mm256_mul_ps(k.b2, _mm256_loadu_ps(v)),
                                  _mm256_mul_ps(_mm256_mul_ps(k.omb2, gv), gv));
  _mm256_storeu_ps(m, mv);
  _mm256_storeu_ps(v, vv);
  const __m256 den = _mm256_add_ps(_mm256_mul_ps(_mm256_sqrt_ps(vv), k.isb), k.eps);
  _mm256_storeu_ps(
      p, _mm256_sub_ps(_mm256_loadu_ps(p), _mm256_div_ps(_mm256_mul_ps(k.step, mv), den)));
}

template <bool kScale>
NAVENV_AVX2 void adam_avx2_loop(float* params, const float* grads, float* m, float* v,
                                std::size_t n, const AdamVec8& k) {
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    // As on AVX-512 (below): fetch the shared weights 16 lines ahead of the stores.
    if (i % 16 == 0 && i + 256 < n)
      _mm_prefetch(reinterpret_cast<const char*>(params + i + 256), _MM_HINT_T0);
    adam8<kScale>(params + i, grads + i, m + i, v + i, k);
  }
  if (i < n) {  // the tail through buffers; lanes past n compute on zeros and are dropped
    float pb[8] = {}, gb[8] = {}, mb[8] = {}, vb[8] = {};
    const std::size_t bytes = sizeof(float) * (n - i);
    std::memcpy(pb, params + i, bytes);
    std::memcpy(gb, grads + i, bytes);
    std::memcpy(mb, m + i, bytes);
    std::memcpy(vb, v + i, bytes);
    adam8<kScale>(pb, gb, mb, vb, k);
    std::memcpy(params + i, pb, bytes);
    std::memcpy(m + i, mb, bytes);
    std::memcpy(v + i, vb, bytes);
  }
}

NAVENV_AVX2 void adam_avx2(float* params, const float* grads, float* m, float* v, std::size_t n,
                           const AdamCoeffs<float>& c) {
  const AdamVec8 k{_mm256_set1_ps(c.b1),        _mm256_set1_ps(1.0f - c.b1),
                   _mm256_set1_ps(c.b2),        _mm256_set1_ps(1.0f - c.b2),
                   _mm256_set1_ps(c.step_size), _mm256_set1_ps(c.inv_sqrt_bc2),
                   _mm256_set1_ps(c.eps),       _mm256_set1_ps(c.grad_scale)};
  if (c.grad_scale == 1.0f)
    adam_avx2_loop<false>(params, grads, m, v, n, k);
  else
    adam_avx2_loop<true>(params, grads, m, v, n, k);
}

// ---- AVX-512: 16 lanes; tails with masked loads and stores. ----

// The all-lanes masked forms of min, max and sqrt: the same instructions, without GCC 12's
// false maybe-uninitialized warning on the unmasked ones (GCC bug 105593).
NAVENV_AVX512 inline __m512 min16(__m512 a, __m512 b) { return _mm512_maskz_min_ps(0xffff, a, b); }
NAVENV_AVX512 inline __m512 max16(__m512 a, __m512 b) { return _mm512_maskz_max_ps(0xffff, a, b); }
NAVENV_AVX512 inline __m512 sqrt16(__m512 a) { return _mm512_maskz_sqrt_ps(0xffff, a); }

NAVENV_AVX512 inline __m512 tanh16(__m512 a) {
  const __m512 x = max16(_mm512_set1_ps(-kClamp), min16(_mm512_set1_ps(kClamp), a));
  const __mmask16 tiny = _mm512_cmp_ps_mask(_mm512_abs_ps(a), _mm512_set1_ps(kTiny), _CMP_LT_OS);
  const __m512 x2 = _mm512_mul_ps(x, x);
  __m512 p = _mm512_add_ps(_mm512_mul_ps(x2, _mm512_set1_ps(kA13)), _mm512_set1_ps(kA11));
  p = _mm512_add_ps(_mm512_mul_ps(x2, p), _mm512_set1_ps(kA9));
  p = _mm512_add_ps(_mm512_mul_ps(x2, p), _mm512_set1_ps(kA7));
  p = _mm512_add_ps(_mm512_mul_ps(x2, p), _mm512_set1_ps(kA5));
  p = _mm512_add_ps(_mm512_mul_ps(x2, p), _mm512_set1_ps(kA3));
  p = _mm512_add_ps(_mm512_mul_ps(x2, p), _mm512_set1_ps(kA1));
  p = _mm512_mul_ps(x, p);
  __m512 q = _mm512_add_ps(_mm512_mul_ps(x2, _mm512_set1_ps(kB6)), _mm512_set1_ps(kB4));
  q = _mm512_add_ps(_mm512_mul_ps(x2, q), _mm512_set1_ps(kB2));
  q = _mm512_add_ps(_mm512_mul_ps(x2, q), _mm512_set1_ps(kB0));
  return _mm512_mask_blend_ps(tiny, _mm512_div_ps(p, q), x);
}

NAVENV_AVX512 inline __mmask16 first_lanes(std::ptrdiff_t n) {
  return n >= 16 ? __mmask16(0xffff) : static_cast<__mmask16>((1u << n) - 1u);
}

NAVENV_AVX512 void bias_tanh_avx512(float* z, int rows, int cols, const float* bias,
                                    bool apply_tanh) {
  if (16 % rows == 0) {  // the output layers (1 or 2 rows): the block as one vector, bias tiled
    float tiled[16];
    for (int i = 0; i < 16; ++i) tiled[i] = bias[i % rows];
    const __m512 b = _mm512_loadu_ps(tiled);
    const std::ptrdiff_t n = static_cast<std::ptrdiff_t>(rows) * cols;
    for (std::ptrdiff_t i = 0; i < n; i += 16) {
      const __mmask16 k = first_lanes(n - i);
      __m512 t = _mm512_add_ps(_mm512_maskz_loadu_ps(k, z + i), b);
      if (apply_tanh) t = tanh16(t);
      _mm512_mask_storeu_ps(z + i, k, t);
    }
    return;
  }
  for (int c = 0; c < cols; ++c, z += rows)
    for (int r = 0; r < rows; r += 16) {
      const __mmask16 k = first_lanes(rows - r);
      __m512 t = _mm512_add_ps(_mm512_maskz_loadu_ps(k, z + r), _mm512_maskz_loadu_ps(k, bias + r));
      if (apply_tanh) t = tanh16(t);
      _mm512_mask_storeu_ps(z + r, k, t);
    }
}

NAVENV_AVX512 void tanh_avx512(float* x, std::size_t n) {
  for (std::size_t i = 0; i < n; i += 16) {
    const __mmask16 k = first_lanes(static_cast<std::ptrdiff_t>(n - i));
    _mm512_mask_storeu_ps(x + i, k, tanh16(_mm512_maskz_loadu_ps(k, x + i)));
  }
}

NAVENV_AVX512 void tanh_backward_avx512(float* dz, const float* h, std::size_t n) {
  const __m512 one = _mm512_set1_ps(1.0f);
  for (std::size_t i = 0; i < n; i += 16) {
    const __mmask16 k = first_lanes(static_cast<std::ptrdiff_t>(n - i));
    const __m512 hv = _mm512_maskz_loadu_ps(k, h + i);
    const __m512 d =
        _mm512_mul_ps(_mm512_maskz_loadu_ps(k, dz + i), _mm512_sub_ps(one, _mm512_mul_ps(hv, hv)));
    _mm512_mask_storeu_ps(dz + i, k, d);
  }
}

// row_sums8's order on NV vectors of 16 rows, the last one masked to `last` lanes.
template <int NV>
NAVENV_AVX512 inline void row_sums16(float* gb, const float* dz, std::ptrdiff_t ld, int cols,
                                     __mmask16 last) {
  __mmask16 k[NV];
#pragma GCC unroll 4
  for (int v = 0; v < NV; ++v) k[v] = v == NV - 1 ? last : __mmask16(0xffff);
  __m512 p[NV];
#pragma GCC unroll 4
  for (int v = 0; v < NV; ++v) p[v] = _mm512_maskz_loadu_ps(k[v], dz + 16 * v);
  const int size4 = (cols - 1) & ~3;
  int i = 1;
  for (; i < size4; i += 4) {
    const float* c0 = dz + i * ld;
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) {
      const float* cv = c0 + 16 * v;
      const __m512 a =
          _mm512_add_ps(_mm512_maskz_loadu_ps(k[v], cv), _mm512_maskz_loadu_ps(k[v], cv + ld));
      const __m512 b = _mm512_add_ps(_mm512_maskz_loadu_ps(k[v], cv + 2 * ld),
                                     _mm512_maskz_loadu_ps(k[v], cv + 3 * ld));
      p[v] = _mm512_add_ps(p[v], _mm512_add_ps(a, b));
    }
  }
  for (; i < cols; ++i)
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v)
      p[v] = _mm512_add_ps(p[v], _mm512_maskz_loadu_ps(k[v], dz + i * ld + 16 * v));
#pragma GCC unroll 4
  for (int v = 0; v < NV; ++v)
    _mm512_mask_storeu_ps(gb + 16 * v, k[v],
                          _mm512_add_ps(_mm512_maskz_loadu_ps(k[v], gb + 16 * v), p[v]));
}

NAVENV_AVX512 void add_row_sums_avx512(float* gb, const float* dz, int rows, int cols) {
  const PacketRows pr = eigen_packet_rows(gb, rows);
  row_sums_sequential(gb, dz, rows, cols, 0, pr.first);
  int r = pr.first;
  for (; r + 64 <= pr.last; r += 64) row_sums16<4>(gb + r, dz + r, rows, cols, 0xffff);
  for (; r < pr.last; r += 16) row_sums16<1>(gb + r, dz + r, rows, cols, first_lanes(pr.last - r));
  row_sums_sequential(gb, dz, rows, cols, pr.last, rows);
}

struct AdamVec16 {
  __m512 b1, omb1, b2, omb2, step, isb, eps, gs;
};
template <bool kScale>
NAVENV_AVX512 void adam_avx512_loop(float* params, const float* grads, float* m, float* v,
                                    std::size_t n, const AdamVec16& k) {
  for (std::size_t i = 0; i < n; i += 16) {
    const __mmask16 l = first_lanes(static_cast<std::ptrdiff_t>(n - i));
    // The other update thread read these weights in the forward pass: ask for the lines with
    // write intent 16 lines ahead, or each store waits for its invalidation (2 threads, 64x64:
    // the step took 25 us per minibatch instead of 2, and 0.89 of the update's rate).
    if (i + 256 < n) __asm__ volatile("prefetchw %0" : : "m"(params[i + 256]));
    __m512 g = _mm512_maskz_loadu_ps(l, grads + i);
    if constexpr (kScale) g = _mm512_mul_ps(g, k.gs);
    const __m512 mv = _mm512_add_ps(_mm512_mul_ps(k.b1, _mm512_maskz_loadu_ps(l, m + i)),
                                    _mm512_mul_ps(k.omb1, g));
    const __m512 vv = _mm512_add_ps(_mm512_mul_ps(k.b2, _mm512_maskz_loadu_ps(l, v + i)),
                                    _mm512_mul_ps(_mm512_mul_ps(k.omb2, g), g));
    _mm512_mask_storeu_ps(m + i, l, mv);
    _mm512_mask_storeu_ps(v + i, l, vv);
    const __m512 den = _mm512_add_ps(_mm512_mul_ps(sqrt16(vv), k.isb), k.eps);
    const __m512 step = _mm512_div_ps(_mm512_mul_ps(k.step, mv), den);
    _mm512_mask_storeu_ps(params + i, l, _mm512_sub_ps(_mm512_maskz_loadu_ps(l, params + i), step));
  }
}

NAVENV_AVX512 void adam_avx512(float* params, const float* grads, float* m, float* v, std::size_t n,
                               const AdamCoeffs<float>& c) {
  const AdamVec16 k{_mm512_set1_ps(c.b1),        _mm512_set1_ps(1.0f - c.b1),
                    _mm512_set1_ps(c.b2),        _mm512_set1_ps(1.0f - c.b2),
                    _mm512_set1_ps(c.step_size), _mm512_set1_ps(c.inv_sqrt_bc2),
                    _mm512_set1_ps(c.eps),       _mm512_set1_ps(c.grad_scale)};
  if (c.grad_scale == 1.0f)
    adam_avx512_loop<false>(params, grads, m, v, n, k);
  else
    adam_avx512_loop<true>(params, grads, m, v, n, k);
}

bool cpu_has_avx2() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2");
}
bool cpu_has_avx512() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
         __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl");
}
#endif  // NAVENV_ELEM_X86

}  // namespace

bool supported(Isa isa) {
  switch (isa) {
    case Isa::generic: return true;
#ifdef NAVENV_ELEM_X86
    case Isa::avx2: return cpu_has_avx2();
    case Isa::avx512: return cpu_has_avx512();
#else
    default: return false;
#endif
  }
  return false;
}

// The entry points: the generic path unless an x86 build is asked for a vector one.
void bias_tanh(Isa isa, float* z, int rows, int cols, const float* bias, bool apply_tanh) {
  assert(supported(isa) && rows >= 1 && cols >= 0);
#ifdef NAVENV_ELEM_X86
  if (isa == Isa::avx512) return bias_tanh_avx512(z, rows, cols, bias, apply_tanh);
  if (isa == Isa::avx2) return bias_tanh_avx2(z, rows, cols, bias, apply_tanh);
#endif
  (void)isa;
  bias_tanh_generic(z, rows, cols, bias, apply_tanh);
}

void tanh_backward(Isa isa, float* dz, const float* h, std::size_t n) {
  assert(supported(isa));
#ifdef NAVENV_ELEM_X86
  if (isa == Isa::avx512) return tanh_backward_avx512(dz, h, n);
  if (isa == Isa::avx2) return tanh_backward_avx2(dz, h, n);
#endif
  (void)isa;
  tanh_backward_generic(dz, h, n);
}

void add_row_sums(Isa isa, float* gb, const float* dz, int rows, int cols) {
  assert(supported(isa) && rows >= 0);
#ifdef NAVENV_ELEM_X86
  if (cols >= 1) {  // (Eigen adds an empty sum, +0: left to it)
    if (isa == Isa::avx512) return add_row_sums_avx512(gb, dz, rows, cols);
    if (isa == Isa::avx2) return add_row_sums_avx2(gb, dz, rows, cols);
  }
#endif
  (void)isa;
  add_row_sums_generic(gb, dz, rows, cols);
}

void adam_update(Isa isa, float* params, const float* grads, float* m, float* v, std::size_t n,
                 const AdamCoeffs<float>& c) {
  assert(supported(isa));
#ifdef NAVENV_ELEM_X86
  if (isa == Isa::avx512) return adam_avx512(params, grads, m, v, n, c);
  if (isa == Isa::avx2) return adam_avx2(params, grads, m, v, n, c);
#endif
  (void)isa;
  adam_loop(params, grads, m, v, n, c);
}

void tanh_inplace(Isa isa, float* x, std::size_t n) {
  assert(supported(isa));
#ifdef NAVENV_ELEM_X86
  if (isa == Isa::avx512) return tanh_avx512(x, n);
  if (isa == Isa::avx2) return tanh_avx2(x, n);
#endif
  (void)isa;
  tanh_generic(x, n);
}

void bias_tanh(float* z, int rows, int cols, const float* bias, bool apply_tanh) {
  bias_tanh(gemm::isa(), z, rows, cols, bias, apply_tanh);
}
void tanh_backward(float* dz, const float* h, std::size_t n) {
  tanh_backward(gemm::isa(), dz, h, n);
}
void add_row_sums(float* gb, const float* dz, int rows, int cols) {
  add_row_sums(gemm::isa(), gb, dz, rows, cols);
}
void adam_update(float* params, const float* grads, float* m, float* v, std::size_t n,
                 const AdamCoeffs<float>& c) {
  adam_update(gemm::isa(), params, grads, m, v, n, c);
}
void adam_update(double* params, const double* grads, double* m, double* v, std::size_t n,
                 const AdamCoeffs<double>& c) {
  adam_loop(params, grads, m, v, n, c);
}

}  // namespace navenv::agent::elementwise
