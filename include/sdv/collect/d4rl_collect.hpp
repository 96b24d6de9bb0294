#pragma once
// D4RL-style dataset collection on any envs::Environment (Fu et al. 2020):
//   random         a randomly initialised SAC actor, sampled stochastically;
//   medium         SAC trained online until its deterministic evaluation reaches a target
//                  normalised score (D4RL: about 1/3 of expert), then sampled stochastically;
//   medium-replay  everything that SAC's replay buffer held when that training stopped;
//   expert         SAC trained to a higher target, sampled stochastically;
//   medium-expert  medium followed by expert, the same number of transitions from each.
// Collected episodes start from reset; the data is recorded as the environment returned it, with
// `terminals` for terminations and `timeouts` for truncations (and for the cut at the end of the
// collection), so value targets never treat a time limit as a terminal state.
// It trains SAC, so it lives in collect/, a layer above rl/ and envs/ (it was data/collect.hpp,
// the one include that ran upward; that header now only includes this one). The names stay in
// sdv::data, so code written against the old header compiles unchanged.
#include <sdv/core/error.hpp>
#include <sdv/core/rng.hpp>
#include <sdv/core/types.hpp>
#include <sdv/data/dataset.hpp>
#include <sdv/data/replay_buffer.hpp>
#include <sdv/envs/environment.hpp>
#include <sdv/rl/evaluate.hpp>
#include <sdv/rl/online_trainer.hpp>
#include <sdv/rl/sac.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace sdv::data {

/// What a collection is doing, for progress lines.
struct CollectEvent {
  enum class Phase { Train, Collect };
  Phase phase = Phase::Collect;
  std::string kind;        // the behaviour policy: "random", "medium" or "expert"
  std::int64_t step = 0;   // environment steps done in this phase
  std::int64_t total = 0;  // planned steps (for training: the cap)
  double score = std::numeric_limits<double>::quiet_NaN();  // Train: the evaluation judged against
                                                            // the target (CollectConfig::target_band)
  bool done = false;       // the phase's last event
  // Train only (CollectConfig::fallback_patience): `gave_up` on the last training event, when no
  // judged score came nearer the target for that many evaluations; then one more event with
  // `fallback` set: step = the nearest policy's step, score = its level on the confirming
  // episodes, `confirmed` whether that is within the tolerance (the data are collected with it).
  bool gave_up = false;
  bool fallback = false;
  bool confirmed = false;
};
using CollectObserver = std::function<void(const CollectEvent&)>;

/// Rolls `policy(obs, action)` in `env` for `n_steps` transitions, resetting (with `rng`) at every
/// episode end. Actions are clipped to [-1, 1] before the step and stored clipped, so the data
/// holds what the environment executed. terminals = terminated; timeouts = truncated, and the
/// last transition is a timeout unless it is terminal: the collection cut that episode, it did not
/// end it. Metadata gets env.name() and `kind`; the behaviour score is left unknown (NaN), seed 0.
/// `on_progress(done, total)` is called every `progress_every` transitions and at the end.
template <envs::Environment Env, class Policy>
Dataset collect_policy(Env env, Policy&& policy, Index n_steps, Rng& rng, const std::string& kind,
                       const std::function<void(Index, Index)>& on_progress = {},
                       Index progress_every = 10000) {
  static constexpr const char* where = "collect_policy";
  require(n_steps >= 1, "nothing to collect", where, ">= 1 transition", to_text(n_steps));
  require(progress_every >= 1, "progress period must be positive", where, ">= 1", to_text(progress_every));
  const Index od = env.obs_dim(), ad = env.act_dim();
  Dataset d;
  d.observations.resize(od, n_steps);
  d.actions.resize(ad, n_steps);
  d.next_observations.resize(od, n_steps);
  d.rewards.resize(n_steps);
  d.terminals.assign(static_cast<std::size_t>(n_steps), 0);
  d.timeouts.assign(static_cast<std::size_t>(n_steps), 0);
  Eigen::VectorXd obs, next, action(ad);
  env.reset(rng, obs);
  for (Index i = 0; i < n_steps; ++i) {
    policy(static_cast<const Eigen::VectorXd&>(obs), action);
    envs::validate_action(action, ad, where);
    action = action.cwiseMax(-1.0).cwiseMin(1.0);
    const envs::StepResult r = env.step(action, next);
    check_rows(obs, od, "observation from the environment", where);
    check_rows(next, od, "next observation from the environment", where);
    d.observations.col(i) = obs;
    d.actions.col(i) = action;
    d.next_observations.col(i) = next;
    d.rewards(i) = r.reward;
    const auto k = static_cast<std::size_t>(i);
    d.terminals[k] = r.terminated;
    d.timeouts[k] = !r.terminated && (r.truncated || i + 1 == n_steps);
    if (r.terminated || r.truncated) env.reset(rng, obs);
    else obs.swap(next);
    if (on_progress && ((i + 1) % progress_every == 0 || i + 1 == n_steps)) on_progress(i + 1, n_steps);
  }
  d.metadata.env = env.name();
  d.metadata.kind = kind;
  validate(d, where);
  return d;
}

