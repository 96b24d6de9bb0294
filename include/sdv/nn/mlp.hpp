#pragma once
// Multi-layer perceptron with hand-written backward pass.
//
// All weights and biases live in one flat parameter vector (and gradients in a second one of the
// same layout), so Adam, Polyak averaging and serialisation are single vector operations. A layer
// l is a view into it: W_l (out x in, column-major) followed by b_l (out).
//
// Activations of a batch live in a Workspace owned by the caller, sized once per batch size, so a
// network can run at several batch sizes (training, rollouts, evaluation) and forward/backward
// never allocate once the workspace has its size.
#include <sdv/core/binary_io.hpp>
#include <sdv/core/checks.hpp>
#include <sdv/core/error.hpp>
#include <sdv/core/parallel.hpp>
#include <sdv/core/rng.hpp>
#include <sdv/core/types.hpp>
#include <sdv/nn/activation.hpp>
#include <sdv/nn/bf16.hpp>
#include <sdv/nn/compute.hpp>
#include <sdv/nn/gemm.hpp>
#include <sdv/nn/transpose.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace sdv::nn {

/// What backward does with parameter gradients.
enum class ParamGrad { Overwrite, Accumulate, Skip };

/// What a workspace is for. Train keeps what backward needs (pre-activations) and computes in the
/// network's training precision. ForwardOnly (targets inside a training step) and Infer (rollouts,
/// evaluation) never run backward, so with the oneDNN backend bias and activation are fused into
/// the product as post-ops; ForwardOnly computes in the training precision, Infer in the
/// inference precision.
enum class Use : std::uint8_t { Train, ForwardOnly, Infer };

template <class S = float>
class Mlp {
 public:
  using Scalar = S;

  /// Per-batch activations and gradient buffers for one network.
  struct Workspace {
    Matrix<S> input;               // in x B; filled by forward(ws, x) or by the caller
    std::vector<Matrix<S>> z;      // pre-activations (for Swish layers: sigmoid(pre-activation))
    std::vector<Matrix<S>> a;      // activations; a.back() is the output
    std::vector<Matrix<S>> dz;     // gradient with respect to pre-activations
    std::vector<Matrix<S>> db_part;  // per-thread partial bias gradients (out x threads)
    std::vector<GemmArena<S>> arenas;  // one per thread
    Index batch = -1;
    int threads = 0;
    // What the workspace was prepared for (prepare() redoes it when the network's settings change).
    Compute compute;
    Use use = Use::Train;
    bool bf16 = false;   // products on bf16 operands (oneDNN)
    bool fused = false;  // bias and activation as oneDNN post-ops (no pre-activations kept)
    std::vector<Bf16Matrix> wb;   // bf16 weights per layer (bf16 only)
    std::vector<Bf16Matrix> ab;   // bf16 input of each layer: ab[0] the input, ab[l] = a[l-1]
    std::vector<Bf16Matrix> dzb;  // bf16 dz per layer (bf16 training only)
    // Per layer, the layer's input transposed (batch x in), for layers whose weight gradient
    // dZ A^T runs faster as dZ (A^T) on an explicit copy (empty for the others; see prepare()).
    std::vector<Matrix<S>> at;
  };

  Mlp() = default;

