// The MuJoCo locomotion environments: sizes, the bundled models' compiled values and check
// rollouts (specs/mujoco-locomotion.md §2.4, §3.6, §4.6, §9), determinism, rewards recomputed from
// qpos/qvel, health thresholds at their boundaries, the rollout termination functors against the
// environments, model-loading errors, and a step that allocates nothing. Built with
// EIGEN_RUNTIME_NO_MALLOC (see tests/CMakeLists.txt).
#include <sdv/envs/builtin.hpp>
#include <sdv/envs/mujoco.hpp>

#include "temp_dir.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

using namespace sdv;
using namespace sdv::envs;

namespace {

// §9's action sequence: a_i = 0.9 sin(0.07 t + 1.3 i).
Eigen::VectorXd check_action(int t, Index nu) {
  Eigen::VectorXd a(nu);
  for (Index i = 0; i < nu; ++i) a(i) = 0.9 * std::sin(0.07 * t + 1.3 * static_cast<double>(i));
  return a;
}

template <class Env>
void start_at_reference_pose(Env& env) {
  env.set_state(env.init_qpos(), env.init_qvel());
}

std::string temp_file(const sdv::tests::TempDir& dir, const std::string& name, const std::string& content) {
  const std::string p = dir.file(name);
  std::ofstream(p) << content;
  return p;
}

double up(double x) { return std::nextafter(x, std::numeric_limits<double>::infinity()); }
double down(double x) { return std::nextafter(x, -std::numeric_limits<double>::infinity()); }

}  // namespace

// ---- sizes -------------------------------------------------------------------------------------

TEST(Mujoco, Dimensions) {
  Rng rng(1);
  Eigen::VectorXd obs;
  HalfCheetah c;
  EXPECT_EQ(c.obs_dim(), 17);
  EXPECT_EQ(c.act_dim(), 6);
  c.reset(rng, obs);
  EXPECT_EQ(obs.size(), 17);
  Hopper h;
  EXPECT_EQ(h.obs_dim(), 11);
  EXPECT_EQ(h.act_dim(), 3);
  h.reset(rng, obs);
  EXPECT_EQ(obs.size(), 11);
  Walker2d w;
  EXPECT_EQ(w.obs_dim(), 17);
  EXPECT_EQ(w.act_dim(), 6);
  w.reset(rng, obs);
  EXPECT_EQ(obs.size(), 17);
  for (int max : {c.max_episode_steps(), h.max_episode_steps(), w.max_episode_steps()}) EXPECT_EQ(max, 1000);
  EXPECT_EQ(c.name(), "halfcheetah");
  EXPECT_EQ(h.name(), "hopper");
  EXPECT_EQ(w.name(), "walker2d");

  HopperConfig hc;
  hc.exclude_current_positions_from_observation = false;
  Hopper hx(hc);
  EXPECT_EQ(hx.obs_dim(), 12);
  hx.reset(rng, obs);
  ASSERT_EQ(obs.size(), 12);
  EXPECT_EQ(obs(0), hx.qpos()(0));
  HalfCheetahConfig cc;
  cc.exclude_current_positions_from_observation = false;
  EXPECT_EQ(HalfCheetah(cc).obs_dim(), 18);
  Walker2dConfig wc;
  wc.exclude_current_positions_from_observation = false;
  EXPECT_EQ(Walker2d(wc).obs_dim(), 18);
}

TEST(Mujoco, ReferenceReturnsAreD4rls) {
  EXPECT_EQ(HalfCheetah().reference_returns().random, -280.178953);
  EXPECT_EQ(HalfCheetah().reference_returns().expert, 12135.0);
  EXPECT_EQ(Hopper().reference_returns().random, -20.272305);
  EXPECT_EQ(Hopper().reference_returns().expert, 3234.3);
  EXPECT_EQ(Walker2d().reference_returns().random, 1.629008);
  EXPECT_EQ(Walker2d().reference_returns().expert, 4592.3);
}

// ---- the bundled models' compiled values (MuJoCo 2.2.2, spec §2.4, §3.6, §4.6) -----------------

namespace {
struct BodyCheck {
  const char* name;
  double mass;
  double ipos[3];
  double inertia[3];
};

void check_bodies(const mjModel* m, const std::vector<BodyCheck>& bodies, double total) {
  double sum = 0;
  for (int b = 0; b < m->nbody; ++b) sum += m->body_mass[b];
  EXPECT_NEAR(sum, total, 1e-12);
  for (const auto& c : bodies) {
    const int id = mj_name2id(m, mjOBJ_BODY, c.name);
    ASSERT_GE(id, 0) << c.name;
    EXPECT_NEAR(m->body_mass[id], c.mass, 1e-12) << c.name;
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(m->body_ipos[3 * id + k], c.ipos[k], 1e-12) << c.name << " ipos " << k;
      EXPECT_NEAR(m->body_inertia[3 * id + k], c.inertia[k], 1e-12) << c.name << " inertia " << k;
    }
  }
}
}  // namespace