/// `a` followed by `b` (same dimensions), e.g. medium-expert. `a`'s last transition becomes a
/// timeout unless terminal, so that `episodes` never joins its last episode to `b`'s first.
/// Metadata is `a`'s with `kind`; the behaviour score is the mean of the two weighted by size.
inline Dataset concatenate(const Dataset& a, const Dataset& b, const std::string& kind) {
  static constexpr const char* where = "concatenate";
  require(a.size() >= 1 && b.size() >= 1, "cannot concatenate an empty dataset", where,
          ">= 1 transition in each", to_text(a.size()) + " and " + to_text(b.size()));
  require(a.obs_dim() == b.obs_dim() && a.act_dim() == b.act_dim(),
          "datasets have different dimensions", where,
          "obs " + to_text(a.obs_dim()) + ", act " + to_text(a.act_dim()),
          "obs " + to_text(b.obs_dim()) + ", act " + to_text(b.act_dim()));
  detail::check_lengths(a, where);
  detail::check_lengths(b, where);
  const Index na = a.size(), nb = b.size(), n = na + nb;
  Dataset d;
  d.observations.resize(a.obs_dim(), n);
  d.observations << a.observations, b.observations;
  d.actions.resize(a.act_dim(), n);
  d.actions << a.actions, b.actions;
  d.next_observations.resize(a.obs_dim(), n);
  d.next_observations << a.next_observations, b.next_observations;
  d.rewards.resize(n);
  d.rewards << a.rewards, b.rewards;
  d.terminals = a.terminals;
  d.terminals.insert(d.terminals.end(), b.terminals.begin(), b.terminals.end());
  d.timeouts = a.timeouts;
  d.timeouts.insert(d.timeouts.end(), b.timeouts.begin(), b.timeouts.end());
  const auto last = static_cast<std::size_t>(na - 1);
  if (!d.terminals[last]) d.timeouts[last] = 1;
  d.metadata = a.metadata;
  d.metadata.kind = kind;
  d.metadata.behavior_score = (static_cast<double>(na) * a.metadata.behavior_score +
                               static_cast<double>(nb) * b.metadata.behavior_score) /
                              static_cast<double>(n);
  return d;
}

