#pragma once
// Termination functions tell model rollouts which imagined transitions end an episode. They are
// known functions of the state (e.g. a hopper falling over), not learned, so each environment
// supplies its own.
#include <sdv/core/types.hpp>

#include <concepts>

namespace sdv::envs {

/// f(obs, act, next_obs, done) writes 1 (terminal) or 0 per column into `done`, which the caller
/// has sized to obs.cols(). It must be a pure function of its inputs: rollouts may call it from
/// any thread and in any order.
template <class F, class S>
concept TerminationFunction = requires(const F& f, const Matrix<S>& obs, const Matrix<S>& act,
                                       const Matrix<S>& next_obs, Vector<S>& done) {
  f(obs, act, next_obs, done);
};

/// For environments that only end by time limit (e.g. Pendulum).
struct NeverTerminates {
  template <class S>
  void operator()(const Matrix<S>& /*obs*/, const Matrix<S>& /*act*/,
                  const Matrix<S>& /*next_obs*/, Vector<S>& done) const {
    done.setZero();
  }
};

}  // namespace sdv::envs
