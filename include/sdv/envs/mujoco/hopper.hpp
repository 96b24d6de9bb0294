#pragma once
// Hopper with Gym's Hopper-v3 semantics (specs/mujoco-locomotion.md §3.7, §5): frame skip 4
// (dt 0.008), observation qpos[1..5] + clip(qvel, -10, 10) (11; 12 with x), reward
// dx/dt + 1 (healthy, paid on the terminal step too) - 1e-3 * |a|^2, terminated when unhealthy
// after the step: healthy iff -100 < s < 100 for qpos[2..] and the unclipped qvel, height
// qpos[1] > 0.7 and |pitch qpos[2]| < 0.2 (all strict); 1000-step limit; reset noise
// U[-0.005, 0.005) on qpos, then on qvel. Actions: see half_cheetah.hpp (clipped, then the
// control cost).
#include <sdv/envs/environment.hpp>
#include <sdv/envs/mujoco/locomotion.hpp>
#include <sdv/envs/mujoco/terminations.hpp>

#include <limits>
#include <string>
#include <utility>

namespace sdv::envs {

struct HopperConfig {
  std::string model_path;  ///< MJCF file; empty: the bundled hopper.xml
  double forward_reward_weight = 1.0;
  double ctrl_cost_weight = 1e-3;
  double healthy_reward = 1.0;
  bool terminate_when_unhealthy = true;
  OpenRange healthy_state_range{-100.0, 100.0};
  OpenRange healthy_z_range{0.7, std::numeric_limits<double>::infinity()};
  OpenRange healthy_angle_range{-0.2, 0.2};
  double reset_noise_scale = 5e-3;
  bool exclude_current_positions_from_observation = true;
  int frame_skip = 4;
  int max_episode_steps = 1000;
};

class Hopper : public mujoco::LocomotionCore {
 public:
  static constexpr double kRandomReturn = -20.272305;
  static constexpr double kExpertReturn = 3234.3;
  static constexpr double kVelocityClip = 10.0;

  using Termination = HopperTermination;

  Hopper() : Hopper(HopperConfig{}) {}
  explicit Hopper(const std::string& model_path) : Hopper(config_with_path(model_path)) {}
  explicit Hopper(HopperConfig cfg)
      : LocomotionCore(cfg.model_path, "hopper.xml", "hopper", 6, 6, 3, cfg.frame_skip, cfg.max_episode_steps),
        cfg_(std::move(cfg)) {}

  /// The rollout termination function for this configuration's thresholds and layout.
  Termination termination() const {
    Termination t;
    t.state = cfg_.healthy_state_range;
    t.z = cfg_.healthy_z_range;
    t.angle = cfg_.healthy_angle_range;
    t.offset = cfg_.exclude_current_positions_from_observation ? 0 : 1;
    t.enabled = cfg_.terminate_when_unhealthy;
    return t;
  }

  const HopperConfig& config() const { return cfg_; }
  Index obs_dim() const { return cfg_.exclude_current_positions_from_observation ? 11 : 12; }
  std::string name() const { return "hopper"; }
  ReferenceReturns reference_returns() const { return {kRandomReturn, kExpertReturn}; }

  void reset(Rng& rng, Eigen::VectorXd& obs) {
    const double s = cfg_.reset_noise_scale;
    auto u = [s](Rng& r) { return r.uniform(-s, s); };
    reset_with_noise(rng, u, u);
    observe(obs);
  }

  StepResult step(const Eigen::VectorXd& action, Eigen::VectorXd& next_obs) {
    const mujoco::Advance a = advance(action, "Hopper::step");
    observe(next_obs);
    return healthy_task_step(a, is_healthy(), cfg_);
  }

  /// Hopper-v3's is_healthy on the current state (unclipped velocities).
  bool is_healthy() const {
    const auto qp = qpos();
    const auto qv = qvel();
    for (Index i = 2; i < qp.size(); ++i)
      if (!cfg_.healthy_state_range.contains(qp(i))) return false;
    for (Index i = 0; i < qv.size(); ++i)
      if (!cfg_.healthy_state_range.contains(qv(i))) return false;
    return cfg_.healthy_z_range.contains(qp(1)) && cfg_.healthy_angle_range.contains(qp(2));
  }

  void observe(Eigen::VectorXd& obs) const {
    observe_state(obs, cfg_.exclude_current_positions_from_observation ? 1 : 0, kVelocityClip);
  }

 private:
  static HopperConfig config_with_path(const std::string& p) {
    HopperConfig c;
    c.model_path = p;
    return c;
  }
  HopperConfig cfg_;
};

static_assert(check_environment<Hopper>());
static_assert(TerminationFunction<Hopper::Termination, float>);

}  // namespace sdv::envs
