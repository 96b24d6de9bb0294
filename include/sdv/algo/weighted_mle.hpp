#pragma once
// Advantage-weighted maximum likelihood (SDV Eq. 10-11): trains any Gaussian MLP with
// L = -(1/B) sum_i w_i log p(y_i | x_i),  w_i = min(exp(alpha * A_i), w_max),
// weights computed without gradient and not normalised. alpha = 0 is plain MLE; negative alpha
// prefers low-advantage data (pessimistic models).
#include <sdv/core/error.hpp>
#include <sdv/models/gaussian_mlp.hpp>
#include <sdv/nn/adam.hpp>

#include <algorithm>
#include <cmath>

namespace sdv::algo {

struct WeightedMleConfig {
  double alpha = 10.0;
  double w_max = 100.0;
  double lr = 1e-4;

  void validate(const char* where) const {
    require(std::isfinite(alpha), "advantage weight alpha must be finite", where, "a finite number", to_text(alpha));
    require(w_max > 0, "weight clip w_max must be positive", where, "> 0", to_text(w_max));
    require(lr > 0, "model learning rate must be positive", where, "> 0", to_text(lr));
  }
};

/// w_i = min(exp(alpha * A_i), w_max). exp overflowing to +inf is clipped like any large value.
template <class S>
void advantage_weights(const Vector<S>& adv, double alpha, double w_max, Vector<S>& w) {
  w.resize(adv.size());
  if (alpha == 0.0) {
    w.setOnes();
    return;
  }
  const S a = static_cast<S>(alpha), cap = static_cast<S>(w_max);
  for (Index i = 0; i < adv.size(); ++i) w(i) = std::min(std::exp(a * adv(i)), cap);
}

struct MleStepResult {
  double loss = 0;
  double mean_weight = 1;
};

template <class S = float>
class WeightedMleTrainer {
 public:
  WeightedMleTrainer() = default;
  WeightedMleTrainer(models::GaussianMlp<S>& model, const WeightedMleConfig& cfg)
      : model_(&model), cfg_(cfg), opt_(model.params().size(), {.lr = cfg.lr}) {
    cfg_.validate("WeightedMleTrainer");
  }

  const WeightedMleConfig& config() const { return cfg_; }
  nn::Adam<S>& optimizer() { return opt_; }

  /// One step on the inputs already in ws.net.input (after model.prepare(ws, B)) and targets y.
  /// `advantages` may be null when alpha = 0. Allocates nothing once `weights_` has its size.
  MleStepResult step(typename models::GaussianMlp<S>::Workspace& ws, const Matrix<S>& y,
                     const Vector<S>* advantages) {
    MleStepResult r;
    const Vector<S>* w = nullptr;
    if (cfg_.alpha != 0.0) {
      if (!advantages) throw InvalidArgument("advantages are required when alpha != 0", "WeightedMleTrainer::step");
      advantage_weights(*advantages, cfg_.alpha, cfg_.w_max, weights_);
      r.mean_weight = static_cast<double>(weights_.mean());
      w = &weights_;
    }
    model_->forward_prepared(ws);
    r.loss = static_cast<double>(model_->loss_and_backward(ws, y, w));
    opt_.step(model_->params(), model_->grads());
    return r;
  }

  void write(BinaryWriter& w) const { opt_.write(w); }
  void read(BinaryReader& r) { opt_.read(r); }

 private:
  models::GaussianMlp<S>* model_ = nullptr;
  WeightedMleConfig cfg_;
  nn::Adam<S> opt_;
  Vector<S> weights_;
};

}  // namespace sdv::algo
