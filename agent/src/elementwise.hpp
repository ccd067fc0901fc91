#pragma once
// The float passes of the MLP update outside the matrix products: bias + tanh (forward), the
// tanh derivative and the bias gradient (backward), and the Adam step. Each runs on the
// instruction set of gemm::isa() (read once per call) and gives the bytes of the portable code
// (the Eigen expressions Mlp used before, on baseline x86-64) on every one of them: the vector
// paths repeat its operations lane for lane, without FMA, and tanh is Eigen's own rational
// approximation. A run's bytes therefore depend on the matrix kernel only, not on these.

#include <cstddef>

#include "gemm.hpp"

namespace navenv::agent::elementwise {

using gemm::Isa;

/// True when this CPU can run `isa`'s passes (generic everywhere).
bool supported(Isa isa);

/// z(r, c) = z(r, c) + bias[r], then tanh when apply_tanh, over the column-major rows x cols
/// block at z (leading dimension rows), in place.
void bias_tanh(float* z, int rows, int cols, const float* bias, bool apply_tanh);
/// dz[i] *= 1 - h[i]^2: through tanh' from the tanh outputs h.
void tanh_backward(float* dz, const float* h, std::size_t n);
/// gb[r] += sum over c of dz(r, c), dz column-major rows x cols (leading dimension rows), in
/// Eigen's order for `gb += dz.rowwise().sum()`: that order depends on gb's address (the rows
/// before its first 16-byte boundary and after the last whole packet are summed one at a time,
/// the others four columns at a time; Eigen/src/Core/PartialReduxEvaluator.h).
void add_row_sums(float* gb, const float* dz, int rows, int cols);

/// The constants of one Adam step, as Adam<T>::update computes them.
template <class T>
struct AdamCoeffs {
  T b1, b2, step_size, inv_sqrt_bc2, eps, grad_scale;
};
/// Over n values: g = grads * grad_scale (unless it is 1), m = b1 m + (1 - b1) g,
/// v = b2 v + (1 - b2) g g, params -= step_size m / (sqrt(v) inv_sqrt_bc2 + eps).
void adam_update(float* params, const float* grads, float* m, float* v, std::size_t n,
                 const AdamCoeffs<float>& c);
/// The same in double: always the portable loop.
void adam_update(double* params, const double* grads, double* m, double* v, std::size_t n,
                 const AdamCoeffs<double>& c);

/// The passes on a given instruction set, which supported() must accept: for tests and
/// benchmarks. tanh_inplace() is x = tanh(x) alone (the exhaustive check of the vector tanh).
void bias_tanh(Isa isa, float* z, int rows, int cols, const float* bias, bool apply_tanh);
void tanh_backward(Isa isa, float* dz, const float* h, std::size_t n);
void add_row_sums(Isa isa, float* gb, const float* dz, int rows, int cols);
void adam_update(Isa isa, float* params, const float* grads, float* m, float* v, std::size_t n,
                 const AdamCoeffs<float>& c);
void tanh_inplace(Isa isa, float* x, std::size_t n);

}  // namespace navenv::agent::elementwise
