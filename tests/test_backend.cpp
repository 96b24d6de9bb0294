// The matrix backends (nn/compute.hpp) against a double-precision reference, on every layer shape
// the library's networks use: forward, parameter gradients and input gradients, in training
// workspaces (Use::Train) and fused forward-only ones; bf16 against f32 within bf16 tolerance;
// bitwise determinism per backend and thread count; the compute settings' errors.
#include <sdv/core/parallel.hpp>
#include <sdv/nn/mlp.hpp>
#include <sdv/nn/transpose.hpp>

#include <gtest/gtest.h>

#include <cstdio>
#include <array>
#include <cstring>
#include <vector>

#if defined(_OPENMP)
#include <omp.h>
#endif

using namespace sdv;
using nn::Activation;

namespace {

struct Shape {
  std::vector<Index> sizes;
  Activation hidden, output;
  const char* what;
};

// The networks of the library's programs (hopper-like sizes: obs 11, act 3; halfcheetah: 17, 6),
// and their odd ends (a single column, an uneven two-thread split).
std::vector<Shape> library_shapes() {
  return {
      {{20, 256, 256, 256, 24}, Activation::Swish, Activation::Identity, "transition T (obs 17, act 6 -> 17+1 mean, log-std head)"},
      {{17, 256, 256, 17}, Activation::Swish, Activation::Identity, "guidance g (2x256)"},
      {{23, 256, 256, 256, 1}, Activation::ReLU, Activation::Identity, "value Q / critic (3x256)"},
      {{17, 256, 256, 256, 1}, Activation::ReLU, Activation::Identity, "value V"},
      {{17, 256, 256, 12}, Activation::ReLU, Activation::Identity, "actor (2x256 -> mean, log-std)"},
      {{14, 200, 200, 11}, Activation::Tanh, Activation::Tanh, "tanh layers, odd widths"},
  };
}

struct Result {
  Matrix<double> y, dx;
  Vector<double> grads;
  std::vector<Matrix<double>> hidden;  // hidden layers' activations (training workspaces only)
};

// One forward and backward pass of `net` on x with output gradient dy, everything as double.
template <class S>
Result run(nn::Mlp<S>& net, const Matrix<double>& x, const Matrix<double>& dy, nn::Use use = nn::Use::Train) {
  typename nn::Mlp<S>::Workspace ws;
  net.prepare(ws, x.cols(), use);
  ws.input = x.cast<S>();
  Result r;
  r.y = net.forward_prepared(ws).template cast<double>();
  if (use == nn::Use::Train) {
    Matrix<S> dx;
    ws.dz.back() = dy.cast<S>();
    net.backward_prepared(ws, nn::ParamGrad::Overwrite, &dx);
    r.dx = dx.template cast<double>();
    r.grads = net.grads().template cast<double>();
    for (Index l = 0; l + 1 < net.num_layers(); ++l) r.hidden.push_back(ws.a[l].template cast<double>());
  }
  return r;
}

// Relative error in the Frobenius norm, |a - ref| / |ref|.
double rel_err(const Matrix<double>& a, const Matrix<double>& ref) {
  return (a - ref).norm() / std::max(ref.norm(), 1e-30);
}

// An independent double-precision reference (plain Eigen, not the Mlp code): forward and
// backward of the network with `net`'s parameters. For ReLU layers it takes the on/off pattern
// of the run under test (`hidden` = that run's hidden activations): where float or bf16 put a
// pre-activation on the other side of the kink than double would, the gradients would otherwise
// differ by a whole unit's contribution, which says nothing about the products' accuracy.
Result reference(const nn::Mlp<double>& net, const Matrix<double>& x, const Matrix<double>& dy,
                 const std::vector<Matrix<double>>& hidden) {
  const Index L = net.num_layers();
  std::vector<Matrix<double>> a(static_cast<std::size_t>(L + 1)), pre(static_cast<std::size_t>(L));
  a[0] = x;
  auto act_of = [&](Index l, const Matrix<double>& z) -> Matrix<double> {
    switch (net.activation(l)) {
      case Activation::Identity: return z;
      case Activation::ReLU:
        return l + 1 < L ? Matrix<double>(z.array() * (hidden[l].array() > 0).cast<double>()) : Matrix<double>(z.cwiseMax(0.0));
      case Activation::Tanh: return z.array().tanh();
      case Activation::Swish: return z.array() / (1.0 + (-z.array()).exp());
    }
    return z;
  };
  auto grad_of = [&](Index l, const Matrix<double>& z) -> Matrix<double> {
    switch (net.activation(l)) {
      case Activation::Identity: return Matrix<double>::Ones(z.rows(), z.cols());
      case Activation::ReLU:
        return l + 1 < L ? Matrix<double>((hidden[l].array() > 0).cast<double>()) : Matrix<double>((z.array() > 0).cast<double>());
      case Activation::Tanh: return 1.0 - z.array().tanh().square();
      case Activation::Swish: {
        const Eigen::ArrayXXd sig = 1.0 / (1.0 + (-z.array()).exp());
        return sig * (1.0 + z.array() * (1.0 - sig));
      }
    }
    return z;
  };
  for (Index l = 0; l < L; ++l) {
    pre[l] = (net.weight(l) * a[l]).colwise() + net.bias(l);
    a[l + 1] = act_of(l, pre[l]);
  }
  Result r;
  r.y = a[L];
  r.grads.setZero(net.num_params());
  Matrix<double> d = dy;
  Index off = net.num_params() - net.num_extra();
  for (Index l = L - 1; l >= 0; --l) {
    const Index out = net.sizes()[l + 1], in = net.sizes()[l];
    off -= out * in + out;
    d = d.cwiseProduct(grad_of(l, pre[l]));
    Eigen::Map<Matrix<double>>(r.grads.data() + off, out, in) = d * a[l].transpose();
    r.grads.segment(off + out * in, out) = d.rowwise().sum();
    d = net.weight(l).transpose() * d;
  }
  r.dx = d;
  return r;
}

// Worst relative error per gradient block (each layer's W and b), so that small blocks are not
// hidden behind large ones.
double rel_err_grads(const nn::Mlp<float>& net, const Vector<double>& g, const Vector<double>& ref) {
  double worst = 0;
  Index off = 0;
  for (Index l = 0; l < net.num_layers(); ++l) {
    const Index out = net.sizes()[l + 1], in = net.sizes()[l];
    worst = std::max(worst, rel_err(g.segment(off, out * in), ref.segment(off, out * in)));
    worst = std::max(worst, rel_err(g.segment(off + out * in, out), ref.segment(off + out * in, out)));
    off += out * in + out;
  }
  return worst;
}

void set_threads(int t) {
#if defined(_OPENMP)
  omp_set_num_threads(t);
#else
  (void)t;
#endif
}

std::vector<nn::Backend> backends() {
  std::vector<nn::Backend> b{nn::Backend::Eigen};
  if (nn::dnnl_available()) b.push_back(nn::Backend::Dnnl);
  return b;
}

}  // namespace

