// Equivalence check for the MuJoCo locomotion environments (issue 6's bar).
//
//  1. Always: each environment class (HalfCheetah, Hopper, Walker2d) against an independent
//     re-implementation of the Gym v3 definitions written here directly on mjModel/mjData (it
//     shares no code with the environment classes), on the bundled model: same reset draws, same
//     actions, 1000 steps; observations and rewards must agree to --tol (1e-6).
//  2. With --gym-dir DIR (or the environment variable SDV_GYM_MUJOCO_ASSETS): Gym's own model files
//     DIR/{half_cheetah,hopper,walker2d}.xml and the bundled ones, each loaded by path into the same
//     environment class, must give the same trajectories to --tol; the re-implementation on Gym's
//     files is compared with the class on the bundled files as well.
//
// Two protocols per task: "episodes" (uniform random actions in [-1, 1], reset with noise after
// each termination, 1000 steps in all) and "long" (one noisy reset, then 1000 steps with
// terminate_when_unhealthy off, so hopper and walker2d run the whole 1000 steps open loop; the
// cheetah never terminates, so for it both are single 1000-step episodes).
// Prints the largest absolute deviation per task, protocol and comparison; exit code 1 when any
// exceeds the tolerance or a termination flag differs, 2 on bad arguments.
#include <sdv/envs/mujoco.hpp>

#include <mujoco/mujoco.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

using namespace sdv;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// ---- Gym v3, re-implemented on the raw C API --------------------------------------------------

enum class Task { HalfCheetah, Hopper, Walker2d };

struct GymV3Spec {
  int frame_skip;
  double ctrl_cost_weight;
  double healthy_reward;     // 0 for the cheetah (no healthy term)
  double reset_noise_scale;
  bool qvel_noise_normal;    // cheetah: qvel += scale * N(0, 1); others uniform
  double velocity_clip;      // 0: no clipping
};

GymV3Spec spec_of(Task t) {
  switch (t) {
    case Task::HalfCheetah: return {5, 0.1, 0.0, 0.1, true, 0.0};
    case Task::Hopper: return {4, 1e-3, 1.0, 5e-3, false, 10.0};
    case Task::Walker2d: return {4, 1e-3, 1.0, 5e-3, false, 10.0};
  }
  return {};
}

class RawGymV3 {
 public:
  RawGymV3(const std::string& path, Task task, bool terminate_when_unhealthy)
      : task_(task), spec_(spec_of(task)), terminate_(terminate_when_unhealthy) {
    char err[1000] = "";
    m_ = mj_loadXML(path.c_str(), nullptr, err, sizeof err);
    if (m_ == nullptr) throw std::runtime_error(path + ": " + err);
    d_ = mj_makeData(m_);
    init_qpos_.assign(m_->qpos0, m_->qpos0 + m_->nq);
  }
  ~RawGymV3() {
    mj_deleteData(d_);
    mj_deleteModel(m_);
  }
  RawGymV3(const RawGymV3&) = delete;
  RawGymV3& operator=(const RawGymV3&) = delete;

  int nu() const { return m_->nu; }

  void reset(Rng& rng, std::vector<double>& obs) {
    mj_resetData(m_, d_);
    const double s = spec_.reset_noise_scale;
    for (int i = 0; i < m_->nq; ++i) d_->qpos[i] = init_qpos_[i] + rng.uniform(-s, s);
    for (int i = 0; i < m_->nv; ++i)
      d_->qvel[i] = 0.0 + (spec_.qvel_noise_normal ? s * rng.normal() : rng.uniform(-s, s));
    mj_forward(m_, d_);
    get_obs(obs);
  }

  // data.ctrl[:] = action; frame_skip mj_steps; reward and termination as in the v3 classes.
  void step(const std::vector<double>& action, std::vector<double>& obs, double& reward, bool& terminated) {
    const double x_before = d_->qpos[0];
    for (int i = 0; i < m_->nu; ++i) d_->ctrl[i] = action[i];
    for (int k = 0; k < spec_.frame_skip; ++k) mj_step(m_, d_);
    const double x_after = d_->qpos[0];
    const double dt = m_->opt.timestep * spec_.frame_skip;
    const double x_velocity = (x_after - x_before) / dt;
    double sq = 0.0;
    for (double a : action) sq += a * a;
    const double ctrl_cost = spec_.ctrl_cost_weight * sq;
    const double forward_reward = 1.0 * x_velocity;
    if (task_ == Task::HalfCheetah) {
      reward = forward_reward - ctrl_cost;
      terminated = false;
    } else {
      const bool healthy = is_healthy();
      const double healthy_reward = (healthy || terminate_) ? spec_.healthy_reward : 0.0;
      reward = (forward_reward + healthy_reward) - ctrl_cost;
      terminated = terminate_ ? !healthy : false;
    }
    get_obs(obs);
  }

