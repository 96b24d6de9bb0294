#pragma once
// What the guidance model asks for, acted out (issue 14's diagnostics): at each state the follower
// takes the action whose predicted next state -- T's mean -- lies nearest g's mean, the action
// the double-validation penalty of Eq. 4 pays least for. Run in the real environment, its score
// says how good the behaviour is that g suggests (an advantage-weighted g should suggest better
// than the data's), apart from SAC, the reward and model exploitation; the distance it reaches
// says how far g's suggestion is from anything T thinks an action can do.
//
// The search is random shooting with refinement: `candidates` actions uniform in [-1, 1]^A, then
// rounds of as many around the best so far with shrinking spread, all through one batched T pass
// per round.
#include <sdv/algo/reward_shaper.hpp>
#include <sdv/algo/sdv_models.hpp>
#include <sdv/core/error.hpp>
#include <sdv/core/rng.hpp>
#include <sdv/envs/environment.hpp>
#include <sdv/rl/evaluate.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace sdv::algo {

struct FollowerConfig {
  Index candidates = 512;
  std::vector<double> refine_spread = {0.1, 0.02};  // std of each refinement round around the best
  PenaltyNorm norm = PenaltyNorm::L2;

  void validate(const char* where) const {
    require(candidates >= 1, "the follower needs at least one candidate action", where, ">= 1", to_text(candidates));
    for (double s : refine_spread)
      require(s > 0 && std::isfinite(s), "refinement spread must be positive", where, "> 0", to_text(s));
  }
};

template <class S>
class GuidanceFollower {
 public:
  GuidanceFollower(const SdvModels<S>& models, FollowerConfig cfg) : m_(&models), cfg_(std::move(cfg)) {
    cfg_.validate("GuidanceFollower");
    const Index O = m_->cfg.obs_dim, A = m_->cfg.act_dim, C = cfg_.candidates;
    in_.resize(O + A, C);
    s_n_.resize(O, 1);
    best_.resize(A);
    m_->transition.prepare(tw_, C, nn::Use::Infer);  // forward only: no activations kept for backward
    m_->guidance.prepare(gw_, 1, nn::Use::Infer);
  }

  /// The action for raw state `obs` (in [-1, 1]^A); `distance` gets the distance it reaches.
  const Vector<double>& act(const Eigen::VectorXd& obs, Rng& rng, double& distance) {
    const Index O = m_->cfg.obs_dim, A = m_->cfg.act_dim, C = cfg_.candidates;
    s_n_.col(0) = obs.cast<S>();
    m_->state_norm.normalize(s_n_);
    m_->guidance.forward(gw_, s_n_);
    distance = std::numeric_limits<double>::infinity();
    for (std::size_t round = 0; round <= cfg_.refine_spread.size(); ++round) {
      for (Index j = 0; j < C; ++j) {
        in_.col(j).head(O) = s_n_.col(0);
        for (Index i = 0; i < A; ++i) {
          const double a = round == 0 ? rng.uniform(-1, 1) : best_(i) + cfg_.refine_spread[round - 1] * rng.normal();
          in_(O + i, j) = static_cast<S>(std::clamp(a, -1.0, 1.0));
        }
      }
      m_->transition.forward(tw_, in_);
      for (Index j = 0; j < C; ++j) {
        // T and g predict the same target (s' or s' - s): their difference is that of next states.
        const auto diff = tw_.mean.col(j).head(O) - gw_.mean.col(0);
        const double d = cfg_.norm == PenaltyNorm::L2 ? static_cast<double>(diff.norm())
                                                      : static_cast<double>(diff.template lpNorm<1>());
        if (d < distance) {
          distance = d;
          for (Index i = 0; i < A; ++i) best_(i) = static_cast<double>(in_(O + i, j));
        }
      }
    }
    return best_;
  }

 private:
  const SdvModels<S>* m_;
  FollowerConfig cfg_;
  Matrix<S> in_, s_n_;
  Vector<double> best_;
  typename models::GaussianMlp<S>::Workspace tw_, gw_;
};

struct FollowerResult {
  std::vector<double> returns, scores;  // per episode: return and D4RL-normalised score
  double mean_score = 0, mean_distance = 0, mean_length = 0;
};

/// Runs the follower for `episodes` episodes in `env` (resets from `rng`), through rl::evaluate.
template <envs::Environment Env, class S>
FollowerResult evaluate_follower(const SdvModels<S>& models, const Env& env, int episodes, const FollowerConfig& cfg,
                                 Rng& rng) {
  require(env.obs_dim() == models.cfg.obs_dim && env.act_dim() == models.cfg.act_dim,
          "environment and models dimensions disagree", "evaluate_follower",
          "obs " + to_text(models.cfg.obs_dim) + ", act " + to_text(models.cfg.act_dim) + " (models)",
          "obs " + to_text(env.obs_dim()) + ", act " + to_text(env.act_dim()) + " (environment)");
  GuidanceFollower<S> follower(models, cfg);
  double dist_sum = 0;
  const rl::EvalResult e = rl::evaluate(
      env,
      [&](const Eigen::VectorXd& obs, Eigen::VectorXd& action) {
        double d = 0;
        action = follower.act(obs, rng, d);
        dist_sum += d;
      },
      episodes, rng);
  FollowerResult r;
  r.returns = e.returns;
  for (double ret : e.returns) r.scores.push_back(envs::normalized_score(ret, env.reference_returns()));
  r.mean_score = e.normalized_mean;
  r.mean_length = e.mean_length;
  r.mean_distance = dist_sum / (e.mean_length * episodes);
  return r;
}

}  // namespace sdv::algo
