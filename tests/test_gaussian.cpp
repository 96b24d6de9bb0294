#include "gradcheck.hpp"

#include <sdv/models/gaussian_mlp.hpp>
#include <sdv/nn/parameter_file.hpp>

#include "temp_dir.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <numbers>

using namespace sdv;
using models::GaussianMlp;
using models::GaussianMlpConfig;
using models::VarianceMode;

namespace {
GaussianMlpConfig small_config(VarianceMode mode) {
  GaussianMlpConfig c;
  c.in_dim = 4;
  c.out_dim = 3;
  c.width = 6;
  c.depth = 2;
  c.hidden = nn::Activation::Swish;
  c.variance = mode;
  // Near the bounds, so both softplus branches are exercised.
  c.max_logvar_init = 0.5;
  c.min_logvar_init = -1.0;
  return c;
}
}  // namespace

class GaussianGradient : public ::testing::TestWithParam<VarianceMode> {};

TEST_P(GaussianGradient, WeightedNllMatchesFiniteDifferences) {
  Rng rng(21);
  GaussianMlp<double> model(small_config(GetParam()));
  model.init_pytorch_default(rng);
  if (GetParam() == VarianceMode::StateIndependent) model.raw_log_std() << 0.3, -0.7, 1.1;
  GaussianMlp<double>::Workspace ws;
  const Matrix<double> x = Matrix<double>::Random(4, 7) * 2;
  const Matrix<double> y = Matrix<double>::Random(3, 7) * 3;
  Vector<double> w = (Vector<double>::Random(7).array() + 1.5).matrix();
  const auto loss = [&] {
    model.forward(ws, x);
    return static_cast<double>(model.loss_and_backward(ws, y, &w));
  };
  loss();
  const Vector<double> analytic = model.grads();
  const double err = gradcheck::max_gradient_error(model.params(), analytic, loss);
  EXPECT_LT(err, 1e-6);
}

INSTANTIATE_TEST_SUITE_P(BothModes, GaussianGradient,
                         ::testing::Values(VarianceMode::StateIndependent, VarianceMode::StateDependent));

TEST(GaussianMlp, ClampedLogStdHasNoGradientOutsideRange) {
  Rng rng(3);
  GaussianMlp<double> model(small_config(VarianceMode::StateIndependent));
  model.init_pytorch_default(rng);
  model.raw_log_std() << 3.0, -6.0, 0.0;  // above max 2, below min -5, inside
  GaussianMlp<double>::Workspace ws;
  const Matrix<double> x = Matrix<double>::Random(4, 5), y = Matrix<double>::Random(3, 5);
  model.forward(ws, x);
  EXPECT_DOUBLE_EQ(ws.log_std(0, 0), 2.0);
  EXPECT_DOUBLE_EQ(ws.log_std(1, 0), -5.0);
  model.loss_and_backward(ws, y, nullptr);
  const auto n = model.params().size();
  EXPECT_EQ(model.grads()(n - 3), 0.0);
  EXPECT_EQ(model.grads()(n - 2), 0.0);
  EXPECT_NE(model.grads()(n - 1), 0.0);
}

TEST(GaussianMlp, NllMatchesHandComputation) {
  // One output, zero weights: mean is the output bias, log-std is the raw parameter.
  GaussianMlpConfig c;
  c.in_dim = 1;
  c.out_dim = 1;
  c.width = 2;
  c.depth = 1;
  GaussianMlp<double> model(c);
  model.params().setZero();
  model.net().bias(1)(0) = 0.5;  // mean 0.5
  model.raw_log_std()(0) = std::log(2.0);  // std 2
  GaussianMlp<double>::Workspace ws;
  Matrix<double> x = Matrix<double>::Zero(1, 2), y(1, 2);
  y << 1.5, -0.5;  // z = 0.5 and -0.5
  Vector<double> w(2);
  w << 1.0, 3.0;
  model.forward(ws, x);
  const double per_sample = 0.5 * 0.25 + std::log(2.0) + 0.5 * std::log(2 * std::numbers::pi);
  EXPECT_NEAR(model.loss_and_backward(ws, y, &w), (1.0 + 3.0) / 2 * per_sample, 1e-12);
  EXPECT_NEAR(model.nll(ws, y), per_sample, 1e-12);
}