 private:
  bool is_healthy() const {
    const double z = d_->qpos[1], angle = d_->qpos[2];
    if (task_ == Task::Hopper) {
      // state_vector()[2:] = qpos[2:] and the unclipped qvel, each in (-100, 100)
      bool state_ok = true;
      for (int i = 2; i < m_->nq; ++i) state_ok = state_ok && (-100.0 < d_->qpos[i] && d_->qpos[i] < 100.0);
      for (int i = 0; i < m_->nv; ++i) state_ok = state_ok && (-100.0 < d_->qvel[i] && d_->qvel[i] < 100.0);
      return state_ok && (0.7 < z && z < kInf) && (-0.2 < angle && angle < 0.2);
    }
    return (0.8 < z && z < 2.0) && (-1.0 < angle && angle < 1.0);
  }

  void get_obs(std::vector<double>& obs) const {
    obs.clear();
    for (int i = 1; i < m_->nq; ++i) obs.push_back(d_->qpos[i]);
    for (int i = 0; i < m_->nv; ++i) {
      double v = d_->qvel[i];
      if (spec_.velocity_clip > 0) v = std::min(std::max(v, -spec_.velocity_clip), spec_.velocity_clip);
      obs.push_back(v);
    }
  }

  Task task_;
  GymV3Spec spec_;
  bool terminate_;
  mjModel* m_ = nullptr;
  mjData* d_ = nullptr;
  std::vector<double> init_qpos_;
};

// ---- the environment classes behind one interface ---------------------------------------------

struct EnvRunner {
  virtual ~EnvRunner() = default;
  virtual int nu() const = 0;
  virtual void reset(Rng& rng, std::vector<double>& obs) = 0;
  virtual void step(const std::vector<double>& a, std::vector<double>& obs, double& reward, bool& terminated) = 0;
};

template <class Env>
struct ClassRunner final : EnvRunner {
  Env env;
  Eigen::VectorXd o, act;
  explicit ClassRunner(Env e) : env(std::move(e)), act(env.act_dim()) {}
  int nu() const override { return static_cast<int>(env.act_dim()); }
  void reset(Rng& rng, std::vector<double>& obs) override {
    env.reset(rng, o);
    obs.assign(o.data(), o.data() + o.size());
  }
  void step(const std::vector<double>& a, std::vector<double>& obs, double& reward, bool& terminated) override {
    for (int i = 0; i < nu(); ++i) act(i) = a[i];
    const auto r = env.step(act, o);
    obs.assign(o.data(), o.data() + o.size());
    reward = r.reward;
    terminated = r.terminated;
  }
};

struct RawRunner final : EnvRunner {
  RawGymV3 raw;
  RawRunner(const std::string& path, Task t, bool terminate) : raw(path, t, terminate) {}
  int nu() const override { return raw.nu(); }
  void reset(Rng& rng, std::vector<double>& obs) override { raw.reset(rng, obs); }
  void step(const std::vector<double>& a, std::vector<double>& obs, double& reward, bool& terminated) override {
    raw.step(a, obs, reward, terminated);
  }
};

std::unique_ptr<EnvRunner> make_class(Task t, const std::string& path, bool terminate) {
  switch (t) {
    case Task::HalfCheetah: {
      envs::HalfCheetahConfig c;
      c.model_path = path;
      return std::make_unique<ClassRunner<envs::HalfCheetah>>(envs::HalfCheetah(c));
    }
    case Task::Hopper: {
      envs::HopperConfig c;
      c.model_path = path;
      c.terminate_when_unhealthy = terminate;
      return std::make_unique<ClassRunner<envs::Hopper>>(envs::Hopper(c));
    }
    case Task::Walker2d: {
      envs::Walker2dConfig c;
      c.model_path = path;
      c.terminate_when_unhealthy = terminate;
      return std::make_unique<ClassRunner<envs::Walker2d>>(envs::Walker2d(c));
    }
  }
  return nullptr;
}

struct Deviation {
  double obs = 0, reward = 0;
  int flag_mismatches = 0, steps = 0, episodes = 0;
};

// Runs a and b side by side: same reset draws (each its own copy of the seeded Rng), same actions.
Deviation compare(EnvRunner& a, EnvRunner& b, bool long_protocol, int steps, std::uint64_t seed) {
  Deviation dev;
  Rng ra(seed), rb(seed), act_rng(seed ^ 0xA5A5A5A5ull);
  std::vector<double> oa, ob, action(static_cast<std::size_t>(a.nu()));
  auto diff = [](const std::vector<double>& x, const std::vector<double>& y) {
    if (x.size() != y.size()) return kInf;
    double m = 0;
    for (std::size_t i = 0; i < x.size(); ++i) m = std::max(m, std::abs(x[i] - y[i]));
    return m;
  };
  a.reset(ra, oa);
  b.reset(rb, ob);
  dev.obs = diff(oa, ob);
  dev.episodes = 1;
  int in_episode = 0;
  for (int t = 0; t < steps; ++t) {
    for (int i = 0; i < a.nu(); ++i)
      action[static_cast<std::size_t>(i)] =
          long_protocol ? std::clamp(0.9 * std::sin(0.07 * t + 1.3 * i) + 0.1 * act_rng.uniform(-1, 1), -1.0, 1.0)
                        : act_rng.uniform(-1, 1);
    double rew_a = 0, rew_b = 0;
    bool term_a = false, term_b = false;
    a.step(action, oa, rew_a, term_a);
    b.step(action, ob, rew_b, term_b);
    ++in_episode;
    dev.obs = std::max(dev.obs, diff(oa, ob));
    dev.reward = std::max(dev.reward, std::abs(rew_a - rew_b));
    if (!std::isfinite(rew_a) || !std::isfinite(rew_b)) dev.reward = kInf;
    dev.flag_mismatches += term_a != term_b;
    ++dev.steps;
    // Reset on termination (either side; a mismatch is already counted) or at the time limit.
    if ((term_a || term_b || in_episode >= 1000) && t + 1 < steps) {
      a.reset(ra, oa);
      b.reset(rb, ob);
      dev.obs = std::max(dev.obs, diff(oa, ob));
      ++dev.episodes;
      in_episode = 0;
    }
  }
  return dev;
}