TEST(Mujoco, HalfCheetahModelMatchesSpec) {
  HalfCheetah env;
  const mjModel* m = env.simulation().model();
  EXPECT_EQ(m->nq, 9);
  EXPECT_EQ(m->nv, 9);
  EXPECT_EQ(m->nu, 6);
  EXPECT_EQ(m->opt.timestep, 0.01);
  EXPECT_EQ(m->opt.integrator, mjINT_EULER);
  EXPECT_EQ(env.frame_skip(), 5);
  EXPECT_EQ(env.dt(), 0.05);
  check_bodies(m,
               {{"torso", 6.2502092050209201, {0.15238987816307403, 0, 0.025398313027179008},
                 {0.89711768811174342, 0.88565545223515785, 0.017960923407966355}},
                {"bthigh", 1.5435146443514645, {0.1, 0, -0.13}, {0.01684433958158996, 0.01684433958158996, 0.0015760215899581589}},
                {"bshin", 1.5874476987447697, {-0.14, 0, -0.07}, {0.018267419079497905, 0.018267419079497905, 0.0016225027615062756}},
                {"bfoot", 1.0953974895397491, {0.03, 0, -0.097}, {0.0063524232635983275, 0.0063524232635983275, 0.0011019136401673642}},
                {"fthigh", 1.4380753138075317, {-0.07, 0, -0.12}, {0.013739643347280341, 0.013739643347280341, 0.0014644667782426782}},
                {"fshin", 1.2008368200836821, {0.065, 0, -0.09}, {0.0082221086192468609, 0.0082221086192468609, 0.001213468451882845}},
                {"ffoot", 0.8845188284518829, {0.045, 0, -0.07}, {0.0035291094560669458, 0.0035291094560669458, 0.00087880401673640172}}},
               14.000000000000002);
  const std::vector<std::pair<const char*, std::array<double, 4>>> quats = {
      {"torso", {0.70710678118654757, 0, -0.70710678118654746, 0}},
      {"head", {0.90687004229933665, 0, 0.42141040136664804, 0}},
      {"bthigh", {-0.32328956686350335, 0, -0.94630008768741447, 0}},
      {"bshin", {0.52761993154840692, 0, -0.84948055176846426, 0}},
      {"bfoot", {0.99090133120454793, 0, -0.13459031100734831, 0}},
      {"fthigh", {0.96638997813451322, 0, 0.25708055189215512, 0}},
      {"fshin", {0.95533648912560598, 0, -0.29552020666133955, 0}},
      {"ffoot", {0.95533648912560598, 0, -0.29552020666133955, 0}}};
  for (const auto& [name, q] : quats) {
    const int g = mj_name2id(m, mjOBJ_GEOM, name);
    ASSERT_GE(g, 0) << name;
    for (int k = 0; k < 4; ++k) EXPECT_NEAR(m->geom_quat[4 * g + k], q[k], 1e-15) << name;
  }
  const double gear[6] = {120, 90, 60, 120, 60, 30};
  for (int i = 0; i < 6; ++i) EXPECT_EQ(m->actuator_gear[6 * i], gear[i]);
}

TEST(Mujoco, HopperModelMatchesSpec) {
  Hopper env;
  const mjModel* m = env.simulation().model();
  EXPECT_EQ(m->nq, 6);
  EXPECT_EQ(m->nv, 6);
  EXPECT_EQ(m->nu, 3);
  EXPECT_EQ(m->opt.timestep, 0.002);
  EXPECT_EQ(m->opt.integrator, mjINT_RK4);
  EXPECT_EQ(env.frame_skip(), 4);
  EXPECT_EQ(env.dt(), 0.008);
  check_bodies(m,
               {{"torso", 3.6651914291880923, {0, 0, 0}, {0.069245938072875005, 0.069245938072875005, 0.004450589592585541}},
                {"thigh", 4.0578905108868177, {0, 0, -0.2250000000000001}, {0.093298756826921944, 0.093298756826921944, 0.0049414634447089477}},
                {"leg", 2.7813566959781637, {0, 0, 0}, {0.072302540173209709, 0.072302540173209709, 0.0021821921450855186}},
                {"foot", 5.3155747698739306, {-0.065, 0, 0.1}, {0.1035230805900054, 0.1035230805900054, 0.0092423142594488857}}},
               15.820013405927003);
  EXPECT_EQ(m->qpos0[1], 1.25);
  EXPECT_EQ(env.init_qpos()(1), 1.25);
  // Self-collision on, condim 1 and margin 0.001 on the hopper's geoms (spec §10.4-6).
  const int foot = mj_name2id(m, mjOBJ_GEOM, "foot_geom");
  ASSERT_GE(foot, 0);
  EXPECT_EQ(m->geom_conaffinity[foot], 1);
  EXPECT_EQ(m->geom_condim[foot], 1);
  EXPECT_EQ(m->geom_margin[foot], 0.001);
  EXPECT_EQ(m->geom_friction[3 * foot], 2.0);
}