TEST(Backend, EveryLayerShapeMatchesDoubleReference) {
  for (int threads : {1, 2}) {
    set_threads(threads);
    for (const auto& shape : library_shapes()) {
      for (Index batch : {Index(256), Index(1), Index(333)}) {
        Rng rng(5);
        nn::Mlp<double> ref(shape.sizes, shape.hidden, shape.output);
        ref.init_pytorch_default(rng);
        const Matrix<double> x = Matrix<double>::Random(shape.sizes.front(), batch) * 2.0;
        const Matrix<double> dy = Matrix<double>::Random(shape.sizes.back(), batch);
        for (nn::Backend b : backends()) {
          nn::Mlp<float> net(shape.sizes, shape.hidden, shape.output);
          net.params() = ref.params().cast<float>();
          net.set_compute({b, nn::Precision::F32, nn::Precision::F32});
          const Result got = run(net, x, dy);
          const Result want = reference(ref, x, dy, got.hidden);
          const std::string ctx = std::string(shape.what) + ", batch " + to_text(batch) + ", " +
                                  to_text(threads) + " thread(s), backend " + nn::to_string(b);
          EXPECT_LT(rel_err(got.y, want.y), 2e-5) << ctx;
          EXPECT_LT(rel_err(got.dx, want.dx), 2e-5) << ctx;
          EXPECT_LT(rel_err_grads(net, got.grads, want.grads), 2e-5) << ctx;
          for (nn::Use use : {nn::Use::ForwardOnly, nn::Use::Infer}) {
            const Result fwd = run(net, x, dy, use);
            EXPECT_LT(rel_err(fwd.y, want.y), 2e-5) << ctx << ", forward-only";
          }
        }
      }
    }
  }
  set_threads(1);
}

