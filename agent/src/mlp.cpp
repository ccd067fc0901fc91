#include "navenv/agent/mlp.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <stdexcept>
#include <string>
#include <type_traits>

#include <Eigen/QR>

#include "elementwise.hpp"
#include "gemm.hpp"

namespace navenv::agent {

template <class T>
Mlp<T>::Mlp(std::vector<int> sizes, int max_batch, int extra) : sizes_(std::move(sizes)) {
  if (sizes_.size() < 2) throw std::invalid_argument("Mlp: needs at least input and output sizes");
  for (int s : sizes_)
    if (s < 1) throw std::invalid_argument("Mlp: layer sizes must be >= 1");
  std::size_t off = 0;
  for (int l = 0; l < num_layers(); ++l) {
    w_off_.push_back(off);
    off += static_cast<std::size_t>(sizes_[l + 1]) * static_cast<std::size_t>(sizes_[l]);
    b_off_.push_back(off);
    off += static_cast<std::size_t>(sizes_[l + 1]);
  }
  n_net_ = off;
  params_.assign(off + static_cast<std::size_t>(extra), T(0));
  grads_.assign(params_.size(), T(0));
  set_max_batch(max_batch);
}

template <class T>
void Mlp<T>::set_max_batch(int max_batch) {
  if (max_batch < 1) throw std::invalid_argument("Mlp: max_batch must be >= 1");
  max_batch_ = max_batch;
  ws_ = make_workspace(max_batch);
}

template <class T>
typename Mlp<T>::Workspace Mlp<T>::make_workspace(int max_batch) const {
  if (max_batch < 1) throw std::invalid_argument("Mlp: max_batch must be >= 1");
  Workspace ws;
  ws.max_batch = max_batch;
  const auto mb = static_cast<std::size_t>(max_batch);
  ws.acts.resize(sizes_.size());
  int widest = 0;
  std::size_t xp = 0, yp = 0;
  for (std::size_t l = 0; l < sizes_.size(); ++l) {
    ws.acts[l].assign(static_cast<std::size_t>(sizes_[l]) * mb, T(0));
    widest = std::max(widest, sizes_[l]);
    if (l + 1 == sizes_.size()) break;
    const int in = sizes_[l], out = sizes_[l + 1];
    // forward: W a; backward: dz a^T and W^T dz.
    xp = std::max({xp, gemm::x_pack_size(out, in), gemm::x_pack_size(out, max_batch),
                   gemm::x_pack_size(in, out)});
    yp = std::max({yp, gemm::y_pack_size(max_batch, in), gemm::y_pack_size(in, max_batch),
                   gemm::y_pack_size(max_batch, out)});
  }
  ws.delta_a.assign(static_cast<std::size_t>(widest) * mb, T(0));
  ws.delta_b.assign(static_cast<std::size_t>(widest) * mb, T(0));
  ws.xpack.assign(xp, T(0));
  ws.ypack.assign(yp, T(0));
  if constexpr (!std::is_same_v<T, float>) ws.col.setZero((widest + 15) / 16 * 16);
  return ws;
}

template <class T>
void Mlp<T>::init_orthogonal(navenv::Rng& rng, double hidden_gain, double out_gain) {
  using MatD = Eigen::MatrixXd;
  for (int l = 0; l < num_layers(); ++l) {
    const int rows = sizes_[l + 1], cols = sizes_[l];
    const int big = std::max(rows, cols), small = std::min(rows, cols);
    MatD g(big, small);
    for (int c = 0; c < small; ++c)
      for (int r = 0; r < big; ++r) g(r, c) = rng.normal();
    Eigen::HouseholderQR<MatD> qr(g);
    MatD q = qr.householderQ() * MatD::Identity(big, small);
    // Sign fix so the result is uniformly distributed over orthogonal matrices.
    const MatD rmat = qr.matrixQR().topRows(small).template triangularView<Eigen::Upper>();
    for (int c = 0; c < small; ++c)
      if (rmat(c, c) < 0) q.col(c) *= -1.0;
    const double gain = (l == num_layers() - 1) ? out_gain : hidden_gain;
    const MatD w = rows >= cols ? MatD(q) : MatD(q.transpose());
    weight(l) = (gain * w).template cast<T>();
    bias(l).setZero();
  }
}

template <class T>
typename Mlp<T>::ConstMap Mlp<T>::forward(Workspace& ws, const T* x, int batch) const {
  assert(batch >= 1 && batch <= ws.max_batch);
  ws.batch = batch;
  std::copy(x, x + static_cast<std::ptrdiff_t>(in_dim()) * batch, ws.acts[0].data());
  const int L = num_layers();
  for (int l = 0; l < L; ++l) {
    const int in = sizes_[l], out = sizes_[l + 1];
    T* z = ws.acts[l + 1].data();
    gemm::gemm<T>(out, batch, in, {params_.data() + w_off_[l], 1, out}, {ws.acts[l].data(), in, 1},
                  z, out, false, ws.xpack.data(), ws.ypack.data());
    if constexpr (std::is_same_v<T, float>) {
      // In place over the block: the vector tanh gives each element the bits of Eigen's packet
      // tanh wherever it sits (elementwise.cpp), so the scratch column below is not needed.
      elementwise::bias_tanh(z, out, batch, params_.data() + b_off_[l], l < L - 1);
    } else {
      // Bias and tanh per column in an aligned, packet-padded scratch column: a sample's output
      // is then bit-identical whatever the batch size or its position in it (an unaligned tanh
      // tail is not).
      const auto b = bias(l).col(0);
      for (int j = 0; j < batch; ++j) {
        Map zj(z + static_cast<std::ptrdiff_t>(j) * out, out, 1);
        ws.col.head(out) = zj.col(0) + b;
        if (l < L - 1) ws.col = ws.col.array().tanh().matrix();
        zj.col(0) = ws.col.head(out);
      }
    }
  }
  return {ws.acts[L].data(), out_dim(), batch};
}

template <class T>
void Mlp<T>::backward(Workspace& ws, const T* dy, std::span<T> grads, T* dx) const {
  assert(ws.batch >= 1 && grads.size() == params_.size());
  const int L = num_layers(), B = ws.batch;
  T* cur = ws.delta_a.data();
  T* nxt = ws.delta_b.data();
  std::copy(dy, dy + static_cast<std::ptrdiff_t>(out_dim()) * B, cur);
  for (int l = L - 1; l >= 0; --l) {
    const int in = sizes_[l], out = sizes_[l + 1];
    if (l < L - 1) {  // cur holds dL/d(tanh output); through tanh' = 1 - h^2
      if constexpr (std::is_same_v<T, float>) {
        elementwise::tanh_backward(cur, ws.acts[l + 1].data(),
                                   static_cast<std::size_t>(out) * static_cast<std::size_t>(B));
      } else {
        Map dz(cur, out, B);
        ConstMap h(ws.acts[l + 1].data(), out, B);
        dz.array() *= (T(1) - h.array().square());
      }
    }
    const T* a = ws.acts[l].data();
    // dW += dz a^T (summed over the batch), db += row sums of dz.
    gemm::gemm<T>(out, in, B, {cur, 1, out}, {a, 1, in}, grads.data() + w_off_[l], out, true,
                  ws.xpack.data(), ws.ypack.data());
    if constexpr (std::is_same_v<T, float>) {
      elementwise::add_row_sums(grads.data() + b_off_[l], cur, out, B);
    } else {
      Map gb(grads.data() + b_off_[l], out, 1);
      gb.col(0).noalias() += Map(cur, out, B).rowwise().sum();
    }
    T* da = l > 0 ? nxt : dx;
    if (da != nullptr)  // dL/da = W^T dz
      gemm::gemm<T>(in, B, out, {params_.data() + w_off_[l], out, 1}, {cur, out, 1}, da, in, false,
                    ws.xpack.data(), ws.ypack.data());
    if (l > 0) std::swap(cur, nxt);
  }
}

template <class T>
void Mlp<T>::zero_grad() {
  std::fill(grads_.begin(), grads_.end(), T(0));
}

template <class T>
void Adam<T>::step(std::span<T> params, std::span<const T> grads, double lr) {
  begin_step();
  update(params, grads, lr, 0, params.size());
}

template <class T>
void Adam<T>::update(std::span<T> params, std::span<const T> grads, double lr, std::size_t first,
                     std::size_t last, T grad_scale) {
  assert(params.size() == m.size() && grads.size() == m.size() && t >= 1);
  assert(first <= last && last <= params.size());
  const double bc1 = 1.0 - std::pow(beta1, static_cast<double>(t));
  const double bc2 = 1.0 - std::pow(beta2, static_cast<double>(t));
  const T b1 = static_cast<T>(beta1), b2 = static_cast<T>(beta2);
  const T step_size = static_cast<T>(lr / bc1);
  const T inv_sqrt_bc2 = static_cast<T>(1.0 / std::sqrt(bc2));
  const T e = static_cast<T>(eps);
  // float on the vector paths, double on the scalar loop (elementwise.cpp).
  elementwise::adam_update(
      params.data() + first, grads.data() + first, m.data() + first, v.data() + first, last - first,
      elementwise::AdamCoeffs<T>{b1, b2, step_size, inv_sqrt_bc2, e, grad_scale});
}

template <class T>
double grad_norm(std::span<const T> g) {
  double s = 0;
  for (T x : g) s += static_cast<double>(x) * static_cast<double>(x);
  return std::sqrt(s);
}

template <class T>
double clip_grad_norm(std::span<T> g, double max_norm) {
  const double n = grad_norm<T>(g);
  if (max_norm > 0 && n > max_norm) {
    const T s = static_cast<T>(clip_scale(n, max_norm));
    for (T& x : g) x *= s;
  }
  return n;
}

const char* mlp_kernel() { return gemm::kernel_name(); }
double mlp_kernel_peak_flops(double seconds, const char* kernel) {
  const std::string k = kernel != nullptr ? kernel : gemm::kernel_name();
  if (k == "avx512") return gemm::peak_flops(seconds, gemm::Isa::avx512);
  if (k == "avx2-fma") return gemm::peak_flops(seconds, gemm::Isa::avx2);
  if (k == "generic") return gemm::peak_flops(seconds, gemm::Isa::generic);
  throw std::invalid_argument("mlp_kernel_peak_flops: unknown kernel " + k);
}

template class Mlp<float>;
template class Mlp<double>;
template struct Adam<float>;
template struct Adam<double>;
template double grad_norm<float>(std::span<const float>);
template double grad_norm<double>(std::span<const double>);
template double clip_grad_norm<float>(std::span<float>, double);
template double clip_grad_norm<double>(std::span<double>, double);

}  // namespace navenv::agent