struct CollectConfig {
  Index n_steps = 50000;                 // transitions in each random / medium / expert dataset
  double medium_target = 100.0 / 3.0;    // normalised score that ends medium training (D4RL)
  double expert_target = 95.0;           // normalised score that ends expert training
  // How a training run is judged against its target. Off (band 0): the deterministic evaluation
  // reaching the target stops it, as D4RL describes its recipe; the stochastic policy that then
  // collects scores lower (hopper: 31.8 for a target of 33.3). On (band > 0): the *collecting*
  // (stochastic) policy is evaluated at every evaluation, and training stops once it scores within
  // +-target_band of the target on cfg.online.eval_episodes and again on confirm_episodes fresh
  // episodes, so that the data land at the target's level (D4RL v2's dataset tables). A run that
  // passes above the band keeps training (SAC's scores swing back through it) until the cap.
  // Judging costs target_episodes stochastic episodes per evaluation; while the last judged score
  // is more than far_below under the target, only every far_stride-th evaluation is judged.
  double target_band = 0;
  int target_episodes = 10;
  int confirm_episodes = 30;
  double far_below = 10;
  int far_stride = 5;
  // When the band is not met (SAC can jump over it and stay above: hopper on an AVX2 machine went
  // from 20 to 76 within 1 000 steps and stayed at 53-90 for 80 000 more): every judged evaluation
  // within fallback_tolerance of the target is confirmed on confirm_episodes fresh episodes, and a
  // confirmed level within the tolerance and nearer than any before keeps a copy of the actor.
  // After fallback_patience judged evaluations without a nearer one, or at the step cap, training
  // stops and the nearest copy collects the data; the replay is the buffer up to its step. 0: off
  // (train to the cap), the default, so that every dataset made before stays the same.
  double fallback_tolerance = 3;
  int fallback_patience = 0;
  std::int64_t max_train_steps = 100000; // cap on each training run (= largest medium-replay)
  // obs_dim / act_dim are taken from the environment. The behaviour SAC keeps the update order
  // the datasets were made with so far (actor -> alpha -> critic), so that a seed still gives the
  // same dataset after the SDV pipeline's SAC moved to the authors' order (issue 14).
  rl::SacConfig sac = [] {
    rl::SacConfig c;
    c.order = rl::SacUpdateOrder::ActorAlphaCritic;
    return c;
  }();
  // total_steps and buffer_capacity are set from max_train_steps: medium-replay needs the whole
  // buffer, so nothing may be overwritten.
  rl::OnlineConfig online{.total_steps = 100000, .start_steps = 1000, .eval_every = 250,
                          .eval_episodes = 10, .buffer_capacity = 100000};
  int behavior_episodes = 100;           // stochastic evaluation episodes for behaviour scores
  Index progress_every = 10000;          // collection steps between progress events
  std::uint64_t seed = 0;

  void validate() const {
    const char* w = "CollectConfig";
    require(n_steps >= 1, "dataset size must be positive", w, ">= 1", to_text(n_steps));
    require(std::isfinite(medium_target) && std::isfinite(expert_target),
            "target scores must be finite", w, "finite numbers",
            to_text(medium_target) + ", " + to_text(expert_target));
    require(max_train_steps >= 1, "training step cap must be positive", w, ">= 1", to_text(max_train_steps));
    require(behavior_episodes >= 1, "behaviour evaluation needs episodes", w, ">= 1", to_text(behavior_episodes));
    require(progress_every >= 1, "progress period must be positive", w, ">= 1", to_text(progress_every));
    require(std::isfinite(target_band) && target_band >= 0, "target band must be >= 0", w, ">= 0",
            to_text(target_band));
    require(confirm_episodes >= 1, "confirmation needs episodes", w, ">= 1", to_text(confirm_episodes));
    require(target_episodes >= 1, "judging needs episodes", w, ">= 1", to_text(target_episodes));
    require(far_stride >= 1, "judging stride must be positive", w, ">= 1", to_text(far_stride));
    require(std::isfinite(far_below), "far_below must be finite", w, "a number", to_text(far_below));
    require(std::isfinite(fallback_tolerance) && fallback_tolerance >= 0, "fallback tolerance must be >= 0", w, ">= 0",
            to_text(fallback_tolerance));
    require(fallback_patience >= 0, "fallback patience must be >= 0", w, ">= 0", to_text(fallback_patience));
  }
};

/// What a trained behaviour policy produced.
struct TrainedCollection {
  Dataset data;    // n_steps transitions of the trained stochastic policy (kind)
  Dataset replay;  // the replay buffer at the stopping point (kind + "-replay")
  std::int64_t train_steps = 0;  // environment steps of training (= replay.size(), but with a fallback)
  double train_score = 0;        // the last deterministic evaluation, normalised
  double stochastic_score = std::numeric_limits<double>::quiet_NaN();  // last stochastic evaluation
                                                                        // (target_band > 0 only)
  bool reached_target = false;   // false: stopped at the step cap
  bool fallback = false;         // the data come from the nearest earlier policy (CollectConfig)
  std::int64_t fallback_from = 0;  // the training step of that policy (= replay.size())
};