  /// sizes = {in, hidden..., out}; hidden layers use `hidden`, the last layer `output`.
  /// `extra` trailing parameters (not used by the layers) may be reserved for a module built on
  /// top, e.g. a learned log-std vector, so that one optimiser and one file cover everything.
  Mlp(std::vector<Index> sizes, Activation hidden, Activation output = Activation::Identity,
      Index extra = 0)
      : sizes_(std::move(sizes)), hidden_(hidden), output_(output), extra_(extra) {
    if (sizes_.size() < 2)
      throw InvalidArgument("an MLP needs at least an input and an output size", "Mlp",
                            ">= 2 sizes", to_text(sizes_.size()));
    Index n = 0;
    for (std::size_t l = 0; l + 1 < sizes_.size(); ++l) {
      if (sizes_[l] < 1 || sizes_[l + 1] < 1)
        throw InvalidArgument("layer sizes must be positive", "Mlp", ">= 1",
                              to_text(std::min(sizes_[l], sizes_[l + 1])));
      offsets_.push_back(n);
      n += sizes_[l + 1] * sizes_[l] + sizes_[l + 1];
    }
    require(extra >= 0, "extra parameter count must be non-negative", "Mlp", ">= 0", to_text(extra));
    n += extra;
    params_.setZero(n);
    grads_.setZero(n);
  }

  /// Convenience: in -> depth x width (hidden activation) -> out.
  static Mlp make(Index in, Index width, int depth, Index out, Activation hidden,
                  Activation output = Activation::Identity, Index extra = 0) {
    std::vector<Index> s{in};
    for (int i = 0; i < depth; ++i) s.push_back(width);
    s.push_back(out);
    return Mlp(std::move(s), hidden, output, extra);
  }

  /// PyTorch's nn.Linear default: W and b uniform in +-1/sqrt(fan_in).
  void init_pytorch_default(Rng& rng) {
    for (Index l = 0; l < num_layers(); ++l) {
      const double bound = 1.0 / std::sqrt(static_cast<double>(sizes_[l]));
      auto w = weight(l);
      for (Index j = 0; j < w.cols(); ++j)
        for (Index i = 0; i < w.rows(); ++i) w(i, j) = static_cast<S>(rng.uniform(-bound, bound));
      auto b = bias(l);
      for (Index i = 0; i < b.size(); ++i) b(i) = static_cast<S>(rng.uniform(-bound, bound));
    }
  }

  Index in_dim() const { return sizes_.front(); }
  Index out_dim() const { return sizes_.back(); }
  Index num_layers() const { return static_cast<Index>(sizes_.size()) - 1; }
  Index num_params() const { return params_.size(); }
  Index num_extra() const { return extra_; }
  auto extra_params() { return params_.tail(extra_); }
  auto extra_params() const { return params_.tail(extra_); }
  auto extra_grads() { return grads_.tail(extra_); }
  const std::vector<Index>& sizes() const { return sizes_; }
  Activation hidden_activation() const { return hidden_; }
  Activation output_activation() const { return output_; }
  Activation activation(Index l) const { return l + 1 == num_layers() ? output_ : hidden_; }

  Vector<S>& params() { return params_; }
  const Vector<S>& params() const { return params_; }
  Vector<S>& grads() { return grads_; }
  const Vector<S>& grads() const { return grads_; }
  void zero_grad() { grads_.setZero(); }

  /// Backend and precisions of this network's products (nn/compute.hpp). Throws InvalidArgument if
  /// this build or CPU cannot run them. Workspaces follow on their next use.
  void set_compute(const Compute& c) {
    c.validate("Mlp::set_compute");
    compute_ = c;
  }
  const Compute& compute() const { return compute_; }

  Eigen::Map<Matrix<S>> weight(Index l) { return {params_.data() + offsets_[l], sizes_[l + 1], sizes_[l]}; }
  Eigen::Map<const Matrix<S>> weight(Index l) const { return {params_.data() + offsets_[l], sizes_[l + 1], sizes_[l]}; }
  Eigen::Map<Vector<S>> bias(Index l) { return {params_.data() + offsets_[l] + sizes_[l + 1] * sizes_[l], sizes_[l + 1]}; }
  Eigen::Map<const Vector<S>> bias(Index l) const { return {params_.data() + offsets_[l] + sizes_[l + 1] * sizes_[l], sizes_[l + 1]}; }
  Eigen::Map<Matrix<S>> weight_grad(Index l) { return {grads_.data() + offsets_[l], sizes_[l + 1], sizes_[l]}; }
  Eigen::Map<Vector<S>> bias_grad(Index l) { return {grads_.data() + offsets_[l] + sizes_[l + 1] * sizes_[l], sizes_[l + 1]}; }