const char* task_name(Task t) {
  return t == Task::HalfCheetah ? "halfcheetah" : t == Task::Hopper ? "hopper" : "walker2d";
}
const char* task_file(Task t) {
  return t == Task::HalfCheetah ? "half_cheetah.xml" : t == Task::Hopper ? "hopper.xml" : "walker2d.xml";
}

void usage() {
  std::fprintf(stderr,
               "usage: sdv_mujoco_equivalence [--gym-dir DIR] [--steps N] [--tol T] [--seed S]\n"
               "  DIR holds Gym's half_cheetah.xml, hopper.xml and walker2d.xml (also taken from the\n"
               "  environment variable SDV_GYM_MUJOCO_ASSETS). Without it only the class-vs-reference\n"
               "  comparison on the bundled models runs.\n");
}

}  // namespace

int main(int argc, char** argv) {
  std::string gym_dir;
  if (const char* e = std::getenv("SDV_GYM_MUJOCO_ASSETS")) gym_dir = e;
  int steps = 1000;
  double tol = 1e-6;
  std::uint64_t seed = 2024;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--gym-dir" && has_value) gym_dir = argv[++i];
    else if (a == "--steps" && has_value) steps = std::atoi(argv[++i]);
    else if (a == "--tol" && has_value) tol = std::atof(argv[++i]);
    else if (a == "--seed" && has_value) seed = std::strtoull(argv[++i], nullptr, 10);
    else if (a == "--help" || a == "-h") {
      usage();
      return 0;
    } else {
      usage();
      return 2;
    }
  }
  if (steps < 1 || !(tol > 0)) {
    usage();
    return 2;
  }
  if (!gym_dir.empty()) {
    for (Task t : {Task::HalfCheetah, Task::Hopper, Task::Walker2d})
      if (!std::filesystem::is_regular_file(std::filesystem::path(gym_dir) / task_file(t))) {
        std::fprintf(stderr, "sdv_mujoco_equivalence: no %s in --gym-dir %s\n", task_file(t), gym_dir.c_str());
        return 2;
      }
  }
  std::printf("MuJoCo %s, %d steps per comparison, tolerance %.1e, seed %llu\n",
              envs::mujoco::mujoco_version_string().c_str(), steps, tol, static_cast<unsigned long long>(seed));
  std::printf("%-12s %-9s %-34s %12s %12s %6s %9s\n", "task", "protocol", "comparison", "max|d obs|",
              "max|d rew|", "flags", "episodes");
  bool ok = true;
  try {
    for (Task t : {Task::HalfCheetah, Task::Hopper, Task::Walker2d}) {
      const std::string bundled = envs::mujoco::bundled_model_path(task_file(t));
      const std::string gym = gym_dir.empty() ? "" : (std::filesystem::path(gym_dir) / task_file(t)).string();
      for (bool long_protocol : {false, true}) {
        const bool terminate = !long_protocol;
        auto report = [&](const char* what, const Deviation& d) {
          const bool pass = d.obs <= tol && d.reward <= tol && d.flag_mismatches == 0;
          ok = ok && pass;
          std::printf("%-12s %-9s %-34s %12.3e %12.3e %6d %9d%s\n", task_name(t), long_protocol ? "long" : "episodes",
                      what, d.obs, d.reward, d.flag_mismatches, d.episodes, pass ? "" : "  FAIL");
        };
        {
          auto cls = make_class(t, bundled, terminate);
          RawRunner raw(bundled, t, terminate);
          report("class vs Gym v3 reference (bundled)", compare(*cls, raw, long_protocol, steps, seed));
        }
        if (!gym.empty()) {
          auto cls_bundled = make_class(t, bundled, terminate);
          auto cls_gym = make_class(t, gym, terminate);
          report("bundled vs Gym model (class)", compare(*cls_bundled, *cls_gym, long_protocol, steps, seed));
          RawRunner raw_gym(gym, t, terminate);
          auto cls = make_class(t, bundled, terminate);
          report("class (bundled) vs reference (Gym)", compare(*cls, raw_gym, long_protocol, steps, seed));
        }
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sdv_mujoco_equivalence: %s\n", e.what());
    return 2;
  }
  std::printf("%s\n", ok ? "equivalence: PASS" : "equivalence: FAIL");
  return ok ? 0 : 1;
}
