#pragma once
// The SDV paper's one-step toy tasks (appendix B). The state is always 0.78, the 1-D action is
// used as given (clipped to [-1, 1], not rescaled: the appendix states its actions in those
// units), every episode is one terminal step and its reward is the sampled next state s'. Both
// tasks exist to show one thing: a model-only agent chases actions where the transition model
// extrapolates, while SDV's guidance model pulls it back to the best action in the data.
#include <sdv/core/error.hpp>
#include <sdv/core/rng.hpp>
#include <sdv/core/types.hpp>
#include <sdv/envs/environment.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

namespace sdv::envs {

inline constexpr double kToyState = 0.78;

/// Every transition ends its episode (the toy tasks are one step long).
struct AlwaysTerminates {
  template <class S>
  void operator()(const Matrix<S>& /*obs*/, const Matrix<S>& /*act*/, const Matrix<S>& /*next_obs*/,
                  Vector<S>& done) const {
    done.setOnes();
  }
};

namespace detail {

/// Mean of f over a 10 001-point grid on [-1, 1]: the expected reward of a uniform action. A
/// grid rather than sampling keeps the reference exact and free of any seed.
template <class F>
double uniform_action_mean(F&& f) {
  constexpr int n = 10001;
  double s = 0.0;
  for (int i = 0; i < n; ++i) s += f(-1.0 + 2.0 * i / (n - 1));
  return s / n;
}

/// The episode bookkeeping both tasks share: an owned noise generator, re-seeded from the
/// caller's at every reset so that an episode depends only on the rng passed to reset().
class OneStepEpisode {
 public:
  void begin(Rng& rng, Eigen::VectorXd& obs) {
    noise_.seed_with(rng.next());
    running_ = true;
    obs.resize(1);
    obs(0) = kToyState;
  }

  /// Checks the call and returns the action clipped to [-1, 1].
  double action(const Eigen::VectorXd& action, const char* where) const {
    validate_action(action, 1, where);
    if (!running_)
      throw InvalidArgument("step called outside an episode", where, "reset() first",
                            "no episode running (each episode is one step)");
    return std::clamp(action(0), -1.0, 1.0);
  }

  StepResult finish(double mean, double stddev, Eigen::VectorXd& next_obs) {
    const double s_next = noise_.normal(mean, stddev);
    running_ = false;
    next_obs.resize(1);
    next_obs(0) = s_next;
    return {s_next, true, false};
  }

 private:
  Rng noise_;
  bool running_ = false;
};

}  // namespace detail

/// B.1: s' ~ N(a + 0.09 / (a + 0.3) - 0.35, 0.01^2). The formula has a pole at a = -0.3, so the
/// action is clamped to >= -0.29 first (mean 8.36 there): the environment must give a finite
/// reward for every action in [-1, 1], and the appendix only defines it on the data's range
/// [-0.1, 0.3], where the mean is U-shaped (0 at -0.1, -0.05 at 0, 0.1 at 0.3).
class ToyContinuous {
 public:
  static constexpr double kNoiseStd = 0.01;
  static constexpr double kMinAction = -0.29;
  static constexpr double kDataActionMin = -0.1, kDataActionMax = 0.3;

  using Termination = AlwaysTerminates;
  static Termination termination() { return {}; }

  Index obs_dim() const { return 1; }
  Index act_dim() const { return 1; }
  int max_episode_steps() const { return 1; }
  std::string name() const { return "toy-continuous"; }
  double noise_std() const { return kNoiseStd; }

  /// E[s' | a] for an action in [-1, 1] (clipped, then clamped to >= -0.29).
  static double mean_next_state(double a) {
    const double x = std::max(std::clamp(a, -1.0, 1.0), kMinAction);
    return x + 0.09 / (x + 0.3) - 0.35;
  }

