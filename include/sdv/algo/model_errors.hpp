#pragma once
// How well a phase-1 fit's two models predict a dataset, per state dimension, and the
// double-validation distance they put on the data's own transitions (issue 14). The guidance
// model g(s' | s) does not see the action, so its error on the data is at least the spread of s'
// that the behaviour's action noise causes: lambda times that distance is what a policy pays for
// the data's own actions, to be set against the reward. All in the models' normalised units; the
// normaliser's std turns a dimension's error into raw units.
#include <sdv/algo/reward_shaper.hpp>
#include <sdv/algo/sdv_models.hpp>
#include <sdv/core/error.hpp>
#include <sdv/core/rng.hpp>
#include <sdv/data/dataset.hpp>
#include <sdv/data/normalizer.hpp>
#include <sdv/envs/termination.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

namespace sdv::algo {

struct ModelErrors {
  Index transitions = 0;          // how many of the dataset's transitions were measured
  std::vector<double> state_std;  // the normaliser's std per state dimension (raw per normalised unit)
  std::vector<double> t_rms;      // RMS of T's mean minus the data: the state dimensions, then the reward
  std::vector<double> g_rms;      // RMS of g's mean minus the data's next state, per state dimension
  double reward_mean = 0;         // the data's reward in the models' units (after the reward scaling)
  double t_reward_mean = 0;       // T's mean reward on the same transitions
  // Mean over transitions of the distance (the shaping's norm) from g's mean to:
  double dist_data = 0;    // the data's next state
  double dist_sample = 0;  // a sample of T(s, a): what a rollout with the data's own action pays / lambda
  double dist_t_mean = 0;  // T's mean
};

/// Whether the learned MDP ends the episodes the environment ended: the termination function (the
/// one rollouts use) applied to a sample of T(s, a) and to T's mean, on a dataset's transitions,
/// against the data's own terminal flags. A policy that falls in the environment but not in its
/// rollouts is never told that falling ends the return. Applied to the data's own next states the
/// function must agree with the flags: that count checks the function against the environment.
struct TerminationAgreement {
  Index transitions = 0;        // transitions measured
  Index terminal = 0;           // of them, terminal in the data (the environment ended the episode)
  Index function_agrees = 0;    // of them, where the function on the data's own s' gives the data's flag
  Index sample_ends_terminal = 0, sample_ends_other = 0;  // T's sample ends: terminal ones, the others
  Index mean_ends_terminal = 0, mean_ends_other = 0;      // the same with T's mean
};

/// Two fits of the same data side by side: RMS over the data's transitions of the difference of
/// their means, per output (T: states then reward; g: states), normalised units.
struct ModelDistance {
  Index transitions = 0;
  std::vector<double> t_rms, g_rms;
};

namespace detail {

/// Every stride-th transition, `samples` at most: the same transitions at every call.
inline std::vector<Index> evenly_spaced(Index n, Index samples, const char* where) {
  require(n > 0, "empty dataset", where, ">= 1 transition", "0 transitions");
  require(samples > 0, "number of transitions to measure must be positive", where, ">= 1", to_text(samples));
  const Index m = std::min(n, samples);
  std::vector<Index> idx(static_cast<std::size_t>(m));
  for (Index k = 0; k < m; ++k) idx[static_cast<std::size_t>(k)] = k * n / m;
  return idx;
}

/// `chunk` selected transitions from `begin` on (fewer at the end) as normalised model inputs
/// ([s; a] for T, whose top rows are g's s) and normalised next states.
template <class S>
void load_chunk(const SdvModels<S>& m, const data::Dataset& d, const std::vector<Index>& idx, Index begin,
                Index chunk, Matrix<S>& t_in, Matrix<S>& next) {
  const Index O = m.cfg.obs_dim, A = m.cfg.act_dim;
  const Index n = std::min<Index>(static_cast<Index>(idx.size()) - begin, chunk);
  t_in.resize(O + A, n);
  next.resize(O, n);
  for (Index j = 0; j < n; ++j) {
    const Index i = idx[static_cast<std::size_t>(begin + j)];
    t_in.col(j).head(O) = d.observations.col(i).cast<S>();
    t_in.col(j).tail(A) = d.actions.col(i).cast<S>();
    next.col(j) = d.next_observations.col(i).cast<S>();
  }
  m.state_norm.normalize(t_in.topRows(O));
  m.state_norm.normalize(next);
}

inline void check_dims(const ModelsConfig& c, const data::Dataset& d, const char* where) {
  require(d.obs_dim() == c.obs_dim && d.act_dim() == c.act_dim, "dataset and models dimensions disagree", where,
          "obs " + to_text(c.obs_dim) + ", act " + to_text(c.act_dim) + " (models)",
          "obs " + to_text(d.obs_dim()) + ", act " + to_text(d.act_dim()) + " (dataset)");
}

}  // namespace detail

/// T's and g's errors on `samples` evenly spaced transitions of `d` (raw states; rewards scaled
/// by `rs` as in training), and the mean distances of Eq. 4 under `shaping`'s norm (its lambda is
/// not applied). `seed` drives T's samples only.
template <class S>
ModelErrors measure_model_errors(const SdvModels<S>& m, const data::Dataset& d, const data::RewardScale& rs,
                                 const ShapingConfig& shaping, Index samples = 20000, std::uint64_t seed = 0) {
  const char* where = "measure_model_errors";
  detail::check_dims(m.cfg, d, where);
  const Index O = m.cfg.obs_dim;
  const auto idx = detail::evenly_spaced(d.size(), samples, where);
  const Index chunk = 1024;
  Matrix<S> t_in, next, sample;
  typename models::GaussianMlp<S>::Workspace tw, gw;
  Rng rng(seed);
  std::vector<double> t2(static_cast<std::size_t>(O + 1), 0.0), g2(static_cast<std::size_t>(O), 0.0);
  ModelErrors e;
  auto dist = [&](const auto& a, const auto& b) {
    return shaping.norm == PenaltyNorm::L2 ? static_cast<double>((a - b).norm())
                                           : static_cast<double>((a - b).template lpNorm<1>());
  };
  for (Index begin = 0; begin < static_cast<Index>(idx.size()); begin += chunk) {
    detail::load_chunk(m, d, idx, begin, chunk, t_in, next);
    const Index n = t_in.cols();
    m.transition.forward(tw, t_in);
    m.guidance.forward(gw, t_in.topRows(O));
    sample.resize(O + 1, n);
    m.transition.sample(tw, rng, sample);
    for (Index j = 0; j < n; ++j) {
      const Index i = idx[static_cast<std::size_t>(begin + j)];
      const double r = rs.apply(d.rewards(i));
      // T and g predict s' (or s' - s); compare them with the data as absolute normalised states.
      Vector<S> t_mean = tw.mean.col(j).head(O), g_mean = gw.mean.col(j), t_samp = sample.col(j).head(O);
      if (m.cfg.predict_delta) {
        t_mean += t_in.col(j).head(O);
        g_mean += t_in.col(j).head(O);
        t_samp += t_in.col(j).head(O);
      }
      for (Index k = 0; k < O; ++k) {
        t2[static_cast<std::size_t>(k)] += std::pow(static_cast<double>(t_mean(k) - next(k, j)), 2);
        g2[static_cast<std::size_t>(k)] += std::pow(static_cast<double>(g_mean(k) - next(k, j)), 2);
      }
      t2[static_cast<std::size_t>(O)] += std::pow(static_cast<double>(tw.mean(O, j)) - r, 2);
      e.reward_mean += r;
      e.t_reward_mean += static_cast<double>(tw.mean(O, j));
      e.dist_data += dist(g_mean, next.col(j));
      e.dist_sample += dist(g_mean, t_samp);
      e.dist_t_mean += dist(g_mean, t_mean);
    }
  }
  const double n = static_cast<double>(idx.size());
  e.transitions = static_cast<Index>(idx.size());
  for (Index k = 0; k < O; ++k) e.state_std.push_back(static_cast<double>(m.state_norm.stddev()(k)));
  for (double x : t2) e.t_rms.push_back(std::sqrt(x / n));
  for (double x : g2) e.g_rms.push_back(std::sqrt(x / n));
  e.reward_mean /= n;
  e.t_reward_mean /= n;
  e.dist_data /= n;
  e.dist_sample /= n;
  e.dist_t_mean /= n;
  return e;
}

/// TerminationAgreement of `m` on `samples` evenly spaced transitions of `d` under `term` (raw
/// states, as in rollouts). `seed` drives T's samples only.
template <class S, class Termination>
  requires envs::TerminationFunction<Termination, S>
TerminationAgreement measure_termination_agreement(const SdvModels<S>& m, const data::Dataset& d,
                                                   const Termination& term, Index samples = 20000,
                                                   std::uint64_t seed = 0) {
  const char* where = "measure_termination_agreement";
  detail::check_dims(m.cfg, d, where);
  const Index O = m.cfg.obs_dim, A = m.cfg.act_dim;
  const auto idx = detail::evenly_spaced(d.size(), samples, where);
  const Index chunk = 1024;
  Matrix<S> t_in, next, sample, obs, act, next_raw;
  Vector<S> done;
  std::vector<char> terminal;
  typename models::GaussianMlp<S>::Workspace tw;
  Rng rng(seed);
  TerminationAgreement r;
  r.transitions = static_cast<Index>(idx.size());
  // done flags for raw next states `next_raw` of the chunk's (obs, act)
  auto ends = [&](Index n) {
    done.resize(n);
    term(obs, act, next_raw, done);
  };
  for (Index begin = 0; begin < static_cast<Index>(idx.size()); begin += chunk) {
    detail::load_chunk(m, d, idx, begin, chunk, t_in, next);
    const Index n = t_in.cols();
    obs.resize(O, n);
    next_raw.resize(O, n);
    act = t_in.bottomRows(A);
    terminal.assign(static_cast<std::size_t>(n), 0);
    for (Index j = 0; j < n; ++j) {
      const Index i = idx[static_cast<std::size_t>(begin + j)];
      obs.col(j) = d.observations.col(i).cast<S>();
      // The data's own next state, not a round trip through the normaliser.
      next_raw.col(j) = d.next_observations.col(i).cast<S>();
      terminal[static_cast<std::size_t>(j)] = d.terminals[static_cast<std::size_t>(i)] != 0;
      r.terminal += terminal[static_cast<std::size_t>(j)];
    }
    ends(n);
    for (Index j = 0; j < n; ++j)
      r.function_agrees += (done(j) != S(0)) == (terminal[static_cast<std::size_t>(j)] != 0);
    m.transition.forward(tw, t_in);
    sample.resize(O + 1, n);
    m.transition.sample(tw, rng, sample);
    for (int use_mean = 0; use_mean < 2; ++use_mean) {
      next_raw = use_mean ? Matrix<S>(tw.mean.topRows(O)) : Matrix<S>(sample.topRows(O));
      if (m.cfg.predict_delta) next_raw += t_in.topRows(O);
      m.state_norm.denormalize(next_raw);
      ends(n);
      Index& on_terminal = use_mean ? r.mean_ends_terminal : r.sample_ends_terminal;
      Index& on_other = use_mean ? r.mean_ends_other : r.sample_ends_other;
      for (Index j = 0; j < n; ++j)
        if (done(j) != S(0)) ++(terminal[static_cast<std::size_t>(j)] ? on_terminal : on_other);
    }
  }
  return r;
}

/// How far apart two fits of the same data are (e.g. alpha = 10 against alpha = 0: how much the
/// advantage weighting moved each model's mean). Both must share the normaliser (the same data).
template <class S>
ModelDistance measure_model_distance(const SdvModels<S>& a, const SdvModels<S>& b, const data::Dataset& d,
                                     Index samples = 20000) {
  const char* where = "measure_model_distance";
  detail::check_dims(a.cfg, d, where);
  detail::check_dims(b.cfg, d, where);
  require(a.cfg.predict_delta == b.cfg.predict_delta, "the two fits predict different targets", where,
          a.cfg.predict_delta ? "delta next state" : "absolute next state",
          b.cfg.predict_delta ? "delta next state" : "absolute next state");
  require(a.state_norm == b.state_norm, "the two fits normalise states differently (fitted to other data?)", where,
          "the same normaliser", "different means or stds");
  const Index O = a.cfg.obs_dim;
  const auto idx = detail::evenly_spaced(d.size(), samples, where);
  const Index chunk = 1024;
  Matrix<S> t_in, next;
  typename models::GaussianMlp<S>::Workspace ta, ga, tb, gb;
  std::vector<double> t2(static_cast<std::size_t>(O + 1), 0.0), g2(static_cast<std::size_t>(O), 0.0);
  for (Index begin = 0; begin < static_cast<Index>(idx.size()); begin += chunk) {
    detail::load_chunk(a, d, idx, begin, chunk, t_in, next);
    a.transition.forward(ta, t_in);
    b.transition.forward(tb, t_in);
    a.guidance.forward(ga, t_in.topRows(O));
    b.guidance.forward(gb, t_in.topRows(O));
    for (Index j = 0; j < t_in.cols(); ++j) {
      for (Index k = 0; k <= O; ++k)
        t2[static_cast<std::size_t>(k)] += std::pow(static_cast<double>(ta.mean(k, j) - tb.mean(k, j)), 2);
      for (Index k = 0; k < O; ++k)
        g2[static_cast<std::size_t>(k)] += std::pow(static_cast<double>(ga.mean(k, j) - gb.mean(k, j)), 2);
    }
  }
  ModelDistance r;
  r.transitions = static_cast<Index>(idx.size());
  const double n = static_cast<double>(idx.size());
  for (double x : t2) r.t_rms.push_back(std::sqrt(x / n));
  for (double x : g2) r.g_rms.push_back(std::sqrt(x / n));
  return r;
}

}  // namespace sdv::algo
