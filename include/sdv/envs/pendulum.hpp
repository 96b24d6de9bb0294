#pragma once
// Gym's Pendulum-v1, reproduced exactly (same constants, order of operations and time limit) so
// that returns are comparable with published numbers. The state angle is left unwrapped, as in
// Gym; only the cost and the (cos, sin) observation see it modulo 2 pi.
#include <sdv/core/error.hpp>
#include <sdv/core/rng.hpp>
#include <sdv/core/types.hpp>
#include <sdv/envs/environment.hpp>
#include <sdv/envs/termination.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

namespace sdv::envs {

/// Mean return of a uniform-random policy, measured with this class: 1000 episodes of 200 steps,
/// one sdv::Rng(2024) drawing each reset and then each action a ~ U(-1, 1), gave
/// -1228.04 +- 286.72 (std over episodes; standard error of the mean 9.07).
inline constexpr double kPendulumRandomReturn = -1228.04;
/// Mean return of a trained SAC policy, measured with this class: sdv_online_sac with its defaults
/// (20000 steps, 1000 random start steps, widths 256, batch 256, lr 3e-4), then the final
/// deterministic policy evaluated over 100 episodes, for seeds 0-4: -128.99, -141.85, -155.29,
/// -152.52, -135.08 (each +- about 80 std over episodes). Mean -142.75; std over seeds 11.2,
/// standard error 5.0. Training curves are flat from about 8000 steps on, so this is converged.
inline constexpr double kPendulumExpertReturn = -142.75;

/// Python's x % m for m > 0 (result in [0, m)), which std::fmod is not for negative x.
inline double python_mod(double x, double m) {
  double r = std::fmod(x, m);
  if (r < 0.0) r += m;
  return r;
}

/// Gym's angle_normalize: ((x + pi) mod 2 pi) - pi, in [-pi, pi).
inline double angle_normalize(double x) {
  return python_mod(x + std::numbers::pi, 2.0 * std::numbers::pi) - std::numbers::pi;
}

class Pendulum {
 public:
  static constexpr double kGravity = 10.0;
  static constexpr double kMass = 1.0;
  static constexpr double kLength = 1.0;
  static constexpr double kDt = 0.05;
  static constexpr double kMaxSpeed = 8.0;
  static constexpr double kMaxTorque = 2.0;
  static constexpr int kMaxEpisodeSteps = 200;

  using Termination = NeverTerminates;
  static Termination termination() { return {}; }

  Index obs_dim() const { return 3; }
  Index act_dim() const { return 1; }
  int max_episode_steps() const { return kMaxEpisodeSteps; }
  std::string name() const { return "pendulum"; }
  ReferenceReturns reference_returns() const {
    return {kPendulumRandomReturn, kPendulumExpertReturn};
  }

  /// theta ~ U(-pi, pi), thetadot ~ U(-1, 1), as Gym draws them.
  void reset(Rng& rng, Eigen::VectorXd& obs) {
    theta_ = rng.uniform(-std::numbers::pi, std::numbers::pi);
    thetadot_ = rng.uniform(-1.0, 1.0);
    steps_ = 0;
    running_ = true;
    observe(obs);
  }

  /// Starts an episode from a given state, for tests and for replaying recorded states.
  void set_state(double theta, double thetadot) {
    if (!std::isfinite(theta) || !std::isfinite(thetadot))
      throw InvalidArgument("non-finite pendulum state", "Pendulum::set_state",
                            "finite theta and thetadot",
                            "theta " + to_text(theta) + ", thetadot " + to_text(thetadot));
    theta_ = theta;
    thetadot_ = thetadot;
    steps_ = 0;
    running_ = true;
  }

  StepResult step(const Eigen::VectorXd& action, Eigen::VectorXd& next_obs) {
    validate_action(action, act_dim(), "Pendulum::step");
    if (!running_)
      throw InvalidArgument("step called outside an episode", "Pendulum::step",
                            "reset() or set_state() first",
                            steps_ == 0 ? std::string("no episode started")
                                        : "episode ended after " + to_text(steps_) + " steps");
    const double u = std::clamp(kMaxTorque * action(0), -kMaxTorque, kMaxTorque);
    const double th = angle_normalize(theta_);
    const double cost = th * th + 0.1 * thetadot_ * thetadot_ + 0.001 * u * u;
    double newthdot = thetadot_ + (3.0 * kGravity / (2.0 * kLength) * std::sin(theta_) +
                                   3.0 / (kMass * kLength * kLength) * u) * kDt;
    newthdot = std::clamp(newthdot, -kMaxSpeed, kMaxSpeed);
    theta_ += newthdot * kDt;
    thetadot_ = newthdot;
    ++steps_;
    const bool truncated = steps_ >= kMaxEpisodeSteps;
    if (truncated) running_ = false;
    observe(next_obs);
    return {-cost, false, truncated};
  }

  /// (cos theta, sin theta, thetadot).
  void observe(Eigen::VectorXd& obs) const {
    obs.resize(3);
    obs << std::cos(theta_), std::sin(theta_), thetadot_;
  }

  double theta() const { return theta_; }
  double thetadot() const { return thetadot_; }
  int steps() const { return steps_; }

 private:
  double theta_ = 0.0;
  double thetadot_ = 0.0;
  int steps_ = 0;
  bool running_ = false;
};

}  // namespace sdv::envs
