#pragma once
// A tiny SDV pipeline on Pendulum (8-wide networks, a few steps) whose checkpoint, written after
// both phases, holds every part a real one does (models, optimisers, values, SAC, model buffer,
// report), for the checkpoint bad-input cases and the checkpoint fuzz target.
#include <sdv/algo/sdv.hpp>
#include <sdv/data/dataset.hpp>
#include <sdv/envs/pendulum.hpp>

#include <cmath>

namespace sdv::bad_input {

using TinyPipeline = algo::SdvPipeline<envs::Pendulum, envs::Pendulum::Termination>;

/// n transitions with Pendulum's dimensions (obs 3, act 1), episodes of 16 steps.
inline data::Dataset tiny_pendulum_data(Index n = 64, double reward_shift = 0.0) {
  data::Dataset d;
  d.observations.resize(3, n);
  d.next_observations.resize(3, n);
  d.actions.resize(1, n);
  d.rewards.resize(n);
  d.terminals.assign(static_cast<std::size_t>(n), 0);
  d.timeouts.assign(static_cast<std::size_t>(n), 0);
  for (Index t = 0; t < n; ++t) {
    const double th = 0.1 * static_cast<double>(t), th2 = th + 0.1;
    d.observations.col(t) << std::cos(th), std::sin(th), 0.5;
    d.next_observations.col(t) << std::cos(th2), std::sin(th2), 0.5;
    d.actions(0, t) = std::sin(0.3 * static_cast<double>(t));
    d.rewards(t) = -1.0 - 0.01 * static_cast<double>(t % 7) + reward_shift;
    if (t % 16 == 15) d.timeouts[static_cast<std::size_t>(t)] = 1;
  }
  d.metadata.env = "pendulum";
  return d;
}

inline algo::SdvConfig tiny_config(std::uint64_t seed = 0) {
  algo::SdvConfig c = algo::make_config(3, 1, "pendulum-medium-replay");
  c.model_steps = 4;
  c.log_every = 2;
  c.batch_size = 8;
  c.value.width = c.models.transition_width = c.models.guidance_width = 8;
  c.sac.actor_width = c.sac.critic_width = 8;
  c.epochs = 2;
  c.steps_per_epoch = 2;
  c.rollout.num_starts = 4;
  c.model_buffer_capacity = 64;
  c.eval_episodes = 1;
  c.seed = seed;
  return c;
}

}  // namespace sdv::bad_input