namespace detail {

inline rl::SacConfig sac_config_for(rl::SacConfig c, Index obs_dim, Index act_dim) {
  c.obs_dim = obs_dim;
  c.act_dim = act_dim;
  return c;
}

inline std::function<void(Index, Index)> collect_progress(const CollectObserver& observer,
                                                          const std::string& kind) {
  if (!observer) return {};
  return [observer, kind](Index done, Index total) {
    CollectEvent e;
    e.phase = CollectEvent::Phase::Collect;
    e.kind = kind;
    e.step = done;
    e.total = total;
    e.done = done == total;
    observer(e);
  };
}

/// The replay buffer (filled in insertion order, never wrapped) as a Dataset, with the flags that
/// the buffer does not keep.
template <class S>
Dataset replay_dataset(const ReplayBuffer<S>& buffer, const std::vector<std::uint8_t>& terminated,
                       const std::vector<std::uint8_t>& truncated, Index count = -1) {
  // `count`: the first count transitions only (the buffer never wrapped, so they are the first
  // count steps of training); -1: all.
  require(static_cast<Index>(terminated.size()) == buffer.size() && static_cast<Index>(truncated.size()) == buffer.size(),
          "step records and replay buffer differ in length", "replay_dataset",
          to_text(buffer.size()) + " steps", to_text(terminated.size()) + " steps");
  const Index n = count < 0 ? buffer.size() : std::min(count, buffer.size());
  Dataset d;
  d.observations.resize(buffer.obs_dim(), n);
  d.actions.resize(buffer.act_dim(), n);
  d.next_observations.resize(buffer.obs_dim(), n);
  d.rewards.resize(n);
  d.terminals.assign(terminated.begin(), terminated.begin() + n);
  d.timeouts.assign(static_cast<std::size_t>(n), 0);
  for (Index i = 0; i < n; ++i) {
    d.observations.col(i) = buffer.obs(i).template cast<double>();
    d.actions.col(i) = buffer.act(i).template cast<double>();
    d.next_observations.col(i) = buffer.next_obs(i).template cast<double>();
    d.rewards(i) = static_cast<double>(buffer.reward(i));
    const auto k = static_cast<std::size_t>(i);
    d.timeouts[k] = !terminated[k] && (truncated[k] || i + 1 == n);
  }
  return d;
}

}  // namespace detail

/// The data's level: the normalised mean return of its complete episodes (DatasetMetadata::data_score).
template <envs::Environment Env>
double data_level(const Dataset& d, const Env& env) {
  return envs::normalized_score(mean_complete_episode_return(d), env.reference_returns());
}

/// The `random` dataset: a randomly initialised SAC actor (cfg.sac's architecture, initialised
/// from `seed`), sampled stochastically, as D4RL's random datasets are. The behaviour score is
/// that policy's mean return over cfg.behavior_episodes fresh episodes, normalised.
template <envs::Environment Env>
Dataset collect_random(const Env& env, const CollectConfig& cfg, std::uint64_t seed,
                       const CollectObserver& observer = {}) {
  cfg.validate();
  Rng rng(seed);
  Rng init = rng.split(), env_rng = rng.split(), act_rng = rng.split(), eval_rng = rng.split();
  rl::Sac<float> sac(detail::sac_config_for(cfg.sac, env.obs_dim(), env.act_dim()), init);
  Dataset d = collect_policy(
      env, [&](const Eigen::VectorXd& o, Eigen::VectorXd& a) { sac.act(o, a, false, act_rng); },
      cfg.n_steps, env_rng, "random", detail::collect_progress(observer, "random"), cfg.progress_every);
  d.metadata.behavior_score =
      rl::evaluate(env, [&](const Eigen::VectorXd& o, Eigen::VectorXd& a) { sac.act(o, a, false, act_rng); },
                   cfg.behavior_episodes, eval_rng)
          .normalized_mean;
  d.metadata.seed = cfg.seed;
  d.metadata.data_score = data_level(d, env);
  return d;
}

