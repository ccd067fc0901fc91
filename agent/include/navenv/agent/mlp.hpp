#pragma once
/// @file mlp.hpp
/// The one network type of the learner: a multilayer perceptron with tanh hidden layers and a
/// linear output, used for the policy mean and for the reward and cost critics. Parameters and
/// gradients live in two flat buffers (so Adam and the gradient-norm clip see one vector); all
/// activations live in a workspace sized once for `max_batch` columns, so forward/backward never
/// allocate. Data is column-major: one sample per column. The products run on the kernels of
/// gemm.hpp (AVX2 + FMA when the CPU has them): a sample's output is bit-identical in any batch.

#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "navenv/util/rng.hpp"

namespace navenv::agent {

template <class T>
class Mlp {
 public:
  using Matrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;
  using Map = Eigen::Map<Matrix>;
  using ConstMap = Eigen::Map<const Matrix>;

  /// `sizes` = {in, hidden..., out} (at least two entries). `extra` trailing parameters are
  /// appended to the flat buffers for the owner (the policy's log-std); the MLP never reads them.
  Mlp(std::vector<int> sizes, int max_batch, int extra = 0);

  /// Orthogonal weights (gain `hidden_gain` on hidden layers, `out_gain` on the output), zero
  /// biases, as CleanRL's layer_init.
  void init_orthogonal(navenv::Rng& rng, double hidden_gain, double out_gain);

  int in_dim() const { return sizes_.front(); }
  int out_dim() const { return sizes_.back(); }
  const std::vector<int>& sizes() const { return sizes_; }
  int max_batch() const { return max_batch_; }
  /// Resizes the workspace (allocates: call outside step loops).
  void set_max_batch(int max_batch);

  /// Activations and scratch of one forward/backward of up to max_batch columns. Forward and
  /// backward only read the parameters, so two threads may run one network at once, each with
  /// its own workspace and gradient buffer.
  struct Workspace {
    int max_batch = 0;
    int batch = 0;                            // columns of the last forward
    std::vector<std::vector<T>> acts;         // acts[0] = input copy, acts[l] = output of layer l
    std::vector<T> delta_a, delta_b;          // backward ping-pong, widest layer x max_batch
    std::vector<T> xpack, ypack;              // the kernels' packed operands
    Eigen::Matrix<T, Eigen::Dynamic, 1> col;  // aligned scratch column (double only), padded to 16
  };
  /// A workspace for up to max_batch columns (allocates).
  Workspace make_workspace(int max_batch) const;

  /// Forward of `batch` <= max_batch columns of x (in_dim x batch, contiguous). Keeps the
  /// activations for backward; returns a view of the output (out_dim x batch) valid until the next
  /// call.
  ConstMap forward(const T* x, int batch) { return forward(ws_, x, batch); }
  /// Backward of the last forward from dL/dy (out_dim x batch). Adds to grads(); writes
  /// dL/dx (in_dim x batch) to dx when it is not null.
  void backward(const T* dy, T* dx = nullptr) { backward(ws_, dy, grads_, dx); }
  /// The same on a workspace of the caller's; backward adds to `grads` (params().size() values).
  ConstMap forward(Workspace& ws, const T* x, int batch) const;
  void backward(Workspace& ws, const T* dy, std::span<T> grads, T* dx = nullptr) const;

  std::span<T> params() { return params_; }
  std::span<const T> params() const { return params_; }
  std::span<T> grads() { return grads_; }
  std::span<T> extra() { return {params_.data() + n_net_, params_.size() - n_net_}; }
  std::span<const T> extra() const { return {params_.data() + n_net_, params_.size() - n_net_}; }
  std::span<T> extra_grads() { return {grads_.data() + n_net_, grads_.size() - n_net_}; }
  void zero_grad();

  /// Weight (out x in) and bias of layer l, views into params() / grads().
  Map weight(int l) { return {params_.data() + w_off_[l], sizes_[l + 1], sizes_[l]}; }
  Map bias(int l) { return {params_.data() + b_off_[l], sizes_[l + 1], 1}; }
  ConstMap weight(int l) const { return {params_.data() + w_off_[l], sizes_[l + 1], sizes_[l]}; }
  ConstMap bias(int l) const { return {params_.data() + b_off_[l], sizes_[l + 1], 1}; }
  int num_layers() const { return static_cast<int>(sizes_.size()) - 1; }

 private:
  std::vector<int> sizes_;
  int max_batch_ = 0;
  std::size_t n_net_ = 0;
  std::vector<std::size_t> w_off_, b_off_;
  std::vector<T> params_, grads_;
  Workspace ws_;  // of forward(x, batch) and backward(dy, dx)
};

/// Adam (Kingma & Ba) over one flat parameter vector, with its state (saved in checkpoints).
template <class T>
struct Adam {
  explicit Adam(std::size_t n = 0, double b1 = 0.9, double b2 = 0.999, double e = 1e-5)
      : beta1(b1), beta2(b2), eps(e), m(n, T(0)), v(n, T(0)) {}
  /// One step with learning rate lr; params and grads have the size given at construction.
  void step(std::span<T> params, std::span<const T> grads, double lr);
  /// The same step in parts: begin_step() once, then update() over disjoint ranges [first,
  /// last) that cover the vector (from any threads), with grads scaled by grad_scale first.
  /// Gives step()'s bytes when grad_scale is 1.
  void begin_step() { ++t; }
  void update(std::span<T> params, std::span<const T> grads, double lr, std::size_t first,
              std::size_t last, T grad_scale = T(1));

  double beta1, beta2, eps;
  std::vector<T> m, v;
  std::int64_t t = 0;
};

/// L2 norm of a gradient vector, accumulated in double.
template <class T>
double grad_norm(std::span<const T> g);
/// The factor that brings a gradient of L2 norm `norm` to at most max_norm: 1 when it is within
/// the bound or max_norm <= 0, else max_norm / (norm + 1e-6).
inline double clip_scale(double norm, double max_norm) {
  return max_norm > 0 && norm > max_norm ? max_norm / (norm + 1e-6) : 1.0;
}
/// Scales g so its L2 norm is at most max_norm (no-op if max_norm <= 0). Returns the norm before.
template <class T>
double clip_grad_norm(std::span<T> g, double max_norm);

/// The matrix kernel the float networks run on: "avx512" when cpuid reports AVX-512 (F, VL, DQ,
/// BW), else "avx2-fma" with AVX2 and FMA, else "generic" (forced with NAVENV_KERNEL). avx512 and
/// avx2-fma give the same bytes; generic rounds differently.
const char* mlp_kernel();
/// Single-precision FLOP/s of one thread doing only the multiply-adds of `kernel` (the one in use
/// when null: "avx512", "avx2-fma" or "generic") from registers for about `seconds`: the peak the
/// learner's rate is measured against. 0 when this CPU cannot run that kernel.
double mlp_kernel_peak_flops(double seconds, const char* kernel = nullptr);

extern template class Mlp<float>;
extern template class Mlp<double>;
extern template struct Adam<float>;
extern template struct Adam<double>;

}  // namespace navenv::agent