  /// FLOPs of one forward pass per sample (2 per multiply-add).
  double forward_flops_per_sample() const {
    double f = 0;
    for (Index l = 0; l < num_layers(); ++l) f += 2.0 * sizes_[l] * sizes_[l + 1];
    return f;
  }

  /// Sizes `ws` for `batch` columns, the current thread count, this network's compute settings and
  /// the use. Does nothing (and allocates nothing) if already so. Keeps ws.input's contents when
  /// its size does not change.
  void prepare(Workspace& ws, Index batch, Use use = Use::Train) const {
    const int T = threads_for(batch);
    if (ws.batch == batch && ws.threads == T && static_cast<Index>(ws.a.size()) == num_layers() &&
        ws.input.rows() == in_dim() && ws.compute == compute_ && ws.use == use)
      return;
    const auto L = static_cast<std::size_t>(num_layers());
    GemmArena<S> proto;
    proto.set_backend(compute_.backend);
    const bool dnnl = proto.uses_dnnl();
    const Precision precision = use == Use::Infer ? compute_.inference : compute_.training;
    ws.compute = compute_;
    ws.use = use;
    ws.bf16 = dnnl && precision == Precision::BF16;
    ws.fused = dnnl && use != Use::Train;
    ws.wb.resize(ws.bf16 ? L : 0);
    ws.ab.resize(ws.bf16 ? L : 0);
    ws.dzb.resize(ws.bf16 && use == Use::Train ? L : 0);
    ws.input.resize(in_dim(), batch);
    ws.z.resize(L);
    ws.a.resize(L);
    ws.dz.resize(L);
    ws.db_part.resize(L);
    ws.at.resize(L);
    ws.arenas.assign(static_cast<std::size_t>(T), proto);
    for (std::size_t l = 0; l < L; ++l) {
      const Index out = sizes_[l + 1], in = sizes_[l];
      // Fused workspaces keep no pre-activations or gradients; bf16 ones keep their hidden
      // activations in bf16 only.
      const bool last = l + 1 == L;
      ws.z[l].resize(ws.fused ? 0 : out, ws.fused ? 0 : batch);
      ws.a[l].resize(out, (ws.fused && ws.bf16 && !last) ? 0 : batch);
      ws.dz[l].resize(out, use == Use::Train || last ? batch : 0);
      ws.db_part[l].resize(out, T);
      const bool at = use == Use::Train && transposes_input(ws.arenas[0], l, batch, T, ws.bf16);
      ws.at[l].resize(at ? batch : 0, at ? in : 0);
      if (ws.bf16) {
        ws.wb[l].resize(out, in);
        ws.ab[l].resize(in, batch);
        if (use == Use::Train) ws.dzb[l].resize(out, batch);
      }
      if (dnnl) continue;  // oneDNN's primitives are made on first use and need no Eigen buffers
      for (int t = 0; t < T; ++t) {
        const Index cols = split_range(batch, T, t).second, rows = split_range(out, T, t).second;
        ws.arenas[t].reserve(out, cols, in);     // forward: Z = W A
        ws.arenas[t].reserve(rows, in, batch);   // dW rows = dZ A^T
        ws.arenas[t].reserve(in, cols, out);     // dA = W^T dZ
      }
    }
    ws.batch = batch;
    ws.threads = T;
  }

  /// Forward pass of `x` (in x B). Keeps what backward needs in `ws`; returns the output (out x B).
  template <class Derived>
  const Matrix<S>& forward(Workspace& ws, const Eigen::MatrixBase<Derived>& x) const {
    check_rows(x, in_dim(), "MLP input", "Mlp::forward");
    prepare(ws, x.cols(), ws.use);
    ws.input = x;
    return forward_prepared(ws);
  }

