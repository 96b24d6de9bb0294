#pragma once
// What HalfCheetah, Hopper and Walker2d share, as Gym's MuJoCo base class does it (v3 semantics,
// specs/mujoco-locomotion.md §5): load the model, remember the reference pose, reset to it plus
// noise and call mj_forward, map actions from [-1, 1] into the actuators' ctrlrange, take
// frame_skip mj_steps per environment step, measure the forward velocity of qpos[0] and count
// steps to the time limit. Each task adds its observation, reward and health rules.
#include <sdv/core/error.hpp>
#include <sdv/core/rng.hpp>
#include <sdv/core/types.hpp>
#include <sdv/envs/environment.hpp>
#include <sdv/envs/mujoco/assets.hpp>
#include <sdv/envs/mujoco/model.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

namespace sdv::envs::mujoco {

/// The result of the physics part of one environment step.
struct Advance {
  double x_before;
  double x_after;
  double x_velocity;  ///< (x_after - x_before) / dt
  double ctrl_sq;     ///< sum of squared controls, in ctrlrange units (after clipping)
};

class LocomotionCore {
 public:
  /// Loads `path` (the bundled `bundled_file` when empty) and checks it has the task's sizes.
  LocomotionCore(const std::string& path, const std::string& bundled_file, const char* task, Index nq,
                 Index nv, Index nu, int frame_skip, int max_episode_steps)
      : sim_(Model::load(path.empty() ? bundled_model_path(bundled_file) : path)),
        frame_skip_(frame_skip),
        max_steps_(max_episode_steps),
        where_(std::string(task) + " environment") {
    const std::string& p = sim_.model_handle().path();
    require(sim_.nq() == nq && sim_.nv() == nv && sim_.nu() == nu,
            "MJCF model has the wrong sizes for " + std::string(task), p,
            "nq " + to_text(nq) + ", nv " + to_text(nv) + ", nu " + to_text(nu),
            "nq " + to_text(sim_.nq()) + ", nv " + to_text(sim_.nv()) + ", nu " + to_text(sim_.nu()));
    require(frame_skip >= 1, "frame skip must be at least 1", where_, ">= 1", to_text(frame_skip));
    require(max_episode_steps >= 1, "max_episode_steps must be at least 1", where_, ">= 1",
            to_text(max_episode_steps));
    const mjModel* m = sim_.model();
    require(m->jnt_type[0] == mjJNT_SLIDE, "the first joint must be the forward slide joint (rootx)", p,
            "a slide joint", "joint type " + to_text(m->jnt_type[0]));
    ctrl_mid_.resize(nu);
    ctrl_half_.resize(nu);
    for (Index i = 0; i < nu; ++i) {
      const double lo = m->actuator_ctrlrange[2 * i], hi = m->actuator_ctrlrange[2 * i + 1];
      require(m->actuator_ctrllimited[i] != 0 && std::isfinite(lo) && std::isfinite(hi) && lo < hi,
              "actuator " + to_text(i) + " needs a control range (ctrllimited, low < high)", p,
              "ctrllimited=\"true\" and a ctrlrange", "ctrlrange [" + to_text(lo) + ", " + to_text(hi) + "]");
      ctrl_mid_(i) = 0.5 * (lo + hi);
      ctrl_half_(i) = 0.5 * (hi - lo);
    }
    init_qpos_ = sim_.qpos0();
    init_qvel_ = Eigen::VectorXd::Zero(nv);
    dt_ = sim_.timestep() * frame_skip;
  }

  Index act_dim() const { return sim_.nu(); }
  int max_episode_steps() const { return max_steps_; }
  int frame_skip() const { return frame_skip_; }
  /// timestep x frame_skip, the time one environment step covers.
  double dt() const { return dt_; }
  int steps() const { return steps_; }
  bool running() const { return running_; }
  const std::string& model_path() const { return sim_.model_handle().path(); }

  const Simulation& simulation() const { return sim_; }
  Eigen::Map<const Eigen::VectorXd> qpos() const { return sim_.qpos(); }
  Eigen::Map<const Eigen::VectorXd> qvel() const { return sim_.qvel(); }
  const Eigen::VectorXd& init_qpos() const { return init_qpos_; }
  const Eigen::VectorXd& init_qvel() const { return init_qvel_; }
  /// The torso frame's forward position qpos[0].
  double x_position() const { return sim_.qpos()(0); }

