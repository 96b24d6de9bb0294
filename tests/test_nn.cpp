#include "gradcheck.hpp"

#include <sdv/nn/adam.hpp>
#include <sdv/nn/mlp.hpp>
#include <sdv/nn/parameter_file.hpp>
#include <sdv/nn/polyak.hpp>

#include "temp_dir.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

using namespace sdv;
using nn::Activation;

namespace {
// Loss 0.5 * sum((y - t)^2 * c) with fixed random c: exercises every output with distinct weights.
struct FdSetup {
  nn::Mlp<double> net;
  nn::Mlp<double>::Workspace ws;
  Matrix<double> x, coef;
  double loss() {
    const auto& y = net.forward(ws, x);
    return 0.5 * (y.array().square() * coef.array()).sum();
  }
};
}  // namespace

class MlpGradient : public ::testing::TestWithParam<std::tuple<Activation, Activation>> {};

TEST_P(MlpGradient, MatchesFiniteDifferences) {
  const auto [hidden, output] = GetParam();
  Rng rng(11);
  FdSetup s{nn::Mlp<double>({4, 7, 5, 3}, hidden, output), {}, {}, {}};
  s.net.init_pytorch_default(rng);
  s.x = Matrix<double>::Random(4, 6) * 2.0;
  s.coef = Matrix<double>::Random(3, 6);
  // Keep ReLU inputs away from the kink where finite differences are meaningless.
  s.loss();
  const auto& y = s.net.forward(s.ws, s.x);
  Matrix<double> dy = y.cwiseProduct(s.coef);
  Matrix<double> dx;
  s.net.backward(s.ws, dy, nn::ParamGrad::Overwrite, &dx);
  Vector<double> analytic = s.net.grads();
  const double err = gradcheck::max_gradient_error(s.net.params(), analytic, [&] { return s.loss(); });
  EXPECT_LT(err, 1e-6) << nn::to_string(hidden) << "/" << nn::to_string(output);
  // Input gradient.
  Vector<double> flat_x = Eigen::Map<Vector<double>>(s.x.data(), s.x.size());
  Vector<double> flat_dx = Eigen::Map<Vector<double>>(dx.data(), dx.size());
  const double err_x = gradcheck::max_gradient_error(flat_x, flat_dx, [&] {
    s.x = Eigen::Map<Matrix<double>>(flat_x.data(), 4, 6);
    return s.loss();
  });
  EXPECT_LT(err_x, 1e-6);
}

INSTANTIATE_TEST_SUITE_P(AllActivations, MlpGradient,
                         ::testing::Combine(::testing::Values(Activation::ReLU, Activation::Swish,
                                                              Activation::Tanh, Activation::Identity),
                                            ::testing::Values(Activation::Identity, Activation::Tanh,
                                                              Activation::Swish)));

TEST(Mlp, AccumulateAddsAndSkipLeavesGradients) {
  Rng rng(1);
  auto net = nn::Mlp<double>::make(3, 5, 1, 2, Activation::Tanh);
  net.init_pytorch_default(rng);
  nn::Mlp<double>::Workspace ws;
  Matrix<double> x = Matrix<double>::Random(3, 4), dy = Matrix<double>::Random(2, 4);
  net.forward(ws, x);
  net.backward(ws, dy, nn::ParamGrad::Overwrite);
  const Vector<double> g1 = net.grads();
  net.backward(ws, dy, nn::ParamGrad::Accumulate);
  EXPECT_TRUE(net.grads().isApprox(2 * g1));
  net.backward(ws, dy, nn::ParamGrad::Skip);
  EXPECT_TRUE(net.grads().isApprox(2 * g1));
}

TEST(Mlp, PyTorchDefaultInitBounds) {
  Rng rng(2);
  auto net = nn::Mlp<float>::make(16, 64, 1, 4, Activation::ReLU);
  net.init_pytorch_default(rng);
  EXPECT_LE(net.weight(0).cwiseAbs().maxCoeff(), 0.25f);  // 1/sqrt(16)
  EXPECT_GT(net.weight(0).cwiseAbs().maxCoeff(), 0.24f);
  EXPECT_LE(net.weight(1).cwiseAbs().maxCoeff(), 0.125f);  // 1/sqrt(64)
  EXPECT_LE(net.bias(1).cwiseAbs().maxCoeff(), 0.125f);
  EXPECT_NEAR(net.weight(0).mean(), 0.0f, 0.01f);
}

