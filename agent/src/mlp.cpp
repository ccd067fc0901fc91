#include "navenv/agent/mlp.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <stdexcept>

#include <Eigen/QR>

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
  const auto mb = static_cast<std::size_t>(max_batch);
  acts_.resize(sizes_.size());
  int widest = 0;
  for (std::size_t l = 0; l < sizes_.size(); ++l) {
    acts_[l].assign(static_cast<std::size_t>(sizes_[l]) * mb, T(0));
    widest = std::max(widest, sizes_[l]);
  }
  delta_a_.assign(static_cast<std::size_t>(widest) * mb, T(0));
  delta_b_.assign(static_cast<std::size_t>(widest) * mb, T(0));
  col_.setZero((widest + 15) / 16 * 16);
  batch_ = 0;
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
typename Mlp<T>::ConstMap Mlp<T>::forward(const T* x, int batch) {
  assert(batch >= 1 && batch <= max_batch_);
  batch_ = batch;
  std::copy(x, x + static_cast<std::ptrdiff_t>(in_dim()) * batch, acts_[0].data());
  const int L = num_layers();
  // One matrix-vector product per sample into an aligned, packet-padded scratch column: a
  // sample's output is then bit-identical whatever the batch size or its position in the batch
  // (a batched GEMM or an unaligned tanh tail is not), so the PPO ratio is exactly 1 before the
  // first update and inference matches training.
  for (int l = 0; l < L; ++l) {
    ConstMap a(acts_[l].data(), sizes_[l], batch);
    Map z(acts_[l + 1].data(), sizes_[l + 1], batch);
    const auto w = weight(l);
    const auto b = bias(l).col(0);
    const int out = sizes_[l + 1];
    for (int j = 0; j < batch; ++j) {
      col_.head(out).noalias() = w * a.col(j);
      col_.head(out) += b;
      if (l < L - 1) col_ = col_.array().tanh().matrix();
      z.col(j) = col_.head(out);
    }
  }
  return {acts_[L].data(), out_dim(), batch};
}

template <class T>
void Mlp<T>::backward(const T* dy, T* dx) {
  assert(batch_ >= 1);
  const int L = num_layers();
  T* cur = delta_a_.data();
  T* nxt = delta_b_.data();
  std::copy(dy, dy + static_cast<std::ptrdiff_t>(out_dim()) * batch_, cur);
  for (int l = L - 1; l >= 0; --l) {
    Map dz(cur, sizes_[l + 1], batch_);
    if (l < L - 1) {  // cur holds dL/d(tanh output); through tanh' = 1 - h^2
      ConstMap h(acts_[l + 1].data(), sizes_[l + 1], batch_);
      dz.array() *= (T(1) - h.array().square());
    }
    ConstMap a(acts_[l].data(), sizes_[l], batch_);
    Map gw(grads_.data() + w_off_[l], sizes_[l + 1], sizes_[l]);
    Map gb(grads_.data() + b_off_[l], sizes_[l + 1], 1);
    gw.noalias() += dz * a.transpose();
    gb.col(0).noalias() += dz.rowwise().sum();
    if (l > 0) {
      Map da(nxt, sizes_[l], batch_);
      da.noalias() = weight(l).transpose() * dz;
      std::swap(cur, nxt);
    } else if (dx != nullptr) {
      Map da(dx, sizes_[0], batch_);
      da.noalias() = weight(0).transpose() * dz;
    }
  }
}

template <class T>
void Mlp<T>::zero_grad() {
  std::fill(grads_.begin(), grads_.end(), T(0));
}

template <class T>
void Adam<T>::step(std::span<T> params, std::span<const T> grads, double lr) {
  assert(params.size() == m.size() && grads.size() == m.size());
  ++t;
  const double bc1 = 1.0 - std::pow(beta1, static_cast<double>(t));
  const double bc2 = 1.0 - std::pow(beta2, static_cast<double>(t));
  const T b1 = static_cast<T>(beta1), b2 = static_cast<T>(beta2);
  const T step_size = static_cast<T>(lr / bc1);
  const T inv_sqrt_bc2 = static_cast<T>(1.0 / std::sqrt(bc2));
  const T e = static_cast<T>(eps);
  for (std::size_t i = 0; i < params.size(); ++i) {
    const T g = grads[i];
    m[i] = b1 * m[i] + (T(1) - b1) * g;
    v[i] = b2 * v[i] + (T(1) - b2) * g * g;
    params[i] -= step_size * m[i] / (std::sqrt(v[i]) * inv_sqrt_bc2 + e);
  }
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
    const T s = static_cast<T>(max_norm / (n + 1e-6));
    for (T& x : g) x *= s;
  }
  return n;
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
