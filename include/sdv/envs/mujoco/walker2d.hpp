#pragma once
// Walker2d with Gym's Walker2d-v3 semantics (specs/mujoco-locomotion.md §4.7, §5): frame skip 4
// (dt 0.008), observation qpos[1..8] + clip(qvel, -10, 10) (17; 18 with x), reward
// dx/dt + 1 (healthy, paid on the terminal step too) - 1e-3 * |a|^2, terminated when unhealthy
// after the step: healthy iff 0.8 < height qpos[1] < 2.0 and -1 < pitch qpos[2] < 1 (no state
// range test); 1000-step limit; reset noise U[-0.005, 0.005) on qpos, then on qvel. Actions:
// see half_cheetah.hpp.
#include <sdv/envs/environment.hpp>
#include <sdv/envs/mujoco/locomotion.hpp>
#include <sdv/envs/mujoco/terminations.hpp>

#include <string>
#include <utility>

namespace sdv::envs {

struct Walker2dConfig {
  std::string model_path;  ///< MJCF file; empty: the bundled walker2d.xml
  double forward_reward_weight = 1.0;
  double ctrl_cost_weight = 1e-3;
  double healthy_reward = 1.0;
  bool terminate_when_unhealthy = true;
  OpenRange healthy_z_range{0.8, 2.0};
  OpenRange healthy_angle_range{-1.0, 1.0};
  double reset_noise_scale = 5e-3;
  bool exclude_current_positions_from_observation = true;
  int frame_skip = 4;
  int max_episode_steps = 1000;
};

class Walker2d : public mujoco::LocomotionCore {
 public:
  static constexpr double kRandomReturn = 1.629008;
  static constexpr double kExpertReturn = 4592.3;
  static constexpr double kVelocityClip = 10.0;

  using Termination = Walker2dTermination;

  Walker2d() : Walker2d(Walker2dConfig{}) {}
  explicit Walker2d(const std::string& model_path) : Walker2d(config_with_path(model_path)) {}
  explicit Walker2d(Walker2dConfig cfg)
      : LocomotionCore(cfg.model_path, "walker2d.xml", "walker2d", 9, 9, 6, cfg.frame_skip,
                       cfg.max_episode_steps),
        cfg_(std::move(cfg)) {}

  Termination termination() const {
    Termination t;
    t.z = cfg_.healthy_z_range;
    t.angle = cfg_.healthy_angle_range;
    t.offset = cfg_.exclude_current_positions_from_observation ? 0 : 1;
    t.enabled = cfg_.terminate_when_unhealthy;
    return t;
  }

  const Walker2dConfig& config() const { return cfg_; }
  Index obs_dim() const { return cfg_.exclude_current_positions_from_observation ? 17 : 18; }
  std::string name() const { return "walker2d"; }
  ReferenceReturns reference_returns() const { return {kRandomReturn, kExpertReturn}; }

  void reset(Rng& rng, Eigen::VectorXd& obs) {
    const double s = cfg_.reset_noise_scale;
    auto u = [s](Rng& r) { return r.uniform(-s, s); };
    reset_with_noise(rng, u, u);
    observe(obs);
  }

  StepResult step(const Eigen::VectorXd& action, Eigen::VectorXd& next_obs) {
    const mujoco::Advance a = advance(action, "Walker2d::step");
    observe(next_obs);
    return healthy_task_step(a, is_healthy(), cfg_);
  }

  /// Walker2d-v3's is_healthy on the current state.
  bool is_healthy() const {
    const auto qp = qpos();
    return cfg_.healthy_z_range.contains(qp(1)) && cfg_.healthy_angle_range.contains(qp(2));
  }

  void observe(Eigen::VectorXd& obs) const {
    observe_state(obs, cfg_.exclude_current_positions_from_observation ? 1 : 0, kVelocityClip);
  }

 private:
  static Walker2dConfig config_with_path(const std::string& p) {
    Walker2dConfig c;
    c.model_path = p;
    return c;
  }
  Walker2dConfig cfg_;
};

static_assert(check_environment<Walker2d>());

}  // namespace sdv::envs