/// Trains SAC online (from `seed`) until a deterministic evaluation reaches `target_score`
/// (normalised) or cfg.max_train_steps, then collects cfg.n_steps transitions with the stochastic
/// policy as `kind`, and keeps the replay buffer as `kind`-replay. Behaviour scores: for `kind`,
/// the stochastic policy's mean return over cfg.behavior_episodes fresh episodes; for the replay,
/// the mean return of the training episodes that finished before the stop (NaN if none did).
/// With `collect_data` false only the replay is kept (out.data stays empty): for a lone
/// medium-replay that saves collecting and scoring cfg.n_steps transitions nobody asked for. The
/// replay is the same either way.
template <envs::Environment Env>
TrainedCollection collect_trained(const Env& env, double target_score, const std::string& kind,
                                  const CollectConfig& cfg, std::uint64_t seed,
                                  const CollectObserver& observer = {}, bool collect_data = true) {
  cfg.validate();
  require(std::isfinite(target_score), "target score must be finite", "collect_trained", "a number",
          to_text(target_score));
  Rng rng(seed);
  Rng init = rng.split(), env_rng = rng.split(), act_rng = rng.split(), eval_rng = rng.split();
  rl::OnlineRngs train_rngs(rng.next());
  Rng target_rng = rng.split();  // drawn last: the streams above do not depend on target_band
  rl::Sac<float> sac(detail::sac_config_for(cfg.sac, env.obs_dim(), env.act_dim()), init);
  rl::OnlineConfig oc = cfg.online;
  oc.total_steps = cfg.max_train_steps;
  oc.buffer_capacity = static_cast<Index>(cfg.max_train_steps);
  ReplayBuffer<float> buffer(env.obs_dim(), env.act_dim(), oc.buffer_capacity);

  std::vector<std::uint8_t> terminated, truncated;
  terminated.reserve(static_cast<std::size_t>(cfg.max_train_steps));
  truncated.reserve(static_cast<std::size_t>(cfg.max_train_steps));
  double episode_return = 0, finished_sum = 0;
  std::int64_t finished = 0;
  TrainedCollection out;
  Env train_env = env;
  int evaluations = 0;
  // The nearest policy so far (fallback): its actor, step, judged score, and the training
  // episodes finished by then (the replay's behaviour score).
  struct Snapshot {
    Vector<float> actor;
    std::int64_t step = 0, finished = 0;
    double gap = INFINITY, finished_sum = 0, confirmed = NAN;
  } near_best;
  int since_nearer = 0;
  bool give_up = false;
  auto train_event = [&](std::int64_t step, double score) {
    CollectEvent e;
    e.phase = CollectEvent::Phase::Train;
    e.kind = kind;
    e.step = step;
    e.total = oc.total_steps;
    e.score = score;
    return e;
  };
  const auto last = rl::train_online(
      train_env, sac, buffer, oc, train_rngs,
      [&](const rl::OnlineProgress& p) {
        double score = p.eval.normalized_mean;
        if (cfg.target_band > 0) {
          auto stochastic = [&](const Eigen::VectorXd& o, Eigen::VectorXd& a) { sac.act(o, a, false, target_rng); };
          auto near = [&](double x) { return std::abs(x - target_score) <= cfg.target_band; };
          const bool far = !std::isnan(out.stochastic_score) && out.stochastic_score < target_score - cfg.far_below;
          const bool judge = !far || evaluations % cfg.far_stride == 0 || p.step >= oc.total_steps;
          ++evaluations;
          if (!judge) {
            score = out.stochastic_score;
          } else {
            score = rl::evaluate(env, stochastic, cfg.target_episodes, target_rng).normalized_mean;
          }
          out.reached_target = judge && near(score);
          const bool fallback = judge && cfg.fallback_patience > 0;
          // One lucky evaluation is not a level: confirm it (and, for the fallback, every judged
          // score within its tolerance, so that candidates compare on confirmed levels).
          if (out.reached_target || (fallback && std::abs(score - target_score) <= cfg.fallback_tolerance)) {
            score = rl::evaluate(env, stochastic, cfg.confirm_episodes, target_rng).normalized_mean;
            out.reached_target = out.reached_target && near(score);
            const double gap = std::abs(score - target_score);
            if (fallback && !out.reached_target && gap <= cfg.fallback_tolerance && gap < near_best.gap) {
              near_best = {sac.actor().net().params(), p.step, finished, gap, finished_sum, score};
              since_nearer = -1;  // counted below
            }
          }
          if (fallback && !out.reached_target && std::isfinite(near_best.gap) && ++since_nearer >= cfg.fallback_patience)
            give_up = true;
          out.stochastic_score = score;
        } else {
          out.reached_target = score >= target_score;
        }
        if (observer) {
          CollectEvent e = train_event(p.step, score);
          e.done = out.reached_target || give_up || p.step >= oc.total_steps;
          e.gave_up = give_up && !out.reached_target;
          observer(e);
        }
        return !out.reached_target && !give_up;
      },
      [&](const Eigen::VectorXd&, const Eigen::VectorXd&, const envs::StepResult& r) {
        terminated.push_back(r.terminated);
        truncated.push_back(r.truncated);
        episode_return += r.reward;
        if (r.terminated || r.truncated) {
          finished_sum += episode_return;
          ++finished;
          episode_return = 0;
        }
      });
  out.train_steps = last.step;
  out.train_score = last.eval.normalized_mean;
  Index replay_steps = -1;
  if (!out.reached_target && std::isfinite(near_best.gap)) {
    // The band was passed by: the nearest policy, its level confirmed when it was judged, collects.
    sac.actor().net().params() = near_best.actor;
    out.stochastic_score = near_best.confirmed;
    out.reached_target = out.fallback = true;
    out.fallback_from = near_best.step;
    replay_steps = static_cast<Index>(near_best.step);
    finished = near_best.finished;
    finished_sum = near_best.finished_sum;
    if (observer) {
      CollectEvent e = train_event(near_best.step, near_best.confirmed);
      e.done = e.fallback = e.confirmed = true;
      observer(e);
    }
  }

  out.replay = detail::replay_dataset(buffer, terminated, truncated, replay_steps);
  out.replay.metadata.env = env.name();
  out.replay.metadata.kind = kind + "-replay";
  out.replay.metadata.seed = cfg.seed;
  if (finished > 0)
    out.replay.metadata.behavior_score =
        envs::normalized_score(finished_sum / static_cast<double>(finished), env.reference_returns());
  out.replay.metadata.data_score =
      data_level(out.replay, env);

  if (!collect_data) return out;
  auto stochastic = [&](const Eigen::VectorXd& o, Eigen::VectorXd& a) { sac.act(o, a, false, act_rng); };
  out.data = collect_policy(env, stochastic, cfg.n_steps, env_rng, kind,
                            detail::collect_progress(observer, kind), cfg.progress_every);
  out.data.metadata.behavior_score =
      rl::evaluate(env, stochastic, cfg.behavior_episodes, eval_rng).normalized_mean;
  out.data.metadata.seed = cfg.seed;
  out.data.metadata.data_score = data_level(out.data, env);
  out.data.metadata.target_score = target_score;
  return out;
}