TEST(Transpose, CopiesEveryElementExactly) {
  // Whole 8 x 8 tiles, ragged edges on either side or both, single rows and columns, and
  // sub-blocks of larger matrices (leading dimensions above the block's size).
  for (auto [rows, cols] : {std::pair<Index, Index>{1, 1}, {8, 8}, {7, 13}, {23, 256}, {256, 333}, {257, 9}, {1, 40}, {40, 1}}) {
    const Index lds = rows + 3, ldd = cols + 5;
    Matrix<float> src = Matrix<float>::Random(lds, cols);
    Matrix<float> dst = Matrix<float>::Constant(ldd, rows, -7.f);
    nn::transpose(src.data(), lds, rows, cols, dst.data(), ldd);
    const std::string ctx = to_text(rows) + " x " + to_text(cols);
    EXPECT_TRUE(dst.topRows(cols) == src.topRows(rows).transpose()) << ctx;
    EXPECT_TRUE((dst.bottomRows(ldd - cols).array() == -7.f).all()) << ctx << ": wrote past the block";
    Matrix<double> srcd = src.cast<double>(), dstd(ldd, rows);
    nn::transpose(srcd.data(), lds, rows, cols, dstd.data(), ldd);
    EXPECT_TRUE(dstd.topRows(cols) == srcd.topRows(rows).transpose()) << ctx << ", double";
  }
}

// On oneDNN's gemm:jit (CPUs without brgemm, e.g. AVX2-only ones) the weight gradient of wide
// layers goes through a transposed copy of the layer's input; everywhere else it does not. Either
// way the gradients are the reference's (EveryLayerShapeMatchesDoubleReference), accumulating too.
TEST(Backend, WeightGradientsOfWideLayersUseATransposedInputOnlyWhereItPays) {
  nn::Mlp<float> net({23, 256, 256, 256, 18}, Activation::Swish);
  Rng rng(8);
  net.init_pytorch_default(rng);
  for (nn::Backend b : backends()) {
    net.set_compute({b, nn::Precision::F32, nn::Precision::F32});
    nn::Mlp<float>::Workspace ws;
    net.prepare(ws, 256);
    bool gemm_jit = false;
#if defined(SDV_WITH_DNNL)
    if (b == nn::Backend::Dnnl) {
      nn::dnnl_backend::MatmulKey key;
      key.m = key.n = key.k = key.lda = key.ldb = key.ldc = 256;
      gemm_jit = ws.arenas[0].dnnl().implementation(key).rfind("gemm:jit", 0) == 0;
    }
#endif
    const std::string ctx = std::string("backend ") + nn::to_string(b) + (gemm_jit ? " (gemm:jit)" : "");
    // Only the two 256 -> 256 layers: the first (23 inputs) and last (18 rows) do not repay a copy.
    EXPECT_EQ(ws.at[0].size(), 0) << ctx;
    EXPECT_EQ(ws.at[1].size(), gemm_jit ? 256 * 256 : 0) << ctx;
    EXPECT_EQ(ws.at[2].size(), gemm_jit ? 256 * 256 : 0) << ctx;
    EXPECT_EQ(ws.at[3].size(), 0) << ctx;
    nn::Mlp<float>::Workspace infer;
    net.prepare(infer, 256, nn::Use::Infer);
    for (const auto& at : infer.at) EXPECT_EQ(at.size(), 0) << ctx << ", forward-only workspace";
    // Accumulate adds the same product: twice one pass is one pass accumulated onto itself.
    ws.input = Matrix<float>::Random(23, 256);
    net.forward_prepared(ws);
    const Matrix<float> dy = Matrix<float>::Random(18, 256);
    ws.dz.back() = dy;
    net.backward_prepared(ws, nn::ParamGrad::Overwrite);
    const Vector<float> once = net.grads();
    ws.dz.back() = dy;
    net.backward_prepared(ws, nn::ParamGrad::Accumulate);
    EXPECT_LT((net.grads() - 2 * once).cwiseAbs().maxCoeff(), 1e-5 * once.cwiseAbs().maxCoeff()) << ctx;
  }
}

