#pragma once
// A minibatch of transitions, one per column. Samplers write into a batch the caller owns and
// sizes once, so drawing a minibatch every gradient step allocates nothing.
#include <sdv/core/error.hpp>
#include <sdv/core/types.hpp>

namespace sdv::data {

template <class S>
struct TransitionBatch {
  Matrix<S> obs;       // obs_dim x n
  Matrix<S> act;       // act_dim x n
  Matrix<S> next_obs;  // obs_dim x n
  Vector<S> reward;    // n
  Vector<S> done;      // n; 1 where next_obs is terminal (not merely time-limited), else 0

  /// Eigen keeps the buffers when the shape is unchanged, so calling this every step is free.
  void resize(Index obs_dim, Index act_dim, Index n) {
    if (obs_dim < 1 || act_dim < 1 || n < 0)
      throw InvalidArgument("invalid transition batch shape", "TransitionBatch::resize",
                            "obs_dim >= 1, act_dim >= 1, n >= 0",
                            "obs_dim " + to_text(obs_dim) + ", act_dim " + to_text(act_dim) +
                                ", n " + to_text(n));
    obs.resize(obs_dim, n);
    act.resize(act_dim, n);
    next_obs.resize(obs_dim, n);
    reward.resize(n);
    done.resize(n);
  }

  Index size() const { return reward.size(); }
  Index obs_dim() const { return obs.rows(); }
  Index act_dim() const { return act.rows(); }
};

}  // namespace sdv::data
