#pragma once
// The SDV pipeline (Algorithm 1): phase 1 fits the value functions, the transition model and the
// guidance model on the dataset (advantage-weighted); phase 2 trains SAC in an MBPO loop on the
// learned MDP with double-validation reward shaping, evaluating on the real environment.
//
// One Rng per purpose (initialisation, phase-1 sampling, rollouts, SAC sampling, evaluation),
// all derived from the seed, so that changing e.g. the evaluation budget does not reshuffle
// training.
#include <sdv/algo/learned_mdp.hpp>
#include <sdv/algo/rollout.hpp>
#include <sdv/algo/sdv_config.hpp>
#include <sdv/algo/sdv_models.hpp>
#include <sdv/algo/weighted_mle.hpp>
#include <sdv/data/dataset.hpp>
#include <sdv/data/mixed_sampler.hpp>
#include <sdv/data/normalizer.hpp>
#include <sdv/data/replay_buffer.hpp>
#include <sdv/envs/environment.hpp>
#include <sdv/rl/evaluate.hpp>
#include <sdv/rl/sac.hpp>
#include <sdv/value/expectile_value_learner.hpp>

#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

namespace sdv::algo {

struct ModelLogRow {
  std::int64_t step = 0;
  value::ValueLosses value;
  MleStepResult transition, guidance;
  double holdout_t_nll = NAN, holdout_t_mse = NAN, holdout_g_nll = NAN, holdout_g_mse = NAN;
};

struct PolicyLogRow {
  std::int64_t epoch = 0, step = 0;
  rl::SacLosses sac;
  RolloutStats rollout;
  rl::EvalResult eval;
  bool evaluated = false;
};

struct SdvReport {
  std::vector<std::int64_t> eval_steps;
  std::vector<double> eval_returns, eval_scores;
  double final_score = NAN, best_score = NAN, final_return = NAN;
  double phase1_seconds = 0, phase2_seconds = 0;
};

/// Converts a dataset (double) into a replay buffer (S), optionally normalising states and
/// rescaling rewards. `skip` marks transitions to leave out (e.g. a holdout set).
template <class S>
data::ReplayBuffer<S> to_buffer(const data::Dataset& d, const data::Normalizer<S>* norm, const data::RewardScale& rs,
                                const std::vector<std::uint8_t>* skip = nullptr) {
  Index n = d.size();
  if (skip)
    for (auto s : *skip) n -= s;
  data::ReplayBuffer<S> b(d.obs_dim(), d.act_dim(), std::max<Index>(n, 1));
  Vector<S> o(d.obs_dim()), no(d.obs_dim());
  for (Index i = 0; i < d.size(); ++i) {
    if (skip && (*skip)[static_cast<std::size_t>(i)]) continue;
    o = d.observations.col(i).cast<S>();
    no = d.next_observations.col(i).cast<S>();
    if (norm) {
      norm->normalize(o);
      norm->normalize(no);
    }
    b.add(o, d.actions.col(i), rs.apply(d.rewards(i)), no, d.done(i) ? 1.0 : 0.0);
  }
  return b;
}

template <envs::Environment Env, class Termination, class S = float>
class SdvPipeline {
 public:
  SdvPipeline(SdvConfig cfg, const data::Dataset& dataset, Env env, Termination term)
      : cfg_(std::move(cfg)), dataset_(&dataset), env_(std::move(env)), term_(std::move(term)),
        rng_init_(cfg_.seed * 8 + 1), rng_model_(cfg_.seed * 8 + 2), rng_rollout_(cfg_.seed * 8 + 3),
        rng_sac_(cfg_.seed * 8 + 4), rng_eval_(cfg_.seed * 8 + 5) {
    cfg_.value.batch_size = cfg_.sac.batch_size = cfg_.batch_size;
    cfg_.validate();
    const char* w = "SdvPipeline";
    data::validate(dataset, "dataset");
    require(dataset.obs_dim() == env_.obs_dim() && dataset.act_dim() == env_.act_dim(),
            "dataset and environment dimensions disagree", w,
            "obs " + to_text(env_.obs_dim()) + ", act " + to_text(env_.act_dim()) + " (environment)",
            "obs " + to_text(dataset.obs_dim()) + ", act " + to_text(dataset.act_dim()) + " (dataset)");
    require(cfg_.models.obs_dim == env_.obs_dim() && cfg_.models.act_dim == env_.act_dim(),
            "config dimensions differ from the environment's", w, to_text(env_.obs_dim()), to_text(cfg_.models.obs_dim));
    if (cfg_.reward_scaling == RewardScaling::Iql) reward_scale_ = data::fit_iql_reward_scale(dataset);
    if (cfg_.reward_scaling == RewardScaling::MaxAbs) {
      const double m = dataset.rewards.cwiseAbs().maxCoeff();
      require(m > 0, "cannot scale rewards by their maximum: all rewards are 0", "SdvPipeline", "a non-zero reward", "0");
      reward_scale_.scale = 1.0 / m;
    }
    data::Normalizer<S> norm = cfg_.normalize_states ? data::Normalizer<S>::fit(dataset.observations)
                                                     : data::Normalizer<S>(dataset.obs_dim());
    models_ = SdvModels<S>(cfg_.models, std::move(norm), rng_init_);
    WeightedMleConfig mle{cfg_.alpha, cfg_.w_max, cfg_.model_lr};
    t_trainer_ = WeightedMleTrainer<S>(models_.transition, mle);
    g_trainer_ = WeightedMleTrainer<S>(models_.guidance, mle);
    if (uses_values()) values_.emplace(cfg_.value, rng_init_);
    sac_ = rl::Sac<S>(cfg_.sac, rng_init_);
  }