  /// Forward pass of ws.input, which the caller filled after prepare(ws, B).
  /// With T threads, each thread carries its own block of columns through every layer.
  const Matrix<S>& forward_prepared(Workspace& ws) const {
    if (ws.compute != compute_) prepare(ws, ws.batch, ws.use);
    if (ws.bf16)  // the weights as bf16 operands, once per pass
      for (Index l = 0; l < num_layers(); ++l)
        to_bf16(params_.data() + offsets_[l], ws.wb[l].data(), sizes_[l + 1] * sizes_[l]);
    const int T = ws.threads;
    parallel_region(T, [&](int me, int team) {
      // The work is cut into T parts when the workspace is prepared; the team that runs it may be
      // smaller (inside another parallel region it is one thread), so each thread takes every
      // team-th part. The parts, and so the results, do not depend on the team.
      for (int part = me; part < T; part += team) {
        const auto [c0, nc] = split_range(ws.batch, T, part);
        if (ws.fused) forward_columns_fused(ws, ws.arenas[part], c0, nc);
        else forward_columns(ws, ws.arenas[part], c0, nc);
      }
    });
    return ws.a.back();
  }

  /// Backward pass for the forward pass held in `ws`. `d_out` is dLoss/dOutput (out x B).
  /// Parameter gradients are written, added or skipped as `mode` says; if `d_in` is given it
  /// receives dLoss/dInput (in x B).
  template <class Derived>
  void backward(Workspace& ws, const Eigen::MatrixBase<Derived>& d_out, ParamGrad mode,
                Matrix<S>* d_in = nullptr) {
    check_shape(d_out, out_dim(), ws.batch, "output gradient", "Mlp::backward");
    ws.dz.back() = d_out;
    backward_prepared(ws, mode, d_in);
  }