TEST(Mujoco, Walker2dModelMatchesSpec) {
  Walker2d env;
  const mjModel* m = env.simulation().model();
  EXPECT_EQ(m->nq, 9);
  EXPECT_EQ(m->nv, 9);
  EXPECT_EQ(m->nu, 6);
  EXPECT_EQ(m->opt.integrator, mjINT_RK4);
  EXPECT_EQ(env.dt(), 0.008);
  const double leg[3] = {0.072302540173209709, 0.072302540173209709, 0.0021821921450855186};
  const double thigh[3] = {0.093298756826921944, 0.093298756826921944, 0.0049414634447089477};
  const double foot[3] = {0.023997746634829429, 0.023997746634829429, 0.0053743853843491313};
  check_bodies(m,
               {{"torso", 3.6651914291880923, {0, 0, 0}, {0.069245938072875005, 0.069245938072875005, 0.004450589592585541}},
                {"thigh", 4.0578905108868177, {0, 0, -0.2250000000000001}, {thigh[0], thigh[1], thigh[2]}},
                {"thigh_left", 4.0578905108868177, {0, 0, -0.2250000000000001}, {thigh[0], thigh[1], thigh[2]}},
                {"leg", 2.7813566959781637, {0, 0, 0}, {leg[0], leg[1], leg[2]}},
                {"leg_left", 2.7813566959781637, {0, 0, 0}, {leg[0], leg[1], leg[2]}},
                {"foot", 3.1667253948185117, {-0.1, 0, 0.1}, {foot[0], foot[1], foot[2]}},
                {"foot_left", 3.1667253948185117, {-0.1, 0, 0.1}, {foot[0], foot[1], foot[2]}}},
               23.677136632555076);
  EXPECT_EQ(m->geom_friction[3 * mj_name2id(m, mjOBJ_GEOM, "foot_left_geom")], 1.9);
  EXPECT_EQ(m->geom_friction[3 * mj_name2id(m, mjOBJ_GEOM, "foot_geom")], 0.9);
}

// ---- the spec's check rollouts (§9), to 1e-9 ---------------------------------------------------

TEST(Mujoco, HalfCheetahCheckRollout) {
  HalfCheetah env;
  start_at_reference_pose(env);
  Eigen::VectorXd obs;
  double ret = 0;
  for (int t = 0; t < 30; ++t) {
    const auto r = env.step(check_action(t, 6), obs);
    EXPECT_FALSE(r.terminated);
    ret += r.reward;
    const int n = t + 1;
    if (n == 1) {
      EXPECT_NEAR(r.reward, -0.5109842912, 1e-9);
      const double qp[9] = {-0.0154486074, -0.0287150866, -0.0111894622, -0.0935172489, 0.2906393338,
                            0.1642862522, -0.1541871675, -0.1746615609, 0.1068965891};
      const double qv[9] = {-0.3889351786, -0.8663982894, -0.1691161112, -1.5163004429, 6.7582409651,
                            3.9015940976, -4.8364234976, -4.8704138264, 2.6906949266};
      for (int i = 0; i < 9; ++i) {
        EXPECT_NEAR(env.qpos()(i), qp[i], 1e-9) << i;
        EXPECT_NEAR(env.qvel()(i), qv[i], 1e-9) << i;
      }
    }
    if (n == 10) {
      EXPECT_NEAR(ret, -2.3583907358, 1e-9);
      EXPECT_NEAR(env.qpos()(0), -0.0092223634, 1e-9);
      EXPECT_NEAR(env.qpos()(1), -0.3542355184, 1e-9);
      EXPECT_NEAR(env.qpos()(2), 0.0570811702, 1e-9);
    }
  }
  EXPECT_NEAR(ret, -7.3592745259, 1e-9);
  EXPECT_NEAR(env.qpos()(0), 0.0127412152, 1e-9);
  EXPECT_NEAR(env.qpos()(1), -0.1413173823, 1e-9);
  EXPECT_NEAR(env.qpos()(2), -0.0562386753, 1e-9);
}