/// The mean normalised return of the episodes in D4RL v2's `<env>-medium-v2` dataset (see the
/// README's "Datasets" section for the source); NaN for other environments.
inline double d4rl_v2_medium_score(const std::string& env_name) {
  if (env_name == "hopper") return 44.3;
  if (env_name == "walker2d") return 62.1;
  if (env_name == "halfcheetah") return 40.7;
  return std::numeric_limits<double>::quiet_NaN();
}

/// The mean normalised return of the episodes in D4RL v2's `<env>-medium-replay-v2` dataset (the
/// same source); NaN for other environments. A replay's level is not steered (it is whatever the
/// buffer held when SAC reached medium), so sdv_make_dataset shows it against this figure and,
/// outside --data-tolerance, refuses it naming both; another --seed trains another SAC.
inline double d4rl_v2_medium_replay_score(const std::string& env_name) {
  if (env_name == "hopper") return 15.0;
  if (env_name == "walker2d") return 14.8;
  if (env_name == "halfcheetah") return 27.2;
  return std::numeric_limits<double>::quiet_NaN();
}

/// Collection settings that suit a built-in environment (sdv_make_dataset's defaults), so every
/// program makes the same dataset from the same seed. Unknown names get the D4RL-style defaults.
inline CollectConfig default_collect_config(const std::string& env_name) {
  CollectConfig c;
  if (env_name == "pendulum") {
    // 50 (halfway to expert) is a policy that swings up only some of the time; Pendulum improves
    // within a few hundred steps, so it is evaluated every 100.
    c.n_steps = 50000;
    c.medium_target = 50.0;
    c.expert_target = 95.0;
    c.max_train_steps = 30000;
    c.online.eval_every = 100;
  }
  if (env_name == "hopper" || env_name == "walker2d" || env_name == "halfcheetah") {
    // D4RL's recipe: 1M transitions per dataset; medium = SAC stopped at "about a third" of the
    // expert; medium-replay = its whole replay buffer, so the training cap is also the largest
    // medium-replay (D4RL's hold 200k-400k). "A third" of the *deterministic* score made data
    // weaker than D4RL v2's (hopper 31.8, walker2d 34.0), so the target is D4RL v2's own medium
    // data level (d4rl_v2_medium_score) and is judged on the stochastic policy that collects.
    // 10 000 uniform steps before learning, as SAC on MuJoCo; an evaluation every 5 000 steps.
    c.medium_target = d4rl_v2_medium_score(env_name);
    c.target_band = 1.5;
    c.n_steps = 1000000;
    c.max_train_steps = 1000000;
    c.online.start_steps = 10000;
    // SAC's scores move by 10-30 points between evaluations 5 000 steps apart on hopper (they
    // jumped over a +-1.5 band twice); judged every 1 000 steps, the deterministic evaluation
    // (progress only) is one episode.
    c.online.eval_every = 1000;
    c.online.eval_episodes = 1;
  }
  return c;
}

