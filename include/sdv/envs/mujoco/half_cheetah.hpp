#pragma once
// HalfCheetah with Gym's HalfCheetah-v3 semantics (specs/mujoco-locomotion.md §2.5, §5): frame
// skip 5 (dt 0.05), observation qpos[1..8] + qvel (17, unclipped; 18 with x), reward
// forward_reward_weight * dx/dt - ctrl_cost_weight * |a|^2, never terminates, 1000-step limit,
// reset noise U[-0.1, 0.1) on qpos and 0.1 * N(0, 1) on qvel.
//
// Actions in [-1, 1] are clipped to that box (the environment interface) and mapped onto the
// actuators' ctrlrange ([-1, 1] in the bundled model, so unchanged). The control cost is taken on
// the clipped action: D4RL's wrapper clips before Gym sees the action, and Gym's v3 class itself
// would differ from this only for actions outside [-1, 1].
#include <sdv/envs/environment.hpp>
#include <sdv/envs/mujoco/locomotion.hpp>
#include <sdv/envs/termination.hpp>

#include <string>
#include <utility>

namespace sdv::envs {

struct HalfCheetahConfig {
  std::string model_path;  ///< MJCF file; empty: the bundled half_cheetah.xml
  double forward_reward_weight = 1.0;
  double ctrl_cost_weight = 0.1;
  double reset_noise_scale = 0.1;
  bool exclude_current_positions_from_observation = true;
  int frame_skip = 5;
  int max_episode_steps = 1000;
};

class HalfCheetah : public mujoco::LocomotionCore {
 public:
  /// D4RL's reference returns (d4rl/infos.py).
  static constexpr double kRandomReturn = -280.178953;
  static constexpr double kExpertReturn = 12135.0;

  using Termination = NeverTerminates;
  static Termination termination() { return {}; }

  HalfCheetah() : HalfCheetah(HalfCheetahConfig{}) {}
  explicit HalfCheetah(const std::string& model_path) : HalfCheetah(config_with_path(model_path)) {}
  explicit HalfCheetah(HalfCheetahConfig cfg)
      : LocomotionCore(cfg.model_path, "half_cheetah.xml", "halfcheetah", 9, 9, 6, cfg.frame_skip,
                       cfg.max_episode_steps),
        cfg_(std::move(cfg)) {}

  const HalfCheetahConfig& config() const { return cfg_; }
  Index obs_dim() const { return cfg_.exclude_current_positions_from_observation ? 17 : 18; }
  std::string name() const { return "halfcheetah"; }
  ReferenceReturns reference_returns() const { return {kRandomReturn, kExpertReturn}; }

  void reset(Rng& rng, Eigen::VectorXd& obs) {
    const double s = cfg_.reset_noise_scale;
    reset_with_noise(rng, [s](Rng& r) { return r.uniform(-s, s); },
                     [s](Rng& r) { return s * r.normal(); });
    observe(obs);
  }

  StepResult step(const Eigen::VectorXd& action, Eigen::VectorXd& next_obs) {
    const mujoco::Advance a = advance(action, "HalfCheetah::step");
    const double forward_reward = cfg_.forward_reward_weight * a.x_velocity;
    const double ctrl_cost = cfg_.ctrl_cost_weight * a.ctrl_sq;
    observe(next_obs);
    const bool truncated = end_step(false);
    return {forward_reward - ctrl_cost, false, truncated};
  }

  /// The observation of the current state.
  void observe(Eigen::VectorXd& obs) const {
    observe_state(obs, cfg_.exclude_current_positions_from_observation ? 1 : 0, 0.0);
  }

 private:
  static HalfCheetahConfig config_with_path(const std::string& p) {
    HalfCheetahConfig c;
    c.model_path = p;
    return c;
  }
  HalfCheetahConfig cfg_;
};

static_assert(check_environment<HalfCheetah>());

}  // namespace sdv::envs