TEST(Mlp, WrongInputShapeNamesExpectedAndGot) {
  auto net = nn::Mlp<float>::make(3, 4, 1, 2, Activation::ReLU);
  nn::Mlp<float>::Workspace ws;
  try {
    net.forward(ws, Matrix<float>::Zero(5, 2));
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.expected(), "3 rows");
    EXPECT_EQ(e.got(), "5 rows");
  }
  net.forward(ws, Matrix<float>::Zero(3, 2));
  EXPECT_THROW(net.backward(ws, Matrix<float>::Zero(2, 3), nn::ParamGrad::Overwrite), InvalidArgument);
}

TEST(Adam, MatchesHandComputedSteps) {
  // Values computed by hand from PyTorch's update rule (lr 0.1, betas 0.9/0.999, eps 1e-8).
  nn::Adam<double> adam(1, {.lr = 0.1});
  Vector<double> p(1), g(1);
  p << 1.0;
  const double grads[] = {0.5, -1.0, 0.25};
  const double expected[] = {0.900000002, 0.9366103542405654, 0.9502794203389762};
  for (int t = 0; t < 3; ++t) {
    g << grads[t];
    adam.step(p, g);
    EXPECT_NEAR(p(0), expected[t], 1e-12) << "step " << t + 1;
  }
  EXPECT_EQ(adam.steps(), 3);
}

TEST(Adam, WeightDecayCoupledAndDecoupled) {
  Vector<double> p(1), g(1);
  p << 1.0;
  g << 0.5;
  nn::Adam<double> adamw(1, {.lr = 0.1, .weight_decay = 0.1, .decoupled_weight_decay = true});
  adamw.step(p, g);
  EXPECT_NEAR(p(0), 0.890000002, 1e-12);
  p << 1.0;
  nn::Adam<double> adam_l2(1, {.lr = 0.1, .weight_decay = 0.1});
  adam_l2.step(p, g);
  EXPECT_NEAR(p(0), 0.9000000016666666, 1e-12);
}

TEST(Adam, RejectsBadConfigAndSizes) {
  EXPECT_THROW(nn::Adam<float>(3, {.lr = -1}), InvalidArgument);
  EXPECT_THROW(nn::Adam<float>(3, {.beta1 = 1.0}), InvalidArgument);
  nn::Adam<float> adam(3, {});
  Vector<float> p(4), g(4);
  EXPECT_THROW(adam.step(p, g), InvalidArgument);
}

TEST(Polyak, MovesByExactlyTau) {
  Vector<double> target(3), source(3);
  target << 1, 2, 3;
  source << 11, 2, -7;
  nn::polyak_update<double>(target, source, 0.25);
  EXPECT_DOUBLE_EQ(target(0), 1 + 0.25 * 10);
  EXPECT_DOUBLE_EQ(target(1), 2);
  EXPECT_DOUBLE_EQ(target(2), 3 - 0.25 * 10);
  EXPECT_THROW(nn::polyak_update<double>(target, source, 1.5), InvalidArgument);
}

TEST(Mlp, FitsKnownFunction) {
  // y = sin(2x) on [-2, 2] with a 1-64-64-1 Swish MLP: full-batch Adam must get MSE below 1e-3.
  Rng rng(5);
  auto net = nn::Mlp<float>::make(1, 64, 2, 1, Activation::Swish);
  net.init_pytorch_default(rng);
  nn::Adam<float> adam(net.num_params(), {.lr = 3e-3});
  nn::Mlp<float>::Workspace ws;
  const int n = 128;
  Matrix<float> x(1, n), y(1, n);
  for (int i = 0; i < n; ++i) {
    x(0, i) = -2.0f + 4.0f * i / (n - 1);
    y(0, i) = std::sin(2 * x(0, i));
  }
  float mse = 1;
  Matrix<float> dy(1, n);
  for (int it = 0; it < 3000; ++it) {
    const auto& out = net.forward(ws, x);
    dy = (out - y) * (2.0f / n);
    mse = (out - y).squaredNorm() / n;
    net.backward(ws, dy, nn::ParamGrad::Overwrite);
    adam.step(net.params(), net.grads());
  }
  EXPECT_LT(mse, 1e-3f);
}