/// The kinds make_datasets knows, in the order it makes them.
inline const std::vector<std::string>& dataset_kinds() {
  static const std::vector<std::string> kinds = {"random", "medium", "medium-replay", "expert",
                                                 "medium-expert"};
  return kinds;
}

/// Makes the requested kinds (each at most once, returned in the order asked) from cfg.seed,
/// training each behaviour policy at most once: medium and medium-replay share one run, and
/// medium-expert reuses medium and expert. Each behaviour policy has its own seed drawn from
/// cfg.seed, so a dataset does not depend on which other kinds were asked for.
template <envs::Environment Env>
std::vector<Dataset> make_datasets(const Env& env, const std::vector<std::string>& kinds,
                                   const CollectConfig& cfg, const CollectObserver& observer = {}) {
  cfg.validate();
  const auto& known = dataset_kinds();
  for (const auto& k : kinds)
    if (std::find(known.begin(), known.end(), k) == known.end())
      throw InvalidArgument("unknown dataset kind '" + k + "'", "make_datasets",
                            "random, medium, medium-replay, expert or medium-expert", k);
  auto wants = [&](const char* k) { return std::find(kinds.begin(), kinds.end(), k) != kinds.end(); };
  Rng master(cfg.seed);
  const std::uint64_t random_seed = master.next(), medium_seed = master.next(), expert_seed = master.next();

  std::vector<std::pair<std::string, Dataset>> made;
  if (wants("random")) made.emplace_back("random", collect_random(env, cfg, random_seed, observer));
  if (wants("medium") || wants("medium-replay") || wants("medium-expert")) {
    const bool medium_data = wants("medium") || wants("medium-expert");
    TrainedCollection medium =
        collect_trained(env, cfg.medium_target, "medium", cfg, medium_seed, observer, medium_data);
    if (medium_data) made.emplace_back("medium", std::move(medium.data));
    made.emplace_back("medium-replay", std::move(medium.replay));
  }
  if (wants("expert") || wants("medium-expert")) {
    CollectConfig expert_cfg = cfg;
    expert_cfg.target_band = 0;  // an expert may score above its target
    TrainedCollection expert = collect_trained(env, cfg.expert_target, "expert", expert_cfg, expert_seed, observer);
    made.emplace_back("expert", std::move(expert.data));
  }
  auto find = [&](const std::string& k) -> Dataset& {
    for (auto& [name, d] : made)
      if (name == k) return d;
    throw Error("dataset '" + k + "' was not made", "make_datasets");
  };
  if (wants("medium-expert")) {
    Dataset me = concatenate(find("medium"), find("expert"), "medium-expert");
    me.metadata.data_score = data_level(me, env);
    me.metadata.target_score = std::numeric_limits<double>::quiet_NaN();
    made.emplace_back("medium-expert", std::move(me));
  }

  // Each kind is handed out once, so it can be moved out.
  std::vector<Dataset> out;
  std::vector<std::string> seen;
  for (const auto& k : kinds) {
    if (std::find(seen.begin(), seen.end(), k) != seen.end()) continue;
    seen.push_back(k);
    out.push_back(std::move(find(k)));
  }
  return out;
}

}  // namespace sdv::data