TEST(GaussianMlp, UnitWeightsEqualUnweighted) {
  for (auto mode : {VarianceMode::StateIndependent, VarianceMode::StateDependent}) {
    Rng rng(4);
    GaussianMlp<double> model(small_config(mode));
    model.init_pytorch_default(rng);
    GaussianMlp<double>::Workspace ws;
    const Matrix<double> x = Matrix<double>::Random(4, 9), y = Matrix<double>::Random(3, 9);
    model.forward(ws, x);
    const double unweighted = model.loss_and_backward(ws, y, nullptr);
    const Vector<double> g0 = model.grads();
    Vector<double> ones = Vector<double>::Ones(9);
    model.forward(ws, x);
    const double weighted = model.loss_and_backward(ws, y, &ones);
    EXPECT_DOUBLE_EQ(unweighted, weighted);
    EXPECT_TRUE(model.grads() == g0);
  }
}

TEST(GaussianMlp, SoftBoundsKeepLogVarianceInside) {
  Rng rng(5);
  GaussianMlp<double> model(small_config(VarianceMode::StateDependent));
  model.init_pytorch_default(rng);
  GaussianMlp<double>::Workspace ws;
  model.forward(ws, Matrix<double>::Random(4, 50) * 100.0);  // extreme inputs
  // The bounds are soft: lv lies in (min, min + softplus(max - min)), just above max.
  const double max_lv = 0.5, min_lv = -1.0;
  const double upper = min_lv + std::log1p(std::exp(max_lv - min_lv));
  EXPECT_LE((2 * ws.log_std.array()).maxCoeff(), upper + 1e-9);
  EXPECT_GT((2 * ws.log_std.array()).maxCoeff(), max_lv - 0.1);  // the inputs do reach the top
  EXPECT_GE((2 * ws.log_std.array()).minCoeff(), min_lv - 1e-9);
}

TEST(GaussianMlp, SamplesHaveModelMoments) {
  GaussianMlpConfig c;
  c.in_dim = 1;
  c.out_dim = 2;
  c.width = 2;
  c.depth = 1;
  GaussianMlp<double> model(c);
  model.params().setZero();
  model.net().bias(1) << 1.0, -2.0;
  model.raw_log_std() << std::log(0.5), std::log(3.0);
  GaussianMlp<double>::Workspace ws;
  const int n = 100000;
  model.forward(ws, Matrix<double>::Zero(1, n));
  Matrix<double> s(2, n);
  Rng rng(8);
  model.sample(ws, rng, s);
  EXPECT_NEAR(s.row(0).mean(), 1.0, 0.01);
  EXPECT_NEAR(s.row(1).mean(), -2.0, 0.05);
  EXPECT_NEAR(std::sqrt((s.row(0).array() - 1.0).square().mean()), 0.5, 0.01);
  EXPECT_NEAR(std::sqrt((s.row(1).array() + 2.0).square().mean()), 3.0, 0.05);
}

TEST(GaussianMlp, SaveLoadAndModeMismatch) {
  Rng rng(6);
  GaussianMlp<float> a(small_config(VarianceMode::StateDependent));
  a.init_pytorch_default(rng);
  const sdv::tests::TempDir dir("gaussian");
  const auto path = dir.file("gauss.bin");
  nn::save_parameters(path, a, "gaussian_mlp");
  GaussianMlp<float> b(small_config(VarianceMode::StateDependent));
  nn::load_parameters(path, b, "gaussian_mlp");
  EXPECT_TRUE(a.params() == b.params());
  GaussianMlp<float> c(small_config(VarianceMode::StateIndependent));
  try {
    nn::load_parameters(path, c, "gaussian_mlp");
    FAIL();
  } catch (const IoError& e) {
    EXPECT_EQ(e.expected(), "state-independent");
    EXPECT_EQ(e.got(), "state-dependent");
  }
}

TEST(GaussianMlp, WrongTargetShape) {
  GaussianMlp<float> m(small_config(VarianceMode::StateIndependent));
  GaussianMlp<float>::Workspace ws;
  m.forward(ws, Matrix<float>::Zero(4, 3));
  EXPECT_THROW(m.loss_and_backward(ws, Matrix<float>::Zero(2, 3), nullptr), InvalidArgument);
  Vector<float> w(2);
  EXPECT_THROW(m.loss_and_backward(ws, Matrix<float>::Zero(3, 3), &w), InvalidArgument);
}