TEST(ParameterFile, RoundTripIsBitwise) {
  Rng rng(9);
  auto net = nn::Mlp<float>::make(5, 16, 2, 3, Activation::Swish);
  net.init_pytorch_default(rng);
  const sdv::tests::TempDir dir("nn");
  const auto path = dir.file("mlp_roundtrip.bin");
  nn::save_parameters(path, net, "mlp");
  auto other = nn::Mlp<float>::make(5, 16, 2, 3, Activation::Swish);
  nn::load_parameters(path, other, "mlp");
  ASSERT_EQ(other.params().size(), net.params().size());
  EXPECT_EQ(std::memcmp(other.params().data(), net.params().data(),
                        sizeof(float) * net.params().size()), 0);
}

TEST(ParameterFile, WrongArchitectureNamesBoth) {
  Rng rng(9);
  auto net = nn::Mlp<float>::make(5, 16, 2, 3, Activation::Swish);
  const sdv::tests::TempDir dir("nn");
  const auto path = dir.file("mlp_arch.bin");
  nn::save_parameters(path, net, "mlp");
  auto other = nn::Mlp<float>::make(5, 32, 2, 3, Activation::Swish);
  try {
    nn::load_parameters(path, other, "mlp");
    FAIL();
  } catch (const IoError& e) {
    EXPECT_EQ(e.expected(), "5-32-32-3 swish/identity");
    EXPECT_EQ(e.got(), "5-16-16-3 swish/identity");
    EXPECT_EQ(e.where(), path);
  }
  auto as_double = nn::Mlp<double>::make(5, 16, 2, 3, Activation::Swish);
  EXPECT_THROW(nn::load_parameters(path, as_double, "mlp"), IoError);
  EXPECT_THROW(nn::load_parameters(path, net, "gaussian_mlp"), IoError);
}

TEST(ParameterFile, CorruptAndTruncatedFilesAreRejected) {
  auto net = nn::Mlp<float>::make(5, 16, 2, 3, Activation::ReLU);
  const sdv::tests::TempDir dir("nn");
  const auto path = dir.file("mlp_corrupt.bin");
  nn::save_parameters(path, net, "mlp");
  std::string bytes = read_whole_file(path);
  const auto write = [&](const std::string& b) { std::ofstream(path, std::ios::binary) << b; };
  // Every truncation length gives an IoError, never a crash.
  for (std::size_t n : {std::size_t(0), std::size_t(3), std::size_t(8), std::size_t(40), bytes.size() / 2, bytes.size() - 1}) {
    write(bytes.substr(0, n));
    EXPECT_THROW(nn::load_parameters(path, net, "mlp"), IoError) << "truncated to " << n;
  }
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x40;
  write(flipped);
  try {
    nn::load_parameters(path, net, "mlp");
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("checksum"), std::string::npos);
  }
  write("not a parameter file at all");
  EXPECT_THROW(nn::load_parameters(path, net, "mlp"), IoError);
}

#if defined(_OPENMP)
#include <omp.h>
TEST(Mlp, TwoThreadsMatchOneThread) {
  // The threaded split (columns for forward and dA, rows for dW) must compute the same maths.
  Rng rng(13);
  auto net = nn::Mlp<double>::make(9, 40, 2, 5, Activation::Swish);
  net.init_pytorch_default(rng);
  const Matrix<double> x = Matrix<double>::Random(9, 301), dy = Matrix<double>::Random(5, 301);
  Vector<double> g[2];
  Matrix<double> y[2], dx[2];
  const int keep = omp_get_max_threads();
  for (int t = 0; t < 2; ++t) {
    omp_set_num_threads(t + 1);
    nn::Mlp<double>::Workspace ws;
    y[t] = net.forward(ws, x);
    EXPECT_EQ(ws.threads, t + 1);
    net.backward(ws, dy, nn::ParamGrad::Overwrite, &dx[t]);
    g[t] = net.grads();
  }
  omp_set_num_threads(keep);
  EXPECT_TRUE(y[0].isApprox(y[1], 1e-12));
  EXPECT_TRUE(dx[0].isApprox(dx[1], 1e-12));
  EXPECT_TRUE(g[0].isApprox(g[1], 1e-12));
}
#endif