  /// Backward pass with dLoss/dOutput already in ws.dz.back().
  ///
  /// Per layer, each thread (1) multiplies its columns of dZ by the activation derivative and
  /// sums them into its partial bias gradient (the fused pass); after one barrier it (2) forms
  /// its rows of dW = dZ A^T and of db from the partials, in a fixed order so the result does not
  /// depend on scheduling, and (3) its columns of dA = W^T dZ, which are all the next layer's
  /// step (1) of this thread reads.
  void backward_prepared(Workspace& ws, ParamGrad mode, Matrix<S>* d_in = nullptr) {
    if (ws.use != Use::Train)
      throw InvalidArgument("backward on a workspace prepared for forward passes only", "Mlp::backward",
                            "a workspace prepared with Use::Train", ws.use == Use::Infer ? "Use::Infer" : "Use::ForwardOnly");
    if (ws.compute != compute_)
      throw InvalidArgument("the network's compute settings changed between forward and backward",
                            "Mlp::backward", "the settings of the forward pass", "other settings");
    const int T = ws.threads;
    if (d_in && (d_in->rows() != in_dim() || d_in->cols() != ws.batch)) d_in->resize(in_dim(), ws.batch);
    parallel_region(T, [&](int me, int team) {
      for (Index l = num_layers() - 1; l >= 0; --l) {
        auto& dz = ws.dz[l];
        const Index out = sizes_[l + 1], in = sizes_[l];
        for (int part = me; part < T; part += team) {
          const auto [c0, nc] = split_range(ws.batch, T, part);
          activation_backward(l, ws, c0, nc, part, mode != ParamGrad::Skip);
          if (ws.bf16) to_bf16_columns(dz.data(), ws.dzb[l].data(), out, out, c0, nc);
          if (mode != ParamGrad::Skip && ws.at[l].size() > 0) {
            const Matrix<S>& a_in = l == 0 ? ws.input : ws.a[l - 1];
            transpose(a_in.data() + c0 * in, in, in, nc, ws.at[l].data() + c0, ws.batch);
          }
        }
        if (mode != ParamGrad::Skip && team > 1) barrier();
        for (int part = me; part < T; part += team) {
          auto& arena = ws.arenas[part];
          if (mode != ParamGrad::Skip) {
            const auto [r0, nr] = split_range(out, T, part);
            const Matrix<S>& a_in = l == 0 ? ws.input : ws.a[l - 1];
            S* gw = grads_.data() + offsets_[l];
            if (ws.bf16)
              bf16_product(arena, nr, in, ws.batch, false, true, ws.dzb[l].data() + r0, out, ws.ab[l].data(), in,
                           gw + r0, out, mode == ParamGrad::Accumulate);
            else if (ws.at[l].size() > 0)
              arena.template gemm<Eigen::ColMajor, Eigen::ColMajor>(
                  nr, in, ws.batch, dz.data() + r0, out, ws.at[l].data(), ws.batch, gw + r0, out,
                  mode == ParamGrad::Accumulate);
            else
              arena.template gemm<Eigen::ColMajor, Eigen::RowMajor>(
                  nr, in, ws.batch, dz.data() + r0, out, a_in.data(), in, gw + r0, out,
                  mode == ParamGrad::Accumulate);
            S* gb = gw + out * in;
            for (Index i = r0; i < r0 + nr; ++i) {
              S sum = mode == ParamGrad::Accumulate ? gb[i] : S(0);
              for (int p = 0; p < T; ++p) sum += ws.db_part[l](i, p);
              gb[i] = sum;
            }
          }
          const auto [c0, nc] = split_range(ws.batch, T, part);
          Matrix<S>* dst = l > 0 ? &ws.dz[l - 1] : d_in;
          if (dst && ws.bf16)
            bf16_product(arena, in, nc, out, true, false, ws.wb[l].data(), out, ws.dzb[l].data() + c0 * out, out,
                         dst->data() + c0 * in, in, false);
          else if (dst)
            arena.template gemm<Eigen::RowMajor, Eigen::ColMajor>(
                in, nc, out, params_.data() + offsets_[l], out, dz.data() + c0 * out, out,
                dst->data() + c0 * in, in, false);
        }
        // The next layer's step (1) reads only this thread's columns of dA, written just above,
        // unless parts were shared out unevenly; then wait for everyone.
        if (team > 1 && team != T) barrier();
      }
    });
  }

  // --- serialisation -----------------------------------------------------------------------
  void write(BinaryWriter& w) const {
    w.put<std::uint32_t>(static_cast<std::uint32_t>(sizes_.size()));
    for (Index s : sizes_) w.put<std::uint64_t>(static_cast<std::uint64_t>(s));
    w.put<std::uint8_t>(static_cast<std::uint8_t>(hidden_));
    w.put<std::uint8_t>(static_cast<std::uint8_t>(output_));
    w.put<std::uint32_t>(sizeof(S));
    w.put<std::uint64_t>(static_cast<std::uint64_t>(extra_));
    w.put_matrix(params_);
  }

