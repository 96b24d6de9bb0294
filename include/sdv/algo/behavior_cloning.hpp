#pragma once
// Behaviour cloning: the plain baseline of offline RL. The policy is the same tanh-Gaussian actor
// SDV's SAC trains (so it is saved, loaded and evaluated the same way); BC fits its deterministic
// action tanh(mu(s)) to the dataset's actions by mean squared error. MSE rather than the
// Gaussian likelihood of atanh(a): D4RL actions sit on the bounds +-1, where atanh is infinite.
#include <sdv/core/binary_io.hpp>
#include <sdv/core/error.hpp>
#include <sdv/nn/adam.hpp>
#include <sdv/rl/tanh_gaussian_actor.hpp>

namespace sdv::algo {

template <class S = float>
class BehaviorCloning {
 public:
  /// Trains `actor` in place (it must outlive this object) with Adam at `lr`, batches of `batch`.
  BehaviorCloning(rl::TanhGaussianActor<S>& actor, double lr, Index batch)
      : actor_(&actor), opt_(actor.net().num_params(), {.lr = lr}) {
    require(lr > 0, "BC learning rate must be positive", "BehaviorCloning", "> 0", to_text(lr));
    require(batch >= 1, "BC batch size must be positive", "BehaviorCloning", ">= 1", to_text(batch));
    actor.prepare(ws_, batch);
    d_action_.resize(actor.act_dim(), batch);
    d_logp_ = Vector<S>::Zero(batch);
  }

  /// One gradient step on observations (obs x B) and dataset actions (act x B, in [-1, 1]);
  /// returns the loss mean_j sum_i (tanh(mu_ij) - a_ij)^2 before the step. Allocates nothing.
  double step(const Matrix<S>& obs, const Matrix<S>& act) {
    const double loss = loss_and_gradients(obs, act);
    opt_.step(actor_->net().params(), actor_->net().grads());
    return loss;
  }

  /// The loss and its gradient in the actor's parameter gradients (for tests and for step).
  double loss_and_gradients(const Matrix<S>& obs, const Matrix<S>& act) {
    const Index B = ws_.batch;
    if (obs.cols() != B || act.cols() != B || obs.rows() != actor_->obs_dim() || act.rows() != actor_->act_dim())
      throw InvalidArgument("BC batch has the wrong shape", "BehaviorCloning::step",
                            to_text(actor_->obs_dim()) + "/" + to_text(actor_->act_dim()) + " x " + to_text(B),
                            to_text(obs.rows()) + "/" + to_text(act.rows()) + " x " + to_text(obs.cols()));
    ws_.net.input = obs;
    actor_->forward_prepared(ws_, nullptr);  // deterministic: a = tanh(mu)
    const S scale = S(2) / static_cast<S>(B);
    double loss = 0;
    for (Index j = 0; j < B; ++j)
      for (Index i = 0; i < d_action_.rows(); ++i) {
        const S d = ws_.action(i, j) - act(i, j);
        loss += static_cast<double>(d * d);
        d_action_(i, j) = scale * d;
      }
    // With eps = 0 the log-std outputs get no gradient from the action, and log_prob is unused.
    actor_->backward(ws_, d_action_, d_logp_);
    return loss / static_cast<double>(B);
  }

  void write(BinaryWriter& w) const { opt_.write(w); }
  void read(BinaryReader& r) { opt_.read(r); }

 private:
  rl::TanhGaussianActor<S>* actor_;
  nn::Adam<S> opt_;
  typename rl::TanhGaussianActor<S>::Workspace ws_;
  Matrix<S> d_action_;
  Vector<S> d_logp_;
};

}  // namespace sdv::algo
