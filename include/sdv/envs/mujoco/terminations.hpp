#pragma once
// Termination functions for model rollouts on the locomotion observations (specs/sdv-algorithm.md,
// "Termination functions"; specs/mujoco-locomotion.md §8). They read next_obs only, in the v3
// layout: positions first (qpos[1..] when x is excluded, so next_obs[0] is the height and
// next_obs[1] the pitch), then velocities. `offset` is 1 when the observation includes x.
// HalfCheetah never terminates (sdv::envs::NeverTerminates).
#include <sdv/core/types.hpp>
#include <sdv/envs/termination.hpp>

#include <cmath>
#include <limits>

namespace sdv::envs {

/// An open interval (low, high): contains(v) is low < v < high, false for NaN.
struct OpenRange {
  double low;
  double high;
  bool contains(double v) const { return low < v && v < high; }
};

/// Hopper-v3's health test on an observation: done unless every entry (x aside) is finite, every entry
/// from the pitch on lies in `state` (both bounds: the MBPO/MOPO code's abs(x < 100) is a bug),
/// the height lies in `z` and the pitch in `angle`. The environment tests the unclipped
/// velocities while the observation holds them clipped to +-10, so the velocity bound can only
/// fire on model predictions.
struct HopperTermination {
  OpenRange state{-100.0, 100.0};
  OpenRange z{0.7, std::numeric_limits<double>::infinity()};
  OpenRange angle{-0.2, 0.2};
  Index offset = 0;
  bool enabled = true;  ///< false: terminate_when_unhealthy is off, nothing terminates

  template <class S>
  bool healthy(const Matrix<S>& next_obs, Index j) const {
    for (Index i = offset; i < next_obs.rows(); ++i)
      if (!std::isfinite(static_cast<double>(next_obs(i, j)))) return false;
    for (Index i = offset + 1; i < next_obs.rows(); ++i)
      if (!state.contains(static_cast<double>(next_obs(i, j)))) return false;
    return z.contains(static_cast<double>(next_obs(offset, j))) &&
           angle.contains(static_cast<double>(next_obs(offset + 1, j)));
  }

  template <class S>
  void operator()(const Matrix<S>& /*obs*/, const Matrix<S>& /*act*/, const Matrix<S>& next_obs,
                  Vector<S>& done) const {
    for (Index j = 0; j < next_obs.cols(); ++j)
      done(j) = (enabled && !healthy(next_obs, j)) ? S(1) : S(0);
  }
};

/// Walker2d-v3's health test: done unless the height lies in `z` and the pitch in `angle` (no
/// state-range test: the environment has none).
struct Walker2dTermination {
  OpenRange z{0.8, 2.0};
  OpenRange angle{-1.0, 1.0};
  Index offset = 0;
  bool enabled = true;

  template <class S>
  bool healthy(const Matrix<S>& next_obs, Index j) const {
    return z.contains(static_cast<double>(next_obs(offset, j))) &&
           angle.contains(static_cast<double>(next_obs(offset + 1, j)));
  }

  template <class S>
  void operator()(const Matrix<S>& /*obs*/, const Matrix<S>& /*act*/, const Matrix<S>& next_obs,
                  Vector<S>& done) const {
    for (Index j = 0; j < next_obs.cols(); ++j)
      done(j) = (enabled && !healthy(next_obs, j)) ? S(1) : S(0);
  }
};

static_assert(TerminationFunction<HopperTermination, float> && TerminationFunction<HopperTermination, double>);
static_assert(TerminationFunction<Walker2dTermination, float> && TerminationFunction<Walker2dTermination, double>);

}  // namespace sdv::envs