  /// Reads parameters into this network; the stored architecture must equal this one's.
  void read(BinaryReader& r) {
    const std::string arch = describe();
    const auto n = r.get<std::uint32_t>("mlp.num_sizes");
    if (n > 1024) throw IoError("implausible number of MLP layers", r.name(), "<= 1024", to_text(n));
    std::vector<Index> sizes(n);
    for (auto& s : sizes) s = static_cast<Index>(r.get<std::uint64_t>("mlp.sizes"));
    const auto h = r.get<std::uint8_t>("mlp.hidden_activation");
    const auto o = r.get<std::uint8_t>("mlp.output_activation");
    const auto scalar = r.get<std::uint32_t>("mlp.scalar_size");
    const auto extra = static_cast<Index>(r.get<std::uint64_t>("mlp.extra"));
    if (h > 3 || o > 3) throw IoError("unknown activation code in MLP", r.name(), "0..3", to_text(int(std::max(h, o))));
    std::string found = describe(sizes, Activation(h), Activation(o), extra);
    if (sizes != sizes_ || Activation(h) != hidden_ || Activation(o) != output_ || extra != extra_)
      throw IoError("MLP architecture in file differs", r.name(), arch, found);
    if (scalar != sizeof(S))
      throw IoError("MLP scalar type in file differs", r.name(), to_text(sizeof(S)) + "-byte floats",
                    to_text(scalar) + "-byte floats");
    Vector<S> p = r.get_matrix<S>("mlp.params", params_.size(), 1);
    // A NaN or infinite weight (a diverged run saved, or a corrupt file with a valid checksum)
    // would silently poison every output: refuse it here, naming where it is.
    for (Index i = 0; i < p.size(); ++i)
      if (!std::isfinite(static_cast<double>(p(i))))
        throw IoError("non-finite MLP parameter in file at index " + to_text(i), r.name(), "finite numbers",
                      to_text(p(i)));
    params_ = p;
  }

  std::string describe() const { return describe(sizes_, hidden_, output_, extra_); }

 private:
  static void barrier() {
#if defined(_OPENMP)
#pragma omp barrier
#endif
  }
  /// Small batches are not worth waking threads for.
  static int threads_for(Index batch) {
    const int t = available_threads();
    return batch >= 64 * t ? t : std::max<int>(1, std::min<Index>(t, batch / 64));
  }

  /// Whether layer l's weight gradient dW = dZ A^T goes through an explicit transpose of A.
  /// oneDNN's gemm:jit (its f32 matmul where brgemm is not available, e.g. on AVX2-only CPUs)
  /// packs a transposed right operand slowly. On a 2-core Zen 3, batch 256, calls interleaved one
  /// by one (benchmarks/product_layouts.cpp): a 256 x 256 layer's dW took 1.2-1.33x as long as on a
  /// transposed copy (8 x 8 AVX tiles, about 3% of the product), also for one thread's 128 rows of
  /// it, a 128 x 128 layer's 1.22x; 200 x 200 0.98-1.00x, and with few rows or inputs the copy is
  /// not repaid (64 x 256: 0.90x, 64 x 64: 0.98x, 18 x 256: 0.92-0.97x), hence the size limits.
  /// The choice depends only on the shapes and the implementation oneDNN picks, never on timing,
  /// so results stay deterministic. Eigen packs both layouts alike (same bits, no gain): not used.
  bool transposes_input(GemmArena<S>& arena, Index l, Index batch, int T, bool bf16) const {
#if defined(SDV_WITH_DNNL)
    if constexpr (std::is_same_v<S, float>) {
      const Index out = sizes_[l + 1], in = sizes_[l];
      const Index rows = split_range(out, T, 0).second;
      if (!arena.uses_dnnl() || bf16 || rows < 128 || in < 128 || batch < 64) return false;
      dnnl_backend::MatmulKey key;  // the product the transposed path runs (its primitive is reused)
      key.m = rows, key.n = in, key.k = batch, key.lda = out, key.ldb = batch, key.ldc = out;
      return arena.dnnl().implementation(key).rfind("gemm:jit", 0) == 0;
    }
#endif
    (void)arena, (void)l, (void)batch, (void)T, (void)bf16;
    return false;
  }

