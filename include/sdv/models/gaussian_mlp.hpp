#pragma once
// Diagonal Gaussian whose mean (and optionally log-variance) an MLP computes from the input:
// the model class behind SDV's transition and guidance models.
//
// Two variance modes:
//  * StateIndependent (the SDV authors' choice, default): one learned log-std vector, clamped to
//    [min_log_std, max_log_std] (gradient passes only inside the range, as torch.clamp).
//  * StateDependent (MBPO style): the MLP also outputs a raw log-variance h, bounded softly by
//    learned vectors: lv = max - softplus(max - h); lv = min + softplus(lv - min); the loss adds
//    bound_penalty * (sum(max) - sum(min)) so the bounds tighten.
//
// Loss: weighted mean over the batch of the per-sample negative log-likelihood summed over
// output dimensions, L = (1/B) sum_i w_i * NLL_i.
#include <sdv/core/checks.hpp>
#include <sdv/core/rng.hpp>
#include <sdv/nn/adam.hpp>
#include <sdv/nn/mlp.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

namespace sdv::models {

enum class VarianceMode : std::uint8_t { StateIndependent = 0, StateDependent = 1 };

/// "independent" | "dependent": the value `v` of `flag` (named in the error, located at `where`).
inline VarianceMode variance_mode_from_string(const std::string& v, const std::string& flag, const std::string& where) {
  if (v == "independent") return VarianceMode::StateIndependent;
  if (v == "dependent") return VarianceMode::StateDependent;
  throw InvalidArgument("unknown " + flag + " '" + v + "'", where, "independent or dependent", v);
}

struct GaussianMlpConfig {
  Index in_dim = 1;
  Index out_dim = 1;
  Index width = 256;
  int depth = 3;
  nn::Activation hidden = nn::Activation::Swish;
  VarianceMode variance = VarianceMode::StateIndependent;
  double min_log_std = -5.0, max_log_std = 2.0;        // StateIndependent clamp
  double init_log_std = 0.0;                           // StateIndependent initial value
  double max_logvar_init = 0.5, min_logvar_init = -10.0;  // StateDependent soft bounds
  double bound_penalty = 0.01;

  void validate(const char* where) const {
    require(in_dim >= 1 && out_dim >= 1, "model dimensions must be positive", where, ">= 1",
            to_text(std::min(in_dim, out_dim)));
    require(width >= 1 && depth >= 0, "invalid hidden layers", where, "width >= 1, depth >= 0",
            "width " + to_text(width) + ", depth " + to_text(depth));
    require(min_log_std < max_log_std, "log-std range is empty", where, "min < max",
            to_text(min_log_std) + " >= " + to_text(max_log_std));
    require(min_logvar_init < max_logvar_init, "log-variance bounds are empty", where, "min < max",
            to_text(min_logvar_init) + " >= " + to_text(max_logvar_init));
  }
};

template <class S = float>
class GaussianMlp {
 public:
  using Scalar = S;
  using Net = nn::Mlp<S>;

  struct Workspace {
    typename Net::Workspace net;
    Matrix<S> mean;     // out x B
    Matrix<S> log_std;  // out x B (StateDependent) or out x 1 (StateIndependent)
    Index batch = -1;
  };

  GaussianMlp() = default;
  explicit GaussianMlp(const GaussianMlpConfig& cfg) : cfg_(cfg) {
    cfg_.validate("GaussianMlp");
    const bool sd = cfg_.variance == VarianceMode::StateDependent;
    net_ = Net::make(cfg_.in_dim, cfg_.width, cfg_.depth, sd ? 2 * cfg_.out_dim : cfg_.out_dim,
                     cfg_.hidden, nn::Activation::Identity, sd ? 2 * cfg_.out_dim : cfg_.out_dim);
    reset_extra();
  }

  void init_pytorch_default(Rng& rng) {
    net_.init_pytorch_default(rng);
    reset_extra();
  }

  const GaussianMlpConfig& config() const { return cfg_; }
  Index in_dim() const { return cfg_.in_dim; }
  Index out_dim() const { return cfg_.out_dim; }
  Net& net() { return net_; }
  const Net& net() const { return net_; }
  Vector<S>& params() { return net_.params(); }
  const Vector<S>& params() const { return net_.params(); }
  Vector<S>& grads() { return net_.grads(); }
  bool state_dependent() const { return cfg_.variance == VarianceMode::StateDependent; }