TEST(Backend, Bf16MatchesF32WithinBf16Tolerance) {
  if (!nn::dnnl_available() || !nn::cpu_has_bf16()) GTEST_SKIP() << "bf16 needs oneDNN and AVX512_BF16: " << nn::supported_compute();
  for (int threads : {1, 2}) {
    set_threads(threads);
    for (const auto& shape : library_shapes()) {
      Rng rng(6);
      nn::Mlp<double> ref(shape.sizes, shape.hidden, shape.output);
      ref.init_pytorch_default(rng);
      const Matrix<double> x = Matrix<double>::Random(shape.sizes.front(), 256) * 2.0;
      const Matrix<double> dy = Matrix<double>::Random(shape.sizes.back(), 256);
      nn::Mlp<float> net(shape.sizes, shape.hidden, shape.output);
      net.params() = ref.params().cast<float>();
      net.set_compute({nn::Backend::Dnnl, nn::Precision::BF16, nn::Precision::BF16});
      const Result got = run(net, x, dy);
      const Result want = reference(ref, x, dy, got.hidden);
      const Result inf = run(net, x, dy, nn::Use::Infer);
      // bf16 keeps 8 significant bits (relative rounding 2^-9 per operand); sums of 256 products
      // with f32 accumulation stay within a few times that, relative to the whole matrix.
      const std::string ctx = std::string(shape.what) + ", " + to_text(threads) + " thread(s)";
      EXPECT_LT(rel_err(got.y, want.y), 2e-2) << ctx;
      EXPECT_LT(rel_err(inf.y, want.y), 2e-2) << ctx;
      EXPECT_LT(rel_err(got.dx, want.dx), 2e-2) << ctx;
      EXPECT_LT(rel_err_grads(net, got.grads, want.grads), 2e-2) << ctx;
      std::printf("  bf16 against the double reference, %s: output %.2e, dx %.2e, parameter gradients %.2e\n", ctx.c_str(),
                  rel_err(got.y, want.y), rel_err(got.dx, want.dx), rel_err_grads(net, got.grads, want.grads));
      // ... and it really is bf16: an f32 run is far closer.
      EXPECT_GT(rel_err(got.y, want.y), 1e-5) << ctx;
    }
  }
  set_threads(1);
}

TEST(Backend, BitwiseDeterministicPerBackendAndThreadCount) {
  std::vector<nn::Compute> settings;
  for (nn::Backend b : backends()) settings.push_back({b, nn::Precision::F32, nn::Precision::F32});
  if (nn::dnnl_available() && nn::cpu_has_bf16())
    settings.push_back({nn::Backend::Dnnl, nn::Precision::BF16, nn::Precision::BF16});
  for (const auto& c : settings)
    for (int threads : {1, 2}) {
      set_threads(threads);
      Rng rng(7);
      nn::Mlp<float> net({20, 256, 256, 256, 24}, Activation::Swish);
      net.init_pytorch_default(rng);
      net.set_compute(c);
      const Matrix<double> x = Matrix<double>::Random(20, 256), dy = Matrix<double>::Random(24, 256);
      const Result a = run(net, x, dy), b = run(net, x, dy);
      const Result fa = run(net, x, dy, nn::Use::Infer), fb = run(net, x, dy, nn::Use::Infer);
      const std::string ctx = std::string(nn::to_string(c.backend)) + "/" + nn::to_string(c.training) + ", " +
                              to_text(threads) + " thread(s)";
      EXPECT_TRUE(a.y == b.y && a.dx == b.dx && a.grads == b.grads) << ctx;
      EXPECT_TRUE(fa.y == fb.y) << ctx;
    }
  set_threads(1);
}