  // The trainers point at the models: a pipeline stays where it was built.
  SdvPipeline(const SdvPipeline&) = delete;
  SdvPipeline& operator=(const SdvPipeline&) = delete;

  const SdvConfig& config() const { return cfg_; }
  SdvModels<S>& models() { return models_; }
  rl::Sac<S>& sac() { return sac_; }
  const data::RewardScale& reward_scale() const { return reward_scale_; }
  const SdvReport& report() const { return report_; }
  /// Value functions are needed only to weight the model losses.
  bool uses_values() const { return cfg_.alpha != 0.0; }

  /// Phase 1 (Algorithm 1, lines 2-8). `on_log` gets a row every log_every steps.
  void train_models(const std::function<void(const ModelLogRow&)>& on_log = {}) {
    const auto t0 = std::chrono::steady_clock::now();
    const Index B = cfg_.batch_size, O = cfg_.models.obs_dim, A = cfg_.models.act_dim;
    std::vector<std::uint8_t> holdout(static_cast<std::size_t>(dataset_->size()), 0);
    if (cfg_.holdout_fraction > 0)
      for (auto& h : holdout) h = rng_model_.uniform() < cfg_.holdout_fraction ? 1 : 0;
    auto train = to_buffer<S>(*dataset_, &models_.state_norm, reward_scale_, &holdout);
    std::optional<data::ReplayBuffer<S>> held;
    if (cfg_.holdout_fraction > 0) {
      for (auto& h : holdout) h = 1 - h;
      held.emplace(to_buffer<S>(*dataset_, &models_.state_norm, reward_scale_, &holdout));
    }
    data::TransitionBatch<S> batch;
    batch.resize(O, A, B);
    typename models::GaussianMlp<S>::Workspace tws, gws;
    models_.transition.prepare(tws, B);
    models_.guidance.prepare(gws, B);
    Matrix<S> t_target(O + 1, B), g_target(O, B);
    Vector<S> adv_t(B), adv_g(B);
    ModelLogRow row;
    for (std::int64_t step = 1; step <= cfg_.model_steps; ++step) {
      train.sample(rng_model_, batch);
      if (values_) {
        row.value = values_->update(batch);
        values_->advantages(batch, adv_t, adv_g);
      }
      models_.targets(batch.obs, batch.next_obs, batch.reward, t_target, g_target);
      tws.net.input.topRows(O) = batch.obs;
      tws.net.input.bottomRows(A) = batch.act;
      row.transition = t_trainer_.step(tws, t_target, values_ ? &adv_t : nullptr);
      gws.net.input = batch.obs;
      row.guidance = g_trainer_.step(gws, g_target, values_ ? &adv_g : nullptr);
      if (!std::isfinite(row.transition.loss) || !std::isfinite(row.guidance.loss) ||
          !std::isfinite(row.value.v_loss) || !std::isfinite(row.value.q_loss))
        throw DivergenceError("non-finite loss in phase 1", "model training step " + to_text(step),
                              "finite losses", "T " + to_text(row.transition.loss) + ", g " + to_text(row.guidance.loss) +
                                                   ", V " + to_text(row.value.v_loss) + ", Q " + to_text(row.value.q_loss));
      if (on_log && (step % cfg_.log_every == 0 || step == cfg_.model_steps)) {
        row.step = step;
        if (held) holdout_metrics(*held, row);
        on_log(row);
      }
    }
    report_.phase1_seconds = seconds_since(t0);
  }