  /// The raw learned log-std parameters (StateIndependent) before clamping.
  auto raw_log_std() { return net_.extra_params().head(cfg_.out_dim); }
  auto max_logvar() { return net_.extra_params().head(cfg_.out_dim); }
  auto min_logvar() { return net_.extra_params().tail(cfg_.out_dim); }

  void prepare(Workspace& ws, Index batch, nn::Use use = nn::Use::Train) const {
    net_.prepare(ws.net, batch, use);
    if (ws.batch == batch) return;
    ws.mean.resize(cfg_.out_dim, batch);
    ws.log_std.resize(cfg_.out_dim, state_dependent() ? batch : 1);
    ws.batch = batch;
  }

  /// Computes mean and log-std for the batch x (in x B).
  template <class Derived>
  void forward(Workspace& ws, const Eigen::MatrixBase<Derived>& x) const {
    check_rows(x, in_dim(), "model input", "GaussianMlp::forward");
    prepare(ws, x.cols(), ws.net.use);
    ws.net.input = x;
    forward_prepared(ws);
  }

  /// Forward with ws.net.input already filled (after prepare).
  void forward_prepared(Workspace& ws) const {
    const Matrix<S>& out = net_.forward_prepared(ws.net);
    const Index d = cfg_.out_dim;
    ws.mean = out.topRows(d);
    const auto extra = net_.extra_params();
    if (!state_dependent()) {
      for (Index i = 0; i < d; ++i)
        ws.log_std(i, 0) = std::clamp(extra(i), static_cast<S>(cfg_.min_log_std),
                                      static_cast<S>(cfg_.max_log_std));
      return;
    }
    for (Index j = 0; j < out.cols(); ++j)
      for (Index i = 0; i < d; ++i) {
        const S mx = extra(i), mn = extra(d + i), h = out(d + i, j);
        const S lv1 = mx - softplus(mx - h);
        ws.log_std(i, j) = S(0.5) * (mn + softplus(lv1 - mn));
      }
  }

  /// Weighted NLL of targets y (out x B) under the last forward pass; its gradient is written
  /// into the parameter gradients (overwritten). `weights` (B entries) may be null for all 1.
  /// Returns the loss, including the soft-bound penalty in StateDependent mode. Allocates nothing.
  template <class DY>
  S loss_and_backward(Workspace& ws, const Eigen::MatrixBase<DY>& y, const Vector<S>* weights) {
    const Index d = cfg_.out_dim, B = ws.batch;
    check_shape(y, d, B, "model target", "GaussianMlp::loss_and_backward");
    if (weights && weights->size() != B)
      throw InvalidArgument("wrong number of sample weights", "GaussianMlp::loss_and_backward",
                            to_text(B), to_text(weights->size()));
    const double half_log_2pi = 0.5 * std::log(2.0 * std::numbers::pi);
    const S inv_b = S(1) / static_cast<S>(B);
    auto& dout = ws.net.dz.back();  // gradient of the loss w.r.t. the MLP output
    auto extra_g = net_.extra_grads();
    const auto extra = net_.extra_params();
    extra_g.setZero();
    double loss = 0;
    if (!state_dependent()) {
      for (Index j = 0; j < B; ++j) {
        const S w = (weights ? (*weights)(j) : S(1)) * inv_b;
        for (Index i = 0; i < d; ++i) {
          const S ls = ws.log_std(i, 0);
          const S inv_var = std::exp(S(-2) * ls);
          const S diff = ws.mean(i, j) - y(i, j);
          const S sq = diff * diff * inv_var;
          loss += static_cast<double>(w) * (0.5 * sq + ls + half_log_2pi);
          dout(i, j) = w * diff * inv_var;
          extra_g(i) += w * (S(1) - sq);
        }
      }
      // torch.clamp passes the gradient only where min <= raw <= max.
      for (Index i = 0; i < d; ++i)
        if (extra(i) < static_cast<S>(cfg_.min_log_std) || extra(i) > static_cast<S>(cfg_.max_log_std))
          extra_g(i) = S(0);
    } else {
      const auto& out = ws.net.a.back();
      for (Index j = 0; j < B; ++j) {
        const S w = (weights ? (*weights)(j) : S(1)) * inv_b;
        for (Index i = 0; i < d; ++i) {
          const S mx = extra(i), mn = extra(d + i), h = out(d + i, j);
          const S su = sigmoid(mx - h);             // d lv1 / d h
          const S lv1 = mx - softplus(mx - h);
          const S sv = sigmoid(lv1 - mn);           // d lv / d lv1
          const S lv = S(2) * ws.log_std(i, j);
          const S inv_var = std::exp(-lv);
          const S diff = ws.mean(i, j) - y(i, j);
          const S sq = diff * diff * inv_var;
          loss += static_cast<double>(w) * (0.5 * (sq + lv) + half_log_2pi);
          dout(i, j) = w * diff * inv_var;
          const S g_lv = w * S(0.5) * (S(1) - sq);
          dout(d + i, j) = g_lv * sv * su;
          extra_g(i) += g_lv * sv * (S(1) - su);
          extra_g(d + i) += g_lv * (S(1) - sv);
        }
      }
      const S pen = static_cast<S>(cfg_.bound_penalty);
      loss += static_cast<double>(pen) * static_cast<double>(extra.head(d).sum() - extra.tail(d).sum());
      extra_g.head(d).array() += pen;
      extra_g.tail(d).array() -= pen;
    }
    // The layers write their own gradients; the extra gradients set above sit in the tail of the
    // same vector and are left alone.
    net_.backward_prepared(ws.net, nn::ParamGrad::Overwrite);
    return static_cast<S>(loss);
  }

