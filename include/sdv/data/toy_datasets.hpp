#pragma once
// The fixed datasets of the SDV paper's toy tasks (appendix B), drawn from the toy environments'
// own next-state distributions:
//   B.1 continuous: actions -0.1, -0.099, ..., 0.299 (400 values: numpy's arange(-0.1, 0.3, 0.001),
//                   which leaves out its end, and what makes the paper's 100k), 250 each (100 000);
//   B.2 discrete:   actions -0.5, -0.1, 0.3, 0.5, 25 000 transitions each (100 000).
// Every transition starts at 0.78, is terminal (no timeouts) and has reward = next state.
// Transitions are grouped by action, in increasing order: training samples them uniformly, so
// the order carries no meaning.
#include <sdv/core/rng.hpp>
#include <sdv/data/dataset.hpp>
#include <sdv/envs/environment.hpp>
#include <sdv/envs/toy.hpp>

#include <string>
#include <vector>

namespace sdv::data {

namespace detail {

inline void fill_toy_transition(Dataset& d, Index j, double a, double s_next) {
  d.observations(0, j) = envs::kToyState;
  d.actions(0, j) = a;
  d.next_observations(0, j) = s_next;
  d.rewards(j) = s_next;
}

inline Dataset empty_toy_dataset(Index n, const std::string& name) {
  Dataset d;
  d.observations.resize(1, n);
  d.actions.resize(1, n);
  d.next_observations.resize(1, n);
  d.rewards.resize(n);
  d.terminals.assign(static_cast<std::size_t>(n), 1);
  d.timeouts.assign(static_cast<std::size_t>(n), 0);
  d.metadata.env = name;
  d.metadata.kind = name;
  return d;
}

}  // namespace detail

inline constexpr Index kToyContinuousActions = 400;
inline constexpr Index kToyContinuousPerAction = 250;
inline constexpr Index kToyDiscretePerAction = 25000;

/// The dataset of `task`; `discrete_std` is ToyDiscrete's noise std (0.1 as the authors' code).
/// The behaviour score in the metadata is the normalised score of the data's mean reward.
inline Dataset make_toy_dataset(envs::ToyTask task, Rng& rng,
                                double discrete_std = envs::ToyDiscrete::kDefaultNoiseStd) {
  Dataset d;
  envs::ReferenceReturns ref{};
  if (task == envs::ToyTask::Continuous) {
    const envs::ToyContinuous env;
    ref = env.reference_returns();
    d = detail::empty_toy_dataset(kToyContinuousActions * kToyContinuousPerAction, env.name());
    Index j = 0;
    for (Index i = 0; i < kToyContinuousActions; ++i) {
      // Multiplied, not accumulated: no rounding drift over 400 steps.
      const double a = envs::ToyContinuous::kDataActionMin + 0.001 * static_cast<double>(i);
      const double mean = envs::ToyContinuous::mean_next_state(a);
      for (Index k = 0; k < kToyContinuousPerAction; ++k, ++j)
        detail::fill_toy_transition(d, j, a, rng.normal(mean, env.noise_std()));
    }
  } else {
    const envs::ToyDiscrete env(discrete_std);
    ref = env.reference_returns();
    const Index n_actions = static_cast<Index>(envs::ToyDiscrete::kDataActions.size());
    d = detail::empty_toy_dataset(n_actions * kToyDiscretePerAction, env.name());
    Index j = 0;
    for (const double a : envs::ToyDiscrete::kDataActions) {
      const double mean = envs::ToyDiscrete::mean_next_state(a);
      for (Index k = 0; k < kToyDiscretePerAction; ++k, ++j)
        detail::fill_toy_transition(d, j, a, rng.normal(mean, env.noise_std()));
    }
  }
  d.metadata.behavior_score = envs::normalized_score(d.rewards.mean(), ref);
  return d;
}

inline Dataset make_toy_dataset(const std::string& task, Rng& rng,
                                double discrete_std = envs::ToyDiscrete::kDefaultNoiseStd) {
  return make_toy_dataset(envs::toy_task_from_string(task), rng, discrete_std);
}

}  // namespace sdv::data