  /// C (m x n, ldc) = op(A) op(B) on bf16 operands with f32 accumulation (oneDNN only).
  static void bf16_product(GemmArena<S>& arena, Index m, Index n, Index k, bool a_t, bool b_t, const Bf16* A,
                           Index lda, const Bf16* B, Index ldb, S* C, Index ldc, bool accumulate) {
#if defined(SDV_WITH_DNNL)
    if constexpr (std::is_same_v<S, float>) {
      dnnl_backend::MatmulKey key;
      key.m = m, key.n = n, key.k = k, key.lda = lda, key.ldb = ldb, key.ldc = ldc;
      key.a_transposed = a_t, key.b_transposed = b_t, key.accumulate = accumulate;
      key.in = dnnl_backend::DType::BF16;
      arena.dnnl().run(key, A, B, C);
      return;
    }
#endif
    (void)arena, (void)m, (void)n, (void)k, (void)a_t, (void)b_t, (void)A, (void)lda, (void)B, (void)ldb,
        (void)C, (void)ldc, (void)accumulate;
    throw Error("bf16 products need the oneDNN backend", "Mlp", "a float network with backend dnnl");
  }

  /// Forward for workspaces that never run backward (oneDNN): one product per layer with the bias
  /// and the activation as post-ops, written straight into the activations (bf16 between the hidden
  /// layers when the workspace is bf16).
  void forward_columns_fused(Workspace& ws, GemmArena<S>& arena, Index c0, Index nc) const {
#if defined(SDV_WITH_DNNL)
    if constexpr (std::is_same_v<S, float>) {
      using dnnl_backend::DType;
      if (ws.bf16) to_bf16_columns(ws.input.data(), ws.ab[0].data(), in_dim(), in_dim(), c0, nc);
      for (Index l = 0; l < num_layers(); ++l) {
        const Index out = sizes_[l + 1], fan_in = sizes_[l];
        const bool last = l + 1 == num_layers();
        dnnl_backend::MatmulKey key;
        key.m = out, key.n = nc, key.k = fan_in, key.lda = out, key.ldb = fan_in, key.ldc = out;
        key.in = ws.bf16 ? DType::BF16 : DType::F32;
        key.out = ws.bf16 && !last ? DType::BF16 : DType::F32;
        key.bias = true;
        key.act = activation(l);
        const S* w = params_.data() + offsets_[l];
        const void* A = ws.bf16 ? static_cast<const void*>(ws.wb[l].data()) : static_cast<const void*>(w);
        const void* B = ws.bf16 ? static_cast<const void*>(ws.ab[l].data() + c0 * fan_in)
                                : static_cast<const void*>((l == 0 ? ws.input : ws.a[l - 1]).data() + c0 * fan_in);
        void* C = key.out == DType::BF16 ? static_cast<void*>(ws.ab[l + 1].data() + c0 * out)
                                         : static_cast<void*>(ws.a[l].data() + c0 * out);
        arena.dnnl().run(key, A, B, C, w + out * fan_in);
      }
      return;
    }
#endif
    (void)ws, (void)arena, (void)c0, (void)nc;
    throw Error("fused forward passes need the oneDNN backend", "Mlp", "a float network with backend dnnl");
  }

