#pragma once
// What sdv needs from an environment: fixed observation and action sizes, a seeded reset, and a
// step that takes actions in [-1, 1]^act_dim. Policies all emit tanh-squashed actions, so each
// environment rescales to its own action range instead of every caller doing it.
#include <sdv/core/error.hpp>
#include <sdv/core/rng.hpp>
#include <sdv/core/types.hpp>

#include <cmath>
#include <concepts>
#include <string>

namespace sdv::envs {

/// Returns that map to normalised scores 0 (random policy) and 100 (expert policy), as in D4RL.
struct ReferenceReturns {
  double random;
  double expert;
};

/// `terminated`: the episode reached a terminal state (no bootstrapping past it).
/// `truncated`: the time limit ended the episode; the state itself is not terminal.
struct StepResult {
  double reward;
  bool terminated;
  bool truncated;
};

/// 100 * (ret - random) / (expert - random).
inline double normalized_score(double ret, const ReferenceReturns& r) {
  if (!std::isfinite(r.random) || !std::isfinite(r.expert) || r.expert == r.random)
    throw InvalidArgument("reference returns must be finite and distinct", "normalized_score",
                          "random != expert",
                          "random " + to_text(r.random) + ", expert " + to_text(r.expert));
  return 100.0 * (ret - r.random) / (r.expert - r.random);
}

namespace detail {
// One concept per requirement, so check_environment can say which one is missing.
template <class E>
concept HasObsDim = requires(const E& e) {
  { e.obs_dim() } -> std::convertible_to<Index>;
};
template <class E>
concept HasActDim = requires(const E& e) {
  { e.act_dim() } -> std::convertible_to<Index>;
};
template <class E>
concept HasMaxEpisodeSteps = requires(const E& e) {
  { e.max_episode_steps() } -> std::convertible_to<int>;
};
template <class E>
concept HasName = requires(const E& e) {
  { e.name() } -> std::convertible_to<std::string>;
};
template <class E>
concept HasReferenceReturns = requires(const E& e) {
  { e.reference_returns() } -> std::convertible_to<ReferenceReturns>;
};
template <class E>
concept HasReset = requires(E& e, Rng& rng, Eigen::VectorXd& obs) { e.reset(rng, obs); };
template <class E>
concept HasStep = requires(E& e, const Eigen::VectorXd& action, Eigen::VectorXd& next_obs) {
  { e.step(action, next_obs) } -> std::convertible_to<StepResult>;
};
}  // namespace detail

/// An episodic environment. reset(rng, obs) starts an episode and resizes/writes obs;
/// step(action, next_obs) takes an action in [-1, 1]^act_dim (clipped, not rejected, outside it),
/// counts steps and sets `truncated` when the episode reaches max_episode_steps() without
/// terminating.
template <class E>
concept Environment = detail::HasObsDim<E> && detail::HasActDim<E> &&
                      detail::HasMaxEpisodeSteps<E> && detail::HasName<E> &&
                      detail::HasReferenceReturns<E> && detail::HasReset<E> && detail::HasStep<E>;

/// `static_assert(check_environment<E>())` names each missing member, where a failed concept
/// only says that the whole conjunction failed.
template <class E>
constexpr bool check_environment() {
  static_assert(detail::HasObsDim<E>, "Environment needs `Index obs_dim() const`");
  static_assert(detail::HasActDim<E>, "Environment needs `Index act_dim() const`");
  static_assert(detail::HasMaxEpisodeSteps<E>, "Environment needs `int max_episode_steps() const`");
  static_assert(detail::HasName<E>, "Environment needs `std::string name() const`");
  static_assert(detail::HasReferenceReturns<E>,
                "Environment needs `ReferenceReturns reference_returns() const`");
  static_assert(detail::HasReset<E>, "Environment needs `void reset(Rng&, Eigen::VectorXd& obs)`");
  static_assert(detail::HasStep<E>,
                "Environment needs `StepResult step(const Eigen::VectorXd& action, "
                "Eigen::VectorXd& next_obs)`");
  return Environment<E>;
}

/// Throws unless `action` has act_dim entries, all finite. Values outside [-1, 1] are allowed:
/// the environment clips them.
inline void validate_action(const Eigen::VectorXd& action, Index act_dim, const char* where) {
  if (action.size() != act_dim)
    throw InvalidArgument("wrong dimension of action", where, to_text(act_dim) + " entries",
                          to_text(action.size()) + " entries");
  for (Index i = 0; i < action.size(); ++i)
    if (!std::isfinite(action(i)))
      throw InvalidArgument("non-finite value in action at index " + to_text(i), where,
                            "a finite number (clipped to [-1, 1])", to_text(action(i)));
}

}  // namespace sdv::envs