  /// Mean NLL per sample of y under the last forward pass (no gradients; for holdout reports).
  template <class DY>
  double nll(const Workspace& ws, const Eigen::MatrixBase<DY>& y) const {
    const double half_log_2pi = 0.5 * std::log(2.0 * std::numbers::pi);
    double total = 0;
    for (Index j = 0; j < ws.batch; ++j)
      for (Index i = 0; i < cfg_.out_dim; ++i) {
        const double ls = ws.log_std(i, state_dependent() ? j : 0);
        const double z = (ws.mean(i, j) - y(i, j)) * std::exp(-ls);
        total += 0.5 * z * z + ls + half_log_2pi;
      }
    return total / static_cast<double>(ws.batch);
  }

  /// out = mean + std * eps with eps ~ N(0, I) drawn from rng (after forward).
  template <class DO>
  void sample(const Workspace& ws, Rng& rng, Eigen::MatrixBase<DO>& out) const {
    check_shape(out, cfg_.out_dim, ws.batch, "sample output", "GaussianMlp::sample");
    // The noise is drawn column by column, as out(i, j) = mean + sigma * normal() in that order.
    for (Index j = 0; j < ws.batch; ++j) {
      const Index c = state_dependent() ? j : 0;
      rng.fill_normal(&out.derived().coeffRef(0, j), cfg_.out_dim);
      out.col(j).array() = ws.mean.col(j).array() + ws.log_std.col(c).array().exp() * out.col(j).array();
    }
  }

  void write(BinaryWriter& w) const {
    w.put<std::uint8_t>(static_cast<std::uint8_t>(cfg_.variance));
    w.put<double>(cfg_.min_log_std);
    w.put<double>(cfg_.max_log_std);
    net_.write(w);
  }
  void read(BinaryReader& r) {
    const auto mode = r.get<std::uint8_t>("gaussian.variance_mode");
    const auto lo = r.get<double>("gaussian.min_log_std");
    const auto hi = r.get<double>("gaussian.max_log_std");
    if (mode != static_cast<std::uint8_t>(cfg_.variance))
      throw IoError("variance mode in file differs", r.name(),
                    state_dependent() ? "state-dependent" : "state-independent",
                    mode == 1 ? "state-dependent" : mode == 0 ? "state-independent" : "unknown code");
    if (lo != cfg_.min_log_std || hi != cfg_.max_log_std)
      throw IoError("log-std range in file differs", r.name(),
                    "[" + to_text(cfg_.min_log_std) + ", " + to_text(cfg_.max_log_std) + "]",
                    "[" + to_text(lo) + ", " + to_text(hi) + "]");
    net_.read(r);
  }

 private:
  static S softplus(S x) { return std::max(x, S(0)) + std::log1p(std::exp(-std::abs(x))); }
  static S sigmoid(S x) { return S(1) / (S(1) + std::exp(-x)); }

  void reset_extra() {
    const Index d = cfg_.out_dim;
    if (state_dependent()) {
      net_.extra_params().head(d).setConstant(static_cast<S>(cfg_.max_logvar_init));
      net_.extra_params().tail(d).setConstant(static_cast<S>(cfg_.min_logvar_init));
    } else {
      net_.extra_params().setConstant(static_cast<S>(cfg_.init_log_std));
    }
  }

  GaussianMlpConfig cfg_;
  Net net_;
};

}  // namespace sdv::models