  /// Forward for training workspaces. Backward needs each layer's activations, and for Swish also
  /// the sigmoid of its pre-activation (kept in z). On oneDNN, layers whose derivative follows from
  /// their output alone (identity, ReLU, tanh) get bias and activation as post-ops, straight into
  /// the activations; Swish layers get the bias fused and the project's own pass for the rest.
  /// On Eigen, one pass after the product adds the bias and applies the activation.
  void forward_columns(Workspace& ws, GemmArena<S>& arena, Index c0, Index nc) const {
    const Matrix<S>* in = &ws.input;
    if (ws.bf16) to_bf16_columns(ws.input.data(), ws.ab[0].data(), in_dim(), in_dim(), c0, nc);
    for (Index l = 0; l < num_layers(); ++l) {
      auto& z = ws.z[l];
      auto& a = ws.a[l];
      const Index out = sizes_[l + 1], fan_in = sizes_[l];
      const bool swish = activation(l) == Activation::Swish;
      bool bias_done = false;
#if defined(SDV_WITH_DNNL)
      if constexpr (std::is_same_v<S, float>) {
        if (arena.uses_dnnl()) {
          dnnl_backend::MatmulKey key;
          key.m = out, key.n = nc, key.k = fan_in, key.lda = out, key.ldb = fan_in, key.ldc = out;
          key.in = ws.bf16 ? dnnl_backend::DType::BF16 : dnnl_backend::DType::F32;
          key.bias = true;
          key.act = swish ? Activation::Identity : activation(l);
          const S* w = params_.data() + offsets_[l];
          const void* A = ws.bf16 ? static_cast<const void*>(ws.wb[l].data()) : static_cast<const void*>(w);
          const void* B = ws.bf16 ? static_cast<const void*>(ws.ab[l].data() + c0 * fan_in)
                                  : static_cast<const void*>(in->data() + c0 * fan_in);
          arena.dnnl().run(key, A, B, (swish ? z : a).data() + c0 * out, w + out * fan_in);
          bias_done = true;
        }
      }
#endif
      if (!bias_done)
        arena.template gemm<Eigen::ColMajor, Eigen::ColMajor>(
            out, nc, fan_in, params_.data() + offsets_[l], out, in->data() + c0 * fan_in, fan_in,
            z.data() + c0 * out, out, false);
      const auto b = bias(l);
      switch (bias_done && !swish ? Activation::Identity : activation(l)) {
        case Activation::Identity:
          if (!bias_done)
            for (Index j = c0; j < c0 + nc; ++j) a.col(j) = z.col(j) + b;
          break;
        case Activation::ReLU:
          for (Index j = c0; j < c0 + nc; ++j) a.col(j) = (z.col(j) + b).cwiseMax(S(0));
          break;
        case Activation::Tanh:
          for (Index j = c0; j < c0 + nc; ++j) a.col(j) = (z.col(j) + b).array().tanh().matrix();
          break;
        case Activation::Swish:
          // z keeps sigmoid(pre-activation): backward needs only it and a.
          for (Index j = c0; j < c0 + nc; ++j) {
            auto zc = z.col(j).array();
            if (!bias_done) zc += b.array();
            a.col(j).array() = zc;
            zc = (S(1) + (-zc).exp()).inverse();
            a.col(j).array() *= zc;
          }
          break;
      }
      if (ws.bf16 && l + 1 < num_layers()) to_bf16_columns(a.data(), ws.ab[l + 1].data(), out, out, c0, nc);
      in = &a;
    }
  }

  void activation_backward(Index l, Workspace& ws, Index c0, Index nc, int t, bool bias_sums) const {
    auto& dz = ws.dz[l];
    const auto& z = ws.z[l];
    const auto& a = ws.a[l];
    auto part = ws.db_part[l].col(t);
    if (bias_sums) part.setZero();
    for (Index j = c0; j < c0 + nc; ++j) {
      auto d = dz.col(j).array();
      switch (activation(l)) {
        case Activation::Identity: break;
        case Activation::ReLU: d = (a.col(j).array() > S(0)).select(d, S(0)); break;
        case Activation::Tanh: d *= S(1) - a.col(j).array().square(); break;
        case Activation::Swish:  // d swish = sig + a (1 - sig)
          d *= z.col(j).array() + a.col(j).array() * (S(1) - z.col(j).array());
          break;
      }
      if (bias_sums) part.array() += d;
    }
  }

  static std::string describe(const std::vector<Index>& sizes, Activation h, Activation o, Index extra) {
    std::string s;
    for (std::size_t i = 0; i < sizes.size(); ++i) s += (i ? "-" : "") + to_text(sizes[i]);
    s += std::string(" ") + to_string(h) + "/" + to_string(o);
    if (extra) s += " +" + to_text(extra) + " extra";
    return s;
  }

  std::vector<Index> sizes_;
  std::vector<Index> offsets_;
  Activation hidden_ = Activation::ReLU;
  Activation output_ = Activation::Identity;
  Index extra_ = 0;
  Compute compute_;
  Vector<S> params_;
  Vector<S> grads_;
};

}  // namespace sdv::nn