TEST(Backend, ComputeSettingsThatCannotRunAreRefused) {
  nn::Mlp<float> net({3, 8, 2}, Activation::ReLU);
  auto message = [&](const nn::Compute& c) {
    try {
      net.set_compute(c);
    } catch (const InvalidArgument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message({nn::Backend::Eigen, nn::Precision::BF16, nn::Precision::F32}).find("bf16 products need the oneDNN backend"),
            std::string::npos);
  if (!nn::dnnl_available())
    EXPECT_NE(message({nn::Backend::Dnnl, nn::Precision::F32, nn::Precision::F32}).find("no oneDNN"), std::string::npos);
  else if (!nn::cpu_has_bf16())
    EXPECT_NE(message({nn::Backend::Dnnl, nn::Precision::BF16, nn::Precision::BF16}).find("AVX512_BF16"), std::string::npos);
  EXPECT_THROW(nn::precision_from_string("fp16"), InvalidArgument);
  EXPECT_THROW(nn::backend_from_string("mkl"), InvalidArgument);
  EXPECT_EQ(nn::precision_from_string("bf16"), nn::Precision::BF16);
}

TEST(Backend, BackwardOnAForwardOnlyWorkspaceIsRefused) {
  nn::Mlp<float> net({3, 8, 2}, Activation::ReLU);
  nn::Mlp<float>::Workspace ws;
  net.prepare(ws, 4, nn::Use::ForwardOnly);
  ws.input.setOnes();
  net.forward_prepared(ws);
  EXPECT_THROW(net.backward_prepared(ws, nn::ParamGrad::Overwrite), InvalidArgument);
}

TEST(Backend, WorkspacesFollowAChangeOfSettings) {
  Rng rng(8);
  nn::Mlp<float> net({5, 64, 3}, Activation::Swish);
  net.init_pytorch_default(rng);
  nn::Mlp<float>::Workspace ws;
  const Matrix<float> x = Matrix<float>::Random(5, 10);
  net.set_compute({nn::Backend::Eigen, nn::Precision::F32, nn::Precision::F32});
  const Matrix<float> y0 = net.forward(ws, x);
  for (nn::Backend b : backends()) {
    net.set_compute({b, nn::Precision::F32, nn::Precision::F32});
    const Matrix<float> y = net.forward(ws, x);
    EXPECT_EQ(ws.compute.backend, b);
    EXPECT_LT((y - y0).cwiseAbs().maxCoeff(), 1e-5);
  }
}

TEST(Bf16, RoundsToNearestEven) {
  EXPECT_EQ(nn::to_bf16(1.0f), 0x3f80);
  EXPECT_EQ(nn::from_bf16(nn::to_bf16(1.0f)), 1.0f);
  // 1 + 2^-8 is halfway between 1 and 1 + 2^-7: ties go to the even mantissa (1).
  EXPECT_EQ(nn::from_bf16(nn::to_bf16(1.0f + 1.0f / 256)), 1.0f);
  // 1 + 3 * 2^-8 is halfway between 1 + 2^-7 and 1 + 2^-6: to the even one, 1 + 2^-6.
  EXPECT_EQ(nn::from_bf16(nn::to_bf16(1.0f + 3.0f / 256)), 1.0f + 1.0f / 64);
  EXPECT_EQ(nn::from_bf16(nn::to_bf16(-2.5f)), -2.5f);
  EXPECT_TRUE(std::isnan(nn::from_bf16(nn::to_bf16(std::nanf("")))));
  // The vector path and the scalar one agree (normal numbers).
  std::vector<float> v(1000);
  Rng rng(9);
  for (auto& f : v) f = static_cast<float>(rng.normal() * 100);
  std::vector<nn::Bf16> h(v.size());
  nn::to_bf16(v.data(), h.data(), static_cast<Index>(v.size()));
  for (std::size_t i = 0; i < v.size(); ++i) EXPECT_EQ(h[i], nn::to_bf16(v[i])) << i;
}

// A network inside run_tasks (as the twin critics, the value heads and T and g run): its one-thread
// workspace must not take the enclosing team for its own (the tasks' networks differ, so their
// barriers would never match: a hang), and gives what it gives alone.
TEST(Backend, NetworksInsideParallelTasksNeitherHangNorChange) {
  set_threads(2);
  Rng rng(12);
  std::array<nn::Mlp<float>, 2> nets{nn::Mlp<float>({5, 64, 64, 3}, Activation::Swish),
                                     nn::Mlp<float>({5, 64, 2}, Activation::ReLU)};
  for (auto& n : nets) n.init_pytorch_default(rng);
  const Matrix<double> x = Matrix<double>::Random(5, 256);
  std::array<Result, 2> alone, in_tasks;
  for (int k = 0; k < 2; ++k) alone[k] = run(nets[k], x, Matrix<double>::Ones(nets[k].out_dim(), 256));
  sdv::run_tasks(2, [&](int k) { in_tasks[k] = run(nets[k], x, Matrix<double>::Ones(nets[k].out_dim(), 256)); });
  for (int k = 0; k < 2; ++k) {
    EXPECT_LT(rel_err(in_tasks[k].y, alone[k].y), 1e-5);
    EXPECT_LT(rel_err(in_tasks[k].grads, alone[k].grads), 1e-5);
  }
  set_threads(1);
}
