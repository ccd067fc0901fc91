// Tests of agent/src/mlp.cpp: finite-difference gradients of every layer, Adam, init, and
// batch-independent (bit-identical) forward.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "navenv/agent/mlp.hpp"

using navenv::agent::Adam;
using navenv::agent::Mlp;

namespace {
// L = sum_ij c_ij * y_ij for fixed random c: dL/dy = c.
double loss_of(Mlp<double>& net, const std::vector<double>& x, int batch,
               const std::vector<double>& c) {
  const auto y = net.forward(x.data(), batch);
  double s = 0;
  for (int i = 0; i < y.size(); ++i) s += c[static_cast<std::size_t>(i)] * y.data()[i];
  return s;
}
}  // namespace

TEST_CASE("Mlp backward matches central finite differences for every parameter and the input",
          "[mlp]") {
  const auto sizes =
      GENERATE(std::vector<int>{3, 2}, std::vector<int>{4, 5, 3}, std::vector<int>{5, 7, 6, 2});
  const int batch = GENERATE(1, 4);
  navenv::Rng rng(7);
  Mlp<double> net(sizes, batch);
  net.init_orthogonal(rng, std::sqrt(2.0), 1.0);
  for (double& p : net.params()) p += 0.1 * rng.normal();  // non-zero biases too
  std::vector<double> x(static_cast<std::size_t>(net.in_dim() * batch)),
      c(static_cast<std::size_t>(net.out_dim() * batch));
  for (double& v : x) v = rng.normal();
  for (double& v : c) v = rng.normal();

  net.forward(x.data(), batch);
  net.zero_grad();
  std::vector<double> dx(x.size());
  net.backward(c.data(), dx.data());
  const std::vector<double> g(net.grads().begin(), net.grads().end());

  const double h = 1e-6;
  auto params = net.params();
  for (std::size_t i = 0; i < params.size(); ++i) {
    const double keep = params[i];
    params[i] = keep + h;
    const double lp = loss_of(net, x, batch, c);
    params[i] = keep - h;
    const double lm = loss_of(net, x, batch, c);
    params[i] = keep;
    INFO("param " << i);
    CHECK(g[i] == Approx((lp - lm) / (2 * h)).margin(1e-7).epsilon(1e-5));
  }
  for (std::size_t i = 0; i < x.size(); ++i) {
    auto xp = x, xm = x;
    xp[i] += h;
    xm[i] -= h;
    const double fd = (loss_of(net, xp, batch, c) - loss_of(net, xm, batch, c)) / (2 * h);
    INFO("input " << i);
    CHECK(dx[i] == Approx(fd).margin(1e-7).epsilon(1e-5));
  }
}

TEST_CASE("Mlp backward accumulates into the gradient buffer until zero_grad", "[mlp]") {
  navenv::Rng rng(3);
  Mlp<double> net({2, 3, 1}, 2);
  net.init_orthogonal(rng, 1.0, 1.0);
  const std::vector<double> x{0.3, -0.2, 0.5, 0.1}, dy{1.0, -2.0};
  net.forward(x.data(), 2);
  net.zero_grad();
  net.backward(dy.data());
  const std::vector<double> once(net.grads().begin(), net.grads().end());
  net.backward(dy.data());
  for (std::size_t i = 0; i < once.size(); ++i) CHECK(net.grads()[i] == Approx(2 * once[i]));
  net.zero_grad();
  for (double gi : net.grads()) CHECK(gi == 0.0);
}

TEST_CASE("orthogonal init gives W W^T = gain^2 I (or W^T W) and zero biases", "[mlp]") {
  navenv::Rng rng(11);
  Mlp<double> net({6, 4, 9}, 1);
  net.init_orthogonal(rng, 2.0, 0.5);
  const Eigen::MatrixXd w0 = net.weight(0);  // 4 x 6: rows orthonormal
  const Eigen::MatrixXd w1 = net.weight(1);  // 9 x 4: columns orthonormal
  CHECK((w0 * w0.transpose() - 4.0 * Eigen::MatrixXd::Identity(4, 4)).norm() < 1e-12);
  CHECK((w1.transpose() * w1 - 0.25 * Eigen::MatrixXd::Identity(4, 4)).norm() < 1e-12);
  CHECK(net.bias(0).norm() == 0.0);
  CHECK(net.bias(1).norm() == 0.0);
}

TEST_CASE("a sample's output is bit-identical in any batch size and position", "[mlp]") {
  navenv::Rng rng(5);
  Mlp<float> net({49, 64, 64, 2}, 300);
  net.init_orthogonal(rng, std::sqrt(2.0), 1.0);
  std::vector<float> x(49 * 300);
  for (float& v : x) v = static_cast<float>(rng.normal());
  const auto all = net.forward(x.data(), 300);
  const std::vector<float> ref(all.data(), all.data() + all.size());
  for (int start : {0, 1, 7, 13, 299}) {
    const auto one = net.forward(x.data() + 49 * start, 1);
    CHECK(one(0, 0) == ref[static_cast<std::size_t>(2 * start)]);
    CHECK(one(1, 0) == ref[static_cast<std::size_t>(2 * start + 1)]);
  }
  const auto mid = net.forward(x.data() + 49 * 5, 37);  // sample 13 sits at column 8 here
  CHECK(mid(0, 8) == ref[26]);
  CHECK(mid(1, 8) == ref[27]);
}

TEST_CASE("Adam's first step moves each parameter by lr against the gradient sign", "[adam]") {
  Adam<double> opt(3, 0.9, 0.999, 1e-8);
  std::vector<double> p{1.0, 2.0, 3.0};
  const std::vector<double> g{0.5, -4.0, 0.0};
  opt.step(p, g, 0.1);
  CHECK(p[0] == Approx(0.9).epsilon(1e-7));
  CHECK(p[1] == Approx(2.1).epsilon(1e-7));
  CHECK(p[2] == 3.0);
  // Second step with the same gradient: m_hat = g, v_hat = g^2 again, so the same move.
  opt.step(p, g, 0.1);
  CHECK(p[0] == Approx(0.8).epsilon(1e-6));
  CHECK(opt.t == 2);
}

TEST_CASE("clip_grad_norm scales to the bound and leaves small gradients alone", "[adam]") {
  std::vector<double> g{3.0, 4.0};
  CHECK(navenv::agent::clip_grad_norm<double>(g, 1.0) == Approx(5.0));
  CHECK(navenv::agent::grad_norm<double>(g) == Approx(1.0).epsilon(1e-6));
  std::vector<double> s{0.3, 0.4};
  navenv::agent::clip_grad_norm<double>(s, 1.0);
  CHECK(s[0] == 0.3);
  CHECK(s[1] == 0.4);
}