  /// Starts an episode from (qpos, qvel): mj_resetData, write the state, mj_forward, as Gym's
  /// reset_model/set_state do. For tests and for replaying recorded states.
  void set_state(const Eigen::VectorXd& qpos, const Eigen::VectorXd& qvel) {
    require(qpos.size() == sim_.nq() && qvel.size() == sim_.nv(), "wrong state size", where_ + " set_state",
            "qpos " + to_text(sim_.nq()) + ", qvel " + to_text(sim_.nv()) + " entries",
            "qpos " + to_text(qpos.size()) + ", qvel " + to_text(qvel.size()));
    require(qpos.allFinite() && qvel.allFinite(), "non-finite state", where_ + " set_state", "finite qpos and qvel");
    sim_.reset();
    sim_.qpos() = qpos;
    sim_.qvel() = qvel;
    sim_.forward();
    steps_ = 0;
    running_ = true;
  }

  /// The action in ctrlrange units as the environment applies it: clip(a, -1, 1) mapped linearly
  /// onto [low, high] (the identity when ctrlrange is [-1, 1]).
  double control(const Eigen::VectorXd& action, Index i) const {
    return ctrl_mid_(i) + ctrl_half_(i) * std::clamp(action(i), -1.0, 1.0);
  }

 protected:
  /// Gym's reset: mj_resetData, qpos = init_qpos + noise (nq draws first), qvel = init_qvel +
  /// noise (nv draws), mj_forward. `qpos_noise` and `qvel_noise` take the Rng and return one draw.
  template <class QposNoise, class QvelNoise>
  void reset_with_noise(Rng& rng, QposNoise&& qpos_noise, QvelNoise&& qvel_noise) {
    sim_.reset();
    auto qp = sim_.qpos();
    auto qv = sim_.qvel();
    for (Index i = 0; i < qp.size(); ++i) qp(i) = init_qpos_(i) + qpos_noise(rng);
    for (Index i = 0; i < qv.size(); ++i) qv(i) = init_qvel_(i) + qvel_noise(rng);
    sim_.forward();
    steps_ = 0;
    running_ = true;
  }

  /// Validates and applies the action, then runs frame_skip mj_steps. Allocates nothing.
  Advance advance(const Eigen::VectorXd& action, const char* where) {
    validate_action(action, act_dim(), where);
    if (!running_)
      throw InvalidArgument("step called outside an episode", where, "reset() or set_state() first",
                            steps_ == 0 ? std::string("no episode started")
                                        : "episode ended after " + to_text(steps_) + " steps");
    Advance a{};
    a.x_before = sim_.qpos()(0);
    double* ctrl = sim_.data()->ctrl;
    for (Index i = 0; i < act_dim(); ++i) {
      const double c = control(action, i);
      ctrl[i] = c;
      a.ctrl_sq += c * c;
    }
    sim_.step(frame_skip_);
    a.x_after = sim_.qpos()(0);
    a.x_velocity = (a.x_after - a.x_before) / dt_;
    return a;
  }

  /// Counts the step and returns whether the time limit truncates the episode here.
  bool end_step(bool terminated) {
    ++steps_;
    const bool truncated = !terminated && steps_ >= max_steps_;
    if (terminated || truncated) running_ = false;
    return truncated;
  }

  /// Reward and episode end of the tasks that must stay healthy (Hopper-v3, Walker2d-v3):
  /// forward reward + healthy reward (paid on the terminal step too, as Gym does when unhealthy
  /// terminates) - control cost; terminated when unhealthy. `Config` has Gym's weights.
  template <class Config>
  StepResult healthy_task_step(const Advance& a, bool healthy, const Config& cfg) {
    const double forward_reward = cfg.forward_reward_weight * a.x_velocity;
    const double healthy_reward = (healthy || cfg.terminate_when_unhealthy) ? cfg.healthy_reward : 0.0;
    const double ctrl_cost = cfg.ctrl_cost_weight * a.ctrl_sq;
    const bool terminated = cfg.terminate_when_unhealthy && !healthy;
    const bool truncated = end_step(terminated);
    return {(forward_reward + healthy_reward) - ctrl_cost, terminated, truncated};
  }

  /// qpos[first..nq) then qvel, each velocity clipped to [-vclip, vclip] when vclip > 0.
  void observe_state(Eigen::VectorXd& obs, Index first, double vclip) const {
    const auto qp = sim_.qpos();
    const auto qv = sim_.qvel();
    const Index np = qp.size() - first;
    obs.resize(np + qv.size());
    obs.head(np) = qp.tail(np);
    if (vclip > 0.0)
      obs.tail(qv.size()) = qv.cwiseMax(-vclip).cwiseMin(vclip);
    else
      obs.tail(qv.size()) = qv;
  }

  const std::string& where() const { return where_; }

 private:
  Simulation sim_;
  int frame_skip_;
  int max_steps_;
  std::string where_;
  Eigen::VectorXd ctrl_mid_, ctrl_half_, init_qpos_, init_qvel_;
  double dt_ = 0.0;
  int steps_ = 0;
  bool running_ = false;
};

}  // namespace sdv::envs::mujoco