TEST(Mujoco, HopperCheckRollout) {
  Hopper env;
  start_at_reference_pose(env);
  Eigen::VectorXd obs;
  double ret = 0;
  int n = 0;
  for (int t = 0; t < 1000; ++t) {
    const auto r = env.step(check_action(t, 3), obs);
    ret += r.reward;
    n = t + 1;
    if (n == 1) {
      EXPECT_NEAR(r.reward, 1.0166286652, 1e-9);
      const double qp[6] = {0.0001407676, 1.2496198075, 0.0004367704, -0.0001329763, 0.0009969724, 0.0026034385};
      const double qv[6] = {0.0236658878, -0.0936737728, 0.0575635107, -0.0212030814, 0.1160982564, 0.6574251872};
      for (int i = 0; i < 6; ++i) {
        EXPECT_NEAR(env.qpos()(i), qp[i], 1e-9) << i;
        EXPECT_NEAR(env.qvel()(i), qv[i], 1e-9) << i;
      }
    }
    if (n == 10) {
      EXPECT_NEAR(ret, 10.6471940527, 1e-9);
      EXPECT_NEAR(env.qpos()(0), 0.0052535347, 1e-9);
      EXPECT_NEAR(env.qpos()(1), 1.2191930867, 1e-9);
      EXPECT_NEAR(env.qpos()(2), 0.0093113216, 1e-9);
    }
    if (n == 30) {
      EXPECT_NEAR(ret, 27.6089961947, 1e-9);
      EXPECT_NEAR(env.qpos()(0), -0.0188387793, 1e-9);
      EXPECT_NEAR(env.qpos()(1), 1.2780203628, 1e-9);
      EXPECT_NEAR(env.qpos()(2), -0.0478608024, 1e-9);
    }
    if (r.terminated) {
      EXPECT_NEAR(r.reward, -0.8986882484, 1e-9);
      break;
    }
  }
  EXPECT_EQ(n, 37);
  EXPECT_NEAR(env.qpos()(2), -0.2137641125, 1e-9);
  EXPECT_NEAR(ret, 22.1368205804, 1e-9);
}

TEST(Mujoco, Walker2dCheckRollout) {
  Walker2d env;
  start_at_reference_pose(env);
  Eigen::VectorXd obs;
  double ret = 0;
  int n = 0;
  for (int t = 0; t < 1000; ++t) {
    const auto r = env.step(check_action(t, 6), obs);
    ret += r.reward;
    n = t + 1;
    if (n == 1) {
      EXPECT_NEAR(r.reward, 0.8454738617, 1e-9);
      const double qp[9] = {-0.0012200481, 1.2491991930, -0.0120586012, -0.0158386748, 0.0045482614,
                            0.0241161657, -0.0085168829, -0.0123869124, 0.0190121225};
      const double qv[9] = {-0.3228712391, -0.2028910373, -2.9067820848, -3.5163858897, 0.5135269610,
                            6.2542981570, -1.9245059266, -3.1989053023, 4.7135011229};
      for (int i = 0; i < 9; ++i) {
        EXPECT_NEAR(env.qpos()(i), qp[i], 1e-9) << i;
        EXPECT_NEAR(env.qvel()(i), qv[i], 1e-9) << i;
      }
    }
    if (n == 10) {
      EXPECT_NEAR(ret, -1.8476014544, 1e-9);
      EXPECT_NEAR(env.qpos()(0), -0.0946068962, 1e-9);
      EXPECT_NEAR(env.qpos()(1), 1.1183911674, 1e-9);
      EXPECT_NEAR(env.qpos()(2), -0.9883376182, 1e-9);
    }
    if (r.terminated) {
      EXPECT_NEAR(r.reward, 0.0777352953, 1e-9);
      break;
    }
  }
  EXPECT_EQ(n, 11);
  EXPECT_NEAR(env.qpos()(2), -1.1808175493, 1e-9);
  EXPECT_NEAR(ret, -1.7698661591, 1e-9);
}

// ---- determinism and copies --------------------------------------------------------------------

namespace {
template <class Env>
std::vector<double> random_trajectory(Env env, std::uint64_t seed, int steps) {
  Rng reset_rng(seed), act_rng(seed + 1);
  std::vector<double> out;
  Eigen::VectorXd obs, a(env.act_dim());
  env.reset(reset_rng, obs);
  out.insert(out.end(), obs.data(), obs.data() + obs.size());
  for (int t = 0; t < steps; ++t) {
    for (Index i = 0; i < a.size(); ++i) a(i) = act_rng.uniform(-1, 1);
    const auto r = env.step(a, obs);
    out.insert(out.end(), obs.data(), obs.data() + obs.size());
    out.push_back(r.reward);
    out.push_back(r.terminated);
    if (r.terminated || r.truncated) env.reset(reset_rng, obs);
  }
  return out;
}

template <class Env>
void expect_deterministic() {
  Env env;
  const auto a = random_trajectory(env, 7, 300);
  const auto b = random_trajectory(env, 7, 300);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a[i], b[i]) << "entry " << i;  // bitwise
  const auto c = random_trajectory(env, 8, 300);
  EXPECT_NE(a, c);
}
}  // namespace

TEST(Mujoco, SameSeedAndActionsGiveTheSameTrajectory) {
  expect_deterministic<HalfCheetah>();
  expect_deterministic<Hopper>();
  expect_deterministic<Walker2d>();
}

TEST(Mujoco, CopyContinuesBitForBit) {
  Walker2d env;
  Rng rng(3);
  Eigen::VectorXd obs, o1, o2;
  env.reset(rng, obs);
  for (int t = 0; t < 5; ++t) env.step(check_action(t, 6), obs);
  Walker2d copy = env;
  for (int t = 5; t < 9; ++t) {
    const auto r1 = env.step(check_action(t, 6), o1);
    const auto r2 = copy.step(check_action(t, 6), o2);
    EXPECT_EQ(r1.reward, r2.reward);
    EXPECT_TRUE(o1 == o2);
  }
}