  /// Phase 2 (Algorithm 1, lines 9-19). `on_epoch` gets a row after every epoch.
  void train_policy(const std::function<void(const PolicyLogRow&)>& on_epoch = {}) {
    const auto t0 = std::chrono::steady_clock::now();
    auto real = to_buffer<S>(*dataset_, nullptr, reward_scale_);
    ShapingConfig shaping = cfg_.shaping;
    const Vector<S> scaled = dataset_->rewards.unaryExpr([&](double r) { return reward_scale_.apply(r); }).template cast<S>();
    shaping.r_min = static_cast<double>(scaled.minCoeff());
    shaping.r_max = static_cast<double>(scaled.maxCoeff());
    LearnedMdp<S, Termination> mdp(models_, shaping, term_);
    Rollout<S, Termination> rollout(cfg_.rollout, mdp);
    data::ReplayBuffer<S> model_buffer(cfg_.models.obs_dim, cfg_.models.act_dim, cfg_.model_buffer_capacity);
    data::MixedSampler<S> sampler(cfg_.real_fraction);
    data::TransitionBatch<S> batch;
    batch.resize(cfg_.models.obs_dim, cfg_.models.act_dim, cfg_.batch_size);
    PolicyLogRow row;
    for (std::int64_t epoch = 1; epoch <= cfg_.epochs; ++epoch) {
      row = PolicyLogRow{};
      row.epoch = epoch;
      row.rollout = rollout.run(sac_.actor(), real, model_buffer, rng_rollout_);
      for (std::int64_t s = 0; s < cfg_.steps_per_epoch; ++s) {
        sampler.sample(real, model_buffer, rng_sac_, batch);
        row.sac = sac_.update(batch, rng_sac_);
      }
      if (!std::isfinite(row.sac.critic_loss) || !std::isfinite(row.sac.actor_loss))
        throw DivergenceError("non-finite SAC loss", "policy training epoch " + to_text(epoch), "finite losses",
                              "critic " + to_text(row.sac.critic_loss) + ", actor " + to_text(row.sac.actor_loss));
      row.step = epoch * cfg_.steps_per_epoch;
      if (epoch % cfg_.eval_every == 0 || epoch == cfg_.epochs) {
        row.eval = evaluate_policy();
        row.evaluated = true;
        report_.eval_steps.push_back(row.step);
        report_.eval_returns.push_back(row.eval.mean);
        report_.eval_scores.push_back(row.eval.normalized_mean);
        report_.final_score = row.eval.normalized_mean;
        report_.final_return = row.eval.mean;
        report_.best_score = std::isnan(report_.best_score) ? row.eval.normalized_mean
                                                           : std::max(report_.best_score, row.eval.normalized_mean);
      }
      if (on_epoch) on_epoch(row);
    }
    report_.phase2_seconds = seconds_since(t0);
  }

  rl::EvalResult evaluate_policy() {
    return rl::evaluate(env_, [&](const Eigen::VectorXd& o, Eigen::VectorXd& a) { sac_.act(o, a, true, rng_eval_); },
                        cfg_.eval_episodes, rng_eval_);
  }

 private:
  static double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }

  void holdout_metrics(const data::ReplayBuffer<S>& held, ModelLogRow& row) {
    const Index n = std::min<Index>(held.size(), 4096), O = cfg_.models.obs_dim, A = cfg_.models.act_dim;
    data::TransitionBatch<S> b;
    b.resize(O, A, n);
    Rng r(12345);  // the same holdout sample every time, independent of training
    held.sample(r, b);
    Matrix<S> tt(O + 1, n), gt(O, n);
    models_.targets(b.obs, b.next_obs, b.reward, tt, gt);
    typename models::GaussianMlp<S>::Workspace tws, gws;
    Matrix<S> tin(O + A, n);
    tin.topRows(O) = b.obs;
    tin.bottomRows(A) = b.act;
    models_.transition.forward(tws, tin);
    models_.guidance.forward(gws, b.obs);
    row.holdout_t_nll = models_.transition.nll(tws, tt);
    row.holdout_g_nll = models_.guidance.nll(gws, gt);
    row.holdout_t_mse = static_cast<double>((tws.mean - tt).squaredNorm()) / static_cast<double>(n);
    row.holdout_g_mse = static_cast<double>((gws.mean - gt).squaredNorm()) / static_cast<double>(n);
  }

  SdvConfig cfg_;
  const data::Dataset* dataset_;
  Env env_;
  Termination term_;
  Rng rng_init_, rng_model_, rng_rollout_, rng_sac_, rng_eval_;
  data::RewardScale reward_scale_;
  SdvModels<S> models_;
  WeightedMleTrainer<S> t_trainer_, g_trainer_;
  std::optional<value::ExpectileValueLearner<S>> values_;
  rl::Sac<S> sac_;
  SdvReport report_;
};

}  // namespace sdv::algo
