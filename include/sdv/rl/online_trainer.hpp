#pragma once
// Online SAC on a real environment: random actions for the first steps, then one update per
// environment step, periodic deterministic evaluation. Used by sdv_online_sac, by the dataset
// makers (medium / medium-replay behaviour policies) and by the Pendulum integration test.
#include <sdv/core/rng.hpp>
#include <sdv/data/replay_buffer.hpp>
#include <sdv/envs/environment.hpp>
#include <sdv/rl/evaluate.hpp>
#include <sdv/rl/sac.hpp>

#include <functional>

namespace sdv::rl {

struct OnlineConfig {
  std::int64_t total_steps = 20000;
  std::int64_t start_steps = 1000;   // uniform random actions before the first update
  std::int64_t eval_every = 1000;
  int eval_episodes = 10;
  Index buffer_capacity = 1000000;

  void validate() const {
    const char* w = "OnlineConfig";
    require(total_steps >= 1, "total steps must be positive", w, ">= 1", to_text(total_steps));
    require(start_steps >= 0, "start steps must be non-negative", w, ">= 0", to_text(start_steps));
    require(eval_every >= 1, "evaluation period must be positive", w, ">= 1", to_text(eval_every));
    require(eval_episodes >= 1, "evaluation episodes must be positive", w, ">= 1", to_text(eval_episodes));
    require(buffer_capacity >= 1, "buffer capacity must be positive", w, ">= 1", to_text(buffer_capacity));
  }
};

struct OnlineProgress {
  std::int64_t step = 0;
  int episodes = 0;
  double last_episode_return = 0;
  EvalResult eval;
  SacLosses losses;
};

/// Per-purpose random streams, so that e.g. evaluation never changes what training sees.
struct OnlineRngs {
  Rng env, policy, sample, eval;
  explicit OnlineRngs(std::uint64_t seed)
      : env(seed * 4 + 1), policy(seed * 4 + 2), sample(seed * 4 + 3), eval(seed * 4 + 4) {}
};

/// Trains `sac` online on `env`; transitions go into `buffer` (which the caller may keep, e.g. as
/// a medium-replay dataset). `on_eval` is called after every evaluation and may return false to
/// stop early. Returns the last progress record.
template <envs::Environment Env, class S>
OnlineProgress train_online(Env& env, Sac<S>& sac, data::ReplayBuffer<S>& buffer, const OnlineConfig& cfg,
                            OnlineRngs& rngs, const std::function<bool(const OnlineProgress&)>& on_eval = {},
                            const std::function<void(const Eigen::VectorXd& obs, const Eigen::VectorXd& act,
                                                     const envs::StepResult&)>& on_step = {}) {
  cfg.validate();
  require(env.obs_dim() == sac.config().obs_dim && env.act_dim() == sac.config().act_dim,
          "environment and agent dimensions differ", "train_online",
          "obs " + to_text(sac.config().obs_dim) + ", act " + to_text(sac.config().act_dim),
          "obs " + to_text(env.obs_dim()) + ", act " + to_text(env.act_dim()));
  data::TransitionBatch<S> batch;
  batch.resize(env.obs_dim(), env.act_dim(), sac.config().batch_size);
  OnlineProgress p;
  Eigen::VectorXd obs, next, action(env.act_dim());
  env.reset(rngs.env, obs);
  double ep_return = 0;
  for (p.step = 1; p.step <= cfg.total_steps; ++p.step) {
    if (p.step <= cfg.start_steps) {
      for (Index i = 0; i < action.size(); ++i) action(i) = rngs.policy.uniform(-1, 1);
    } else {
      sac.act(obs, action, false, rngs.policy);
    }
    const auto r = env.step(action, next);
    // A truncation (time limit) is not a termination: the value of `next` still counts.
    buffer.add(obs, action, r.reward, next, r.terminated ? 1.0 : 0.0);
    if (on_step) on_step(obs, action, r);
    ep_return += r.reward;
    if (r.terminated || r.truncated) {
      ++p.episodes;
      p.last_episode_return = ep_return;
      ep_return = 0;
      env.reset(rngs.env, obs);
    } else {
      obs.swap(next);
    }
    if (p.step > cfg.start_steps && buffer.size() >= 1) {
      buffer.sample(rngs.sample, batch);
      p.losses = sac.update(batch, rngs.sample);
    }
    if (p.step % cfg.eval_every == 0 || p.step == cfg.total_steps) {
      p.eval = evaluate(env, [&](const Eigen::VectorXd& o, Eigen::VectorXd& a) { sac.act(o, a, true, rngs.eval); },
                        cfg.eval_episodes, rngs.eval);
      if (on_eval && !on_eval(p)) break;
    }
  }
  if (p.step > cfg.total_steps) p.step = cfg.total_steps;
  return p;
}

}  // namespace sdv::rl