TEST(Mujoco, ResetNoiseHasTheSpecsDistribution) {
  // Hopper: U[-0.005, 0.005) around (0, 1.25, 0, ...) on qpos and qvel.
  Hopper h;
  HalfCheetah c;
  Rng rng(11);
  Eigen::VectorXd obs;
  double max_dev = 0, sum_sq = 0;
  const int n = 2000;
  for (int k = 0; k < n; ++k) {
    h.reset(rng, obs);
    max_dev = std::max({max_dev, (h.qpos() - h.init_qpos()).cwiseAbs().maxCoeff(), h.qvel().cwiseAbs().maxCoeff()});
    c.reset(rng, obs);
    EXPECT_LE((c.qpos() - c.init_qpos()).cwiseAbs().maxCoeff(), 0.1);
    sum_sq += c.qvel().squaredNorm();
  }
  EXPECT_LE(max_dev, 0.005);
  EXPECT_GT(max_dev, 0.0049);
  // Cheetah qvel: 0.1 * N(0, 1), so E[qvel_i^2] = 0.01.
  EXPECT_NEAR(sum_sq / (9.0 * n), 0.01, 0.001);
  EXPECT_EQ(h.steps(), 0);
}

// ---- observation and reward, recomputed from qpos/qvel ------------------------------------------

namespace {
template <class Env>
void expect_reward_from_terms(Env& env, double ctrl_w, bool healthy_term, double vclip) {
  Rng rng(5), act(6);
  Eigen::VectorXd obs, a(env.act_dim());
  env.reset(rng, obs);
  for (int t = 0; t < 200; ++t) {
    for (Index i = 0; i < a.size(); ++i) a(i) = act.uniform(-1.2, 1.2);  // some outside [-1, 1]
    const double x_before = env.qpos()(0);
    const auto r = env.step(a, obs);
    const double x_after = env.qpos()(0);
    const double dt = env.simulation().timestep() * env.frame_skip();
    const double ctrl = ctrl_w * a.cwiseMax(-1.0).cwiseMin(1.0).squaredNorm();
    const double expected = (x_after - x_before) / dt + (healthy_term ? 1.0 : 0.0) - ctrl;
    EXPECT_NEAR(r.reward, expected, 1e-12) << "step " << t;
    // Observation: qpos[1..], then qvel (clipped where the task clips).
    const Index np = env.qpos().size() - 1;
    ASSERT_EQ(obs.size(), np + env.qvel().size());
    for (Index i = 0; i < np; ++i) EXPECT_EQ(obs(i), env.qpos()(i + 1));
    for (Index i = 0; i < env.qvel().size(); ++i) {
      const double v = env.qvel()(i);
      EXPECT_EQ(obs(np + i), vclip > 0 ? std::clamp(v, -vclip, vclip) : v);
    }
    if (r.terminated || r.truncated) env.reset(rng, obs);
  }
}
}  // namespace

TEST(Mujoco, RewardEqualsItsTerms) {
  HalfCheetah c;
  expect_reward_from_terms(c, 0.1, false, 0.0);
  Hopper h;
  expect_reward_from_terms(h, 1e-3, true, 10.0);
  Walker2d w;
  expect_reward_from_terms(w, 1e-3, true, 10.0);
}

TEST(Mujoco, ActionsAreClippedToTheBox) {
  Hopper a, b;
  start_at_reference_pose(a);
  start_at_reference_pose(b);
  Eigen::VectorXd o1, o2, big(3), clipped(3);
  big << 5.0, -7.0, 0.3;
  clipped << 1.0, -1.0, 0.3;
  const auto r1 = a.step(big, o1);
  const auto r2 = b.step(clipped, o2);
  EXPECT_EQ(r1.reward, r2.reward);
  EXPECT_TRUE(o1 == o2);
}

TEST(Mujoco, TruncatesAtTheTimeLimit) {
  HalfCheetah env;
  Rng rng(2);
  Eigen::VectorXd obs, a = Eigen::VectorXd::Zero(6);
  env.reset(rng, obs);
  StepResult r{};
  for (int t = 0; t < 1000; ++t) {
    r = env.step(a, obs);
    if (t < 999) {
      ASSERT_FALSE(r.truncated) << t;
    }
  }
  EXPECT_TRUE(r.truncated);
  EXPECT_FALSE(r.terminated);
  EXPECT_THROW(env.step(a, obs), InvalidArgument);
}