  /// random: a uniform action's expected reward, which the clamped pole makes large (3.19,
  /// more than `expert`); expert: the best mean over the data's action range (0.1, at a = 0.3).
  /// Normalised scores on this task therefore compare policies only within the data's range.
  ReferenceReturns reference_returns() const {
    double best = -1e300;
    for (int i = 0; i <= 400; ++i) best = std::max(best, mean_next_state(kDataActionMin + 0.001 * i));
    return {detail::uniform_action_mean(mean_next_state), best};
  }

  void reset(Rng& rng, Eigen::VectorXd& obs) { episode_.begin(rng, obs); }

  StepResult step(const Eigen::VectorXd& action, Eigen::VectorXd& next_obs) {
    const double a = episode_.action(action, "ToyContinuous::step");
    return episode_.finish(mean_next_state(a), kNoiseStd, next_obs);
  }

 private:
  detail::OneStepEpisode episode_;
};

/// B.2: the data holds four actions whose next-state means are given; the appendix defines
/// nothing else. To be an environment at every action, the mean is interpolated piecewise
/// linearly between the data actions and held constant beyond the end ones, so the best true
/// action stays the best data action (0.3 -> 0.7) and no unseen action is secretly better.
/// The noise std is 0.1 in the authors' code and 0.2 in the appendix; 0.1 by default.
class ToyDiscrete {
 public:
  static constexpr std::array<double, 4> kDataActions = {-0.5, -0.1, 0.3, 0.5};
  static constexpr std::array<double, 4> kDataMeans = {-0.3, 0.1, 0.7, 0.3};
  static constexpr double kDefaultNoiseStd = 0.1;

  using Termination = AlwaysTerminates;
  static Termination termination() { return {}; }

  explicit ToyDiscrete(double noise_std = kDefaultNoiseStd) : std_(noise_std) {
    require(std::isfinite(noise_std) && noise_std > 0.0, "noise std must be positive", "ToyDiscrete",
            "a finite number > 0", to_text(noise_std));
  }

  Index obs_dim() const { return 1; }
  Index act_dim() const { return 1; }
  int max_episode_steps() const { return 1; }
  std::string name() const { return "toy-discrete"; }
  double noise_std() const { return std_; }

  /// E[s' | a]: the data means at the data actions, linear between them, constant outside.
  static double mean_next_state(double a) {
    const auto& x = kDataActions;
    const auto& y = kDataMeans;
    if (a <= x.front()) return y.front();
    if (a >= x.back()) return y.back();
    std::size_t i = 1;
    while (a > x[i]) ++i;
    const double t = (a - x[i - 1]) / (x[i] - x[i - 1]);
    return y[i - 1] + t * (y[i] - y[i - 1]);
  }

  /// random: a uniform action's expected reward; expert: the best data mean (0.7).
  ReferenceReturns reference_returns() const {
    return {detail::uniform_action_mean(mean_next_state),
            *std::max_element(kDataMeans.begin(), kDataMeans.end())};
  }

  void reset(Rng& rng, Eigen::VectorXd& obs) { episode_.begin(rng, obs); }

  StepResult step(const Eigen::VectorXd& action, Eigen::VectorXd& next_obs) {
    const double a = episode_.action(action, "ToyDiscrete::step");
    return episode_.finish(mean_next_state(a), std_, next_obs);
  }

 private:
  double std_;
  detail::OneStepEpisode episode_;
};

/// Which toy task: names as the environments' ("toy-continuous", "toy-discrete") or short
/// ("continuous", "discrete").
enum class ToyTask { Continuous, Discrete };

inline ToyTask toy_task_from_string(const std::string& s) {
  if (s == "continuous" || s == "toy-continuous") return ToyTask::Continuous;
  if (s == "discrete" || s == "toy-discrete") return ToyTask::Discrete;
  throw InvalidArgument("unknown toy task '" + s + "'", "toy_task_from_string", "continuous or discrete", s);
}

inline const char* to_string(ToyTask t) { return t == ToyTask::Continuous ? "toy-continuous" : "toy-discrete"; }

}  // namespace sdv::envs