TEST(Mujoco, BadCallsThrow) {
  Hopper env;
  Eigen::VectorXd obs, a = Eigen::VectorXd::Zero(3);
  EXPECT_THROW(env.step(a, obs), InvalidArgument);  // no episode
  Rng rng(0);
  env.reset(rng, obs);
  Eigen::VectorXd wrong = Eigen::VectorXd::Zero(4);
  EXPECT_THROW(env.step(wrong, obs), InvalidArgument);
  a(1) = std::nan("");
  EXPECT_THROW(env.step(a, obs), InvalidArgument);
  EXPECT_THROW(env.set_state(Eigen::VectorXd::Zero(5), Eigen::VectorXd::Zero(6)), InvalidArgument);
}

// ---- health thresholds at their boundaries -----------------------------------------------------

namespace {
template <class Env>
bool healthy_at(Env& env, Index i, double v, bool velocity = false) {
  Eigen::VectorXd qp = env.init_qpos(), qv = env.init_qvel();
  (velocity ? qv : qp)(i) = v;
  env.set_state(qp, qv);
  return env.is_healthy();
}
}  // namespace

TEST(Mujoco, HopperHealthBoundaries) {
  Hopper env;
  EXPECT_TRUE(healthy_at(env, 1, up(0.7)));
  EXPECT_FALSE(healthy_at(env, 1, 0.7));
  EXPECT_FALSE(healthy_at(env, 1, down(0.7)));
  EXPECT_TRUE(healthy_at(env, 1, 1e6));  // no upper bound on the height
  EXPECT_TRUE(healthy_at(env, 2, down(0.2)));
  EXPECT_FALSE(healthy_at(env, 2, 0.2));
  EXPECT_TRUE(healthy_at(env, 2, up(-0.2)));
  EXPECT_FALSE(healthy_at(env, 2, -0.2));
  for (Index i : {3, 4, 5}) {  // joint angles: the state range (-100, 100)
    EXPECT_TRUE(healthy_at(env, i, down(100.0))) << i;
    EXPECT_FALSE(healthy_at(env, i, 100.0)) << i;
    EXPECT_TRUE(healthy_at(env, i, up(-100.0))) << i;
    EXPECT_FALSE(healthy_at(env, i, -100.0)) << i;
  }
  for (Index i = 0; i < 6; ++i) {  // unclipped velocities, including x and z
    EXPECT_TRUE(healthy_at(env, i, down(100.0), true)) << i;
    EXPECT_FALSE(healthy_at(env, i, 100.0, true)) << i;
    EXPECT_FALSE(healthy_at(env, i, -100.0, true)) << i;
  }
  EXPECT_TRUE(healthy_at(env, 0, 1e6));  // x is not part of the state test
}

TEST(Mujoco, Walker2dHealthBoundaries) {
  Walker2d env;
  EXPECT_TRUE(healthy_at(env, 1, up(0.8)));
  EXPECT_FALSE(healthy_at(env, 1, 0.8));
  EXPECT_TRUE(healthy_at(env, 1, down(2.0)));
  EXPECT_FALSE(healthy_at(env, 1, 2.0));
  EXPECT_TRUE(healthy_at(env, 2, down(1.0)));
  EXPECT_FALSE(healthy_at(env, 2, 1.0));
  EXPECT_TRUE(healthy_at(env, 2, up(-1.0)));
  EXPECT_FALSE(healthy_at(env, 2, -1.0));
  EXPECT_TRUE(healthy_at(env, 3, 150.0));  // no state range test
  EXPECT_TRUE(healthy_at(env, 0, 200.0, true));
}

TEST(Mujoco, StepTerminatesExactlyWhenUnhealthyAfterIt) {
  Hopper h;
  Walker2d w;
  Rng rng(9), act(10);
  Eigen::VectorXd obs, a3(3), a6(6);
  int terminations = 0;
  for (int ep = 0; ep < 30; ++ep) {
    h.reset(rng, obs);
    for (int t = 0; t < 1000; ++t) {
      for (Index i = 0; i < 3; ++i) a3(i) = act.uniform(-1, 1);
      const auto r = h.step(a3, obs);
      ASSERT_EQ(r.terminated, !h.is_healthy());
      if (r.terminated || r.truncated) {
        terminations += r.terminated;
        break;
      }
    }
    w.reset(rng, obs);
    for (int t = 0; t < 1000; ++t) {
      for (Index i = 0; i < 6; ++i) a6(i) = act.uniform(-1, 1);
      const auto r = w.step(a6, obs);
      ASSERT_EQ(r.terminated, !w.is_healthy());
      if (r.terminated || r.truncated) {
        terminations += r.terminated;
        break;
      }
    }
  }
  EXPECT_GT(terminations, 30);
}

TEST(Mujoco, NoTerminationWhenTerminateWhenUnhealthyIsOff) {
  HopperConfig c;
  c.terminate_when_unhealthy = false;
  Hopper env(c);
  start_at_reference_pose(env);
  Eigen::VectorXd obs;
  bool saw_unhealthy = false;
  for (int t = 0; t < 100; ++t) {
    const double x0 = env.qpos()(0);
    const auto r = env.step(check_action(t, 3), obs);
    EXPECT_FALSE(r.terminated);
    const double healthy = env.is_healthy() ? 1.0 : 0.0;
    saw_unhealthy |= healthy == 0.0;
    EXPECT_NEAR(r.reward, (env.qpos()(0) - x0) / env.dt() + healthy - 1e-3 * check_action(t, 3).squaredNorm(), 1e-12);
  }
  EXPECT_TRUE(saw_unhealthy);
  Matrix<double> o(11, 1), n(11, 1), act(3, 1);
  n.col(0) = obs;
  Vector<double> done(1);
  env.termination()(o, act, n, done);
  EXPECT_EQ(done(0), 0.0);
}

// ---- rollout termination functors --------------------------------------------------------------

namespace {
template <class Env, class S>
void expect_functor_agrees(Env& env, std::uint64_t seed) {
  Rng rng(seed);
  const int n = 4000;
  const Index d = env.obs_dim();
  Matrix<S> o(d, n), next(d, n), act(env.act_dim(), n);
  o.setZero();
  act.setZero();
  std::vector<bool> healthy(n);
  Eigen::VectorXd qp(env.init_qpos().size()), qv(env.init_qvel().size()), obs;
  for (int j = 0; j < n; ++j) {
    for (Index i = 0; i < qp.size(); ++i) qp(i) = rng.uniform(-1.5, 1.5);
    qp(1) = rng.uniform(0.4, 2.4);
    if (rng.uniform() < 0.1) qp(2 + rng.uniform_index(qp.size() - 2)) = rng.uniform(-150.0, 150.0);
    for (Index i = 0; i < qv.size(); ++i) qv(i) = rng.uniform(-9.5, 9.5);  // the clip hides |v| >= 10
    env.set_state(qp, qv);
    healthy[j] = env.is_healthy();
    env.observe(obs);
    next.col(j) = obs.cast<S>();
  }
  Vector<S> done(n);
  env.termination()(o, act, next, done);
  int agree = 0, unhealthy = 0;
  for (int j = 0; j < n; ++j) {
    agree += (done(j) == S(1)) == !healthy[j];
    unhealthy += !healthy[j];
  }
  EXPECT_EQ(agree, n);
  EXPECT_GT(unhealthy, n / 10);
  EXPECT_LT(unhealthy, n - n / 10);
}
}  // namespace

TEST(Mujoco, TerminationFunctorAgreesWithTheEnvironment) {
  Hopper h;
  expect_functor_agrees<Hopper, double>(h, 21);
  Walker2d w;
  expect_functor_agrees<Walker2d, double>(w, 22);
  expect_functor_agrees<Walker2d, float>(w, 23);
  HopperConfig hc;
  hc.exclude_current_positions_from_observation = false;
  Hopper hx(hc);
  expect_functor_agrees<Hopper, double>(hx, 24);
}

TEST(Mujoco, HopperFunctorChecksBothBoundsAndFiniteness) {
  const HopperTermination f = Hopper().termination();
  Matrix<double> o = Matrix<double>::Zero(11, 1), act = Matrix<double>::Zero(3, 1);
  Vector<double> done(1);
  auto check = [&](Index i, double v) {
    Matrix<double> n = Matrix<double>::Zero(11, 1);
    n(0, 0) = 1.25;
    n(i, 0) = v;
    f(o, act, n, done);
    return done(0);
  };
  EXPECT_EQ(check(5, 99.0), 0.0);
  EXPECT_EQ(check(5, 100.0), 1.0);
  EXPECT_EQ(check(5, -100.5), 1.0);  // the MBPO/MOPO bracket bug would miss this
  EXPECT_EQ(check(7, std::nan("")), 1.0);
  EXPECT_EQ(check(7, std::numeric_limits<double>::infinity()), 1.0);
  EXPECT_EQ(check(0, up(0.7)), 0.0);
  EXPECT_EQ(check(0, 0.7), 1.0);
  EXPECT_EQ(check(1, down(0.2)), 0.0);
  EXPECT_EQ(check(1, -0.2), 1.0);
  Matrix<float> of = Matrix<float>::Zero(11, 2), nf = Matrix<float>::Zero(11, 2), af = Matrix<float>::Zero(3, 2);
  nf(0, 0) = 1.2f;
  nf(0, 1) = 0.5f;
  Vector<float> df(2);
  f(of, af, nf, df);
  EXPECT_EQ(df(0), 0.0f);
  EXPECT_EQ(df(1), 1.0f);
}

TEST(Mujoco, Walker2dFunctorBoundaries) {
  const Walker2dTermination f = Walker2d().termination();
  Matrix<double> o = Matrix<double>::Zero(17, 1), act = Matrix<double>::Zero(6, 1);
  Vector<double> done(1);
  auto check = [&](double z, double angle, double other) {
    Matrix<double> n = Matrix<double>::Constant(17, 1, other);
    n(0, 0) = z;
    n(1, 0) = angle;
    f(o, act, n, done);
    return done(0);
  };
  EXPECT_EQ(check(1.2, 0.0, 500.0), 0.0);  // no +-100 test on the other entries
  EXPECT_EQ(check(0.8, 0.0, 0.0), 1.0);
  EXPECT_EQ(check(up(0.8), 0.0, 0.0), 0.0);
  EXPECT_EQ(check(2.0, 0.0, 0.0), 1.0);
  EXPECT_EQ(check(down(2.0), 0.0, 0.0), 0.0);
  EXPECT_EQ(check(1.2, 1.0, 0.0), 1.0);
  EXPECT_EQ(check(1.2, down(1.0), 0.0), 0.0);
  EXPECT_EQ(check(1.2, -1.0, 0.0), 1.0);
}

// ---- loading models ----------------------------------------------------------------------------

TEST(Mujoco, MissingModelFileNamesThePathAndMujocosMessage) {
  const std::string path = "/nonexistent/sdv_no_such_model.xml";
  try {
    Hopper env(path);
    FAIL() << "no error";
  } catch (const IoError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find("MuJoCo"), std::string::npos) << msg;
    // MuJoCo's own message follows "cannot load the MJCF model: ".
    const auto p = msg.find("model: ");
    ASSERT_NE(p, std::string::npos) << msg;
    EXPECT_GT(msg.size(), p + 10) << msg;
    EXPECT_NE(msg.find("FILE_NOT_FOUND"), std::string::npos) << msg;  // MuJoCo 2.2's XML reader
  }
}

TEST(Mujoco, MalformedModelNamesThePathAndMujocosMessage) {
  const sdv::tests::TempDir dir("mujoco");
  const std::string bad_xml = temp_file(dir, "bad.xml", "<mujoco><worldbody><body name=\"a\"></mujoco>\n");
  try {
    HalfCheetah env(bad_xml);
    FAIL() << "no error";
  } catch (const IoError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(bad_xml), std::string::npos) << msg;
    EXPECT_NE(msg.find("XML"), std::string::npos) << msg;  // MuJoCo: "XML parse error ..."
  }
  // Well-formed XML that does not compile: MuJoCo names the bad attribute.
  const std::string bad_model = temp_file(dir, "bad_model.xml",
                                          "<mujoco><worldbody><body><geom type=\"capsule\" size=\"x\"/></body></worldbody></mujoco>\n");
  try {
    Walker2d env(bad_model);
    FAIL() << "no error";
  } catch (const IoError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(bad_model), std::string::npos) << msg;
    EXPECT_NE(msg.find("size"), std::string::npos) << msg;
  }
  // A model of another task: the wrong sizes, named.
  try {
    Hopper env(mujoco::bundled_model_path("walker2d.xml"));
    FAIL() << "no error";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("nq 6"), std::string::npos) << e.what();
  }
}

TEST(Mujoco, ExplicitPathAndEnvironmentVariableOverride) {
  const std::string dir = mujoco::model_directory();
  Hopper by_path(dir + "/hopper.xml");
  EXPECT_EQ(by_path.model_path(), dir + "/hopper.xml");
  ASSERT_EQ(::setenv(mujoco::kModelDirEnvVar, "/nonexistent/sdv_models", 1), 0);
  EXPECT_EQ(mujoco::bundled_model_path("hopper.xml"), "/nonexistent/sdv_models/hopper.xml");
  EXPECT_THROW(Hopper(), IoError);
  ::unsetenv(mujoco::kModelDirEnvVar);
  EXPECT_NO_THROW(Hopper());
}

TEST(Mujoco, BuiltinRegistry) {
  for (const std::string name : {"halfcheetah", "hopper", "walker2d"})
    EXPECT_EQ(with_builtin_environment(name, [](auto env, auto) { return env.name(); }), name);
  EXPECT_NE(builtin_environment_names().find("hopper"), std::string::npos);
}

// ---- the hot path allocates nothing ------------------------------------------------------------

TEST(Mujoco, StepAllocatesNothing) {
  HalfCheetah c;
  Hopper h;
  Walker2d w;
  Rng rng(4);
  Eigen::VectorXd oc, oh, ow, a6 = Eigen::VectorXd::Constant(6, 0.3), a3 = Eigen::VectorXd::Constant(3, -0.2);
  c.reset(rng, oc);
  h.reset(rng, oh);
  w.reset(rng, ow);
  Matrix<double> o = Matrix<double>::Zero(11, 4), n = Matrix<double>::Zero(11, 4), act = Matrix<double>::Zero(3, 4);
  Vector<double> done(4);
  const auto ht = h.termination();
  Eigen::internal::set_is_malloc_allowed(false);
  bool h_on = true, w_on = true;
  for (int t = 0; t < 20; ++t) {
    c.step(a6, oc);
    if (h_on) h_on = !h.step(a3, oh).terminated;
    if (w_on) w_on = !w.step(a6, ow).terminated;
    ht(o, act, n, done);
  }
  Eigen::internal::set_is_malloc_allowed(true);
  SUCCEED();
}
