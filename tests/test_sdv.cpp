#include "bad_input/tiny_pipeline.hpp"
#include <sdv/algo/policy.hpp>
#include "gradcheck.hpp"

#include <sdv/algo/behavior_cloning.hpp>
#include <sdv/io/checkpoint.hpp>
#include <sdv/io/models_file.hpp>

#include <sdv/algo/learned_mdp.hpp>
#include <sdv/algo/guidance_follower.hpp>
#include <sdv/envs/toy.hpp>
#include <sdv/algo/model_errors.hpp>
#include <sdv/algo/reward_shaper.hpp>
#include <sdv/algo/rollout.hpp>
#include <sdv/algo/sdv_config.hpp>
#include <sdv/algo/weighted_mle.hpp>
#include <sdv/value/expectile_value_learner.hpp>

#include "temp_dir.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <optional>
#include <utility>

using namespace sdv;

namespace {
data::TransitionBatch<double> random_batch(Index O, Index A, Index B, Rng& rng) {
  data::TransitionBatch<double> b;
  b.resize(O, A, B);
  for (Index j = 0; j < B; ++j) {
    for (Index i = 0; i < O; ++i) b.obs(i, j) = rng.normal(), b.next_obs(i, j) = rng.normal();
    for (Index i = 0; i < A; ++i) b.act(i, j) = rng.uniform(-1, 1);
    b.reward(j) = rng.normal();
    b.done(j) = j % 3 == 0 ? 1.0 : 0.0;
  }
  return b;
}

value::ExpectileConfig small_value(Index B) {
  value::ExpectileConfig c;
  c.obs_dim = 3;
  c.act_dim = 2;
  c.width = 8;
  c.depth = 2;
  c.batch_size = B;
  return c;
}
}  // namespace

TEST(Expectile, LossAndGradientAsymmetry) {
  // tau = 0.7: positive residuals weigh 0.7, negative ones 0.3.
  EXPECT_DOUBLE_EQ(value::expectile_loss(2.0, 0.7), 0.7 * 4.0);
  EXPECT_DOUBLE_EQ(value::expectile_loss(-2.0, 0.7), 0.3 * 4.0);
  EXPECT_DOUBLE_EQ(value::expectile_loss_grad(2.0, 0.7), 2 * 0.7 * 2.0);
  EXPECT_DOUBLE_EQ(value::expectile_loss_grad(-2.0, 0.7), 2 * 0.3 * -2.0);
  EXPECT_DOUBLE_EQ(value::expectile_loss(1.5, 0.5), 0.5 * 2.25);  // tau = 0.5 is half the MSE
}

class ValueGradient : public ::testing::TestWithParam<bool> {};

TEST_P(ValueGradient, VAndQLossesMatchFiniteDifferences) {
  Rng rng(1);
  auto cfg = small_value(7);
  cfg.v_loss_on_min = GetParam();
  value::ExpectileValueLearner<double> vl(cfg, rng);
  // Make the target differ from Q so the V loss is not trivially symmetric.
  vl.q_target(0).params() *= 1.3;
  const auto b = random_batch(3, 2, 7, rng);
  vl.v_loss_and_gradients(b);
  for (int k = 0; k < 2; ++k) {
    const Vector<double> g = vl.v(k).grads();
    EXPECT_LT(gradcheck::max_gradient_error(vl.v(k).params(), g, [&] { return vl.v_loss_and_gradients(b); }), 1e-6);
  }
  vl.q_loss_and_gradients(b);
  for (int k = 0; k < 2; ++k) {
    const Vector<double> g = vl.q(k).grads();
    EXPECT_LT(gradcheck::max_gradient_error(vl.q(k).params(), g, [&] { return vl.q_loss_and_gradients(b); }), 1e-6);
  }
}
INSTANTIATE_TEST_SUITE_P(PerHeadAndMin, ValueGradient, ::testing::Values(false, true));

TEST(Expectile, AdvantagesMatchHandComputation) {
  Rng rng(2);
  auto cfg = small_value(4);
  value::ExpectileValueLearner<double> vl(cfg, rng);
  const auto b = random_batch(3, 2, 4, rng);
  Vector<double> at, ag;
  vl.advantages(b, at, ag);
  nn::Mlp<double>::Workspace ws;
  for (Index j = 0; j < 4; ++j) {
    const auto head_min = [&](nn::Mlp<double>& a, nn::Mlp<double>& c, const Vector<double>& x) {
      const double first = a.forward(ws, x)(0, 0);  // copy: the workspace is reused below
      const double second = c.forward(ws, x)(0, 0);
      return std::min(first, second);
    };
    const double vn = head_min(vl.v(0), vl.v(1), b.next_obs.col(j));
    const double vs = head_min(vl.v(0), vl.v(1), b.obs.col(j));
    Vector<double> sa(5);
    sa << b.obs.col(j), b.act.col(j);
    const double qh = head_min(vl.q_target(0), vl.q_target(1), sa);
    const double backup = b.reward(j) + 0.99 * (1 - b.done(j)) * vn;
    EXPECT_NEAR(at(j), backup - qh, 1e-12);
    EXPECT_NEAR(ag(j), backup - vs, 1e-12);
  }
  cfg.advantage_ignores_done = true;  // the paper's formula: no (1 - d)
  Rng rng2(2);
  value::ExpectileValueLearner<double> vl2(cfg, rng2);
  vl2.advantages(b, at, ag);
  Vector<double> at1, ag1;
  vl.advantages(b, at1, ag1);
  EXPECT_NE(at(0), at1(0));  // column 0 is terminal
  EXPECT_EQ(at(1), at1(1));
}

TEST(WeightedMle, WeightsAreClippedExponentials) {
  Vector<double> adv(4), w;
  adv << -1.0, 0.0, 0.2, 5.0;
  algo::advantage_weights(adv, 10.0, 100.0, w);
  EXPECT_DOUBLE_EQ(w(0), std::exp(-10.0));
  EXPECT_DOUBLE_EQ(w(1), 1.0);
  EXPECT_DOUBLE_EQ(w(2), std::exp(2.0));
  EXPECT_DOUBLE_EQ(w(3), 100.0);  // exp(50) clipped
  algo::advantage_weights(adv, -2.0, 100.0, w);
  EXPECT_DOUBLE_EQ(w(0), std::exp(2.0));  // negative alpha: pessimistic
  Vector<float> huge(1), wf;
  huge << 1e30f;
  algo::advantage_weights(huge, 10.0, 100.0, wf);
  EXPECT_EQ(wf(0), 100.0f);  // exp overflow to inf is clipped
  algo::advantage_weights(adv, 0.0, 100.0, w);
  EXPECT_TRUE(w.isOnes());
}

TEST(WeightedMle, AlphaZeroEqualsPlainMle) {
  models::GaussianMlpConfig mc;
  mc.in_dim = 3;
  mc.out_dim = 2;
  mc.width = 8;
  mc.depth = 2;
  Rng r1(3), r2(3);
  models::GaussianMlp<double> a(mc), b(mc);
  a.init_pytorch_default(r1);
  b.init_pytorch_default(r2);
  algo::WeightedMleTrainer<double> weighted(a, {.alpha = 0.0, .w_max = 100, .lr = 1e-3});
  nn::Adam<double> plain(b.params().size(), {.lr = 1e-3});
  models::GaussianMlp<double>::Workspace wa, wb;
  Rng data(4);
  for (int it = 0; it < 5; ++it) {
    Matrix<double> x = Matrix<double>::Random(3, 16), y = Matrix<double>::Random(2, 16);
    Vector<double> adv = Vector<double>::Random(16);  // ignored at alpha = 0
    a.prepare(wa, 16);
    wa.net.input = x;
    const double la = weighted.step(wa, y, &adv).loss;
    b.forward(wb, x);
    const double lb = b.loss_and_backward(wb, y, nullptr);
    plain.step(b.params(), b.grads());
    EXPECT_DOUBLE_EQ(la, lb);
  }
  EXPECT_TRUE(a.params() == b.params());
}

// A fixed factor replaces the fitted one (reward_scale_for, the pipeline); the
// programs' two flags combine only as documented.
TEST(RewardScaling, FixedFactorAndFlags) {
  const auto refused = [](const std::function<void()>& f, const std::string& part) {
    try {
      f();
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
      return;
    }
    ADD_FAILURE() << "no InvalidArgument (expected one naming '" << part << "')";
  };
  const auto d = bad_input::tiny_pendulum_data(64);  // 4 episodes of 16 steps, returns -16.43 .. -16.51
  auto cfg = bad_input::tiny_config(0);
  cfg.reward_scaling = algo::RewardScaling::Iql;
  const double iql = algo::reward_scale_for(cfg, d).scale;
  const auto ret = data::episode_returns(d);
  EXPECT_DOUBLE_EQ(iql, 1000.0 / (*std::max_element(ret.begin(), ret.end()) - *std::min_element(ret.begin(), ret.end())));
  cfg.reward_scaling = algo::RewardScaling::Fixed;
  cfg.reward_scale = 0.25;
  EXPECT_DOUBLE_EQ(algo::reward_scale_for(cfg, d).scale, 0.25);
  EXPECT_DOUBLE_EQ(algo::reward_scale_for(cfg, d).shift, 0.0);
  bad_input::TinyPipeline run(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
  EXPECT_DOUBLE_EQ(run.reward_scale().scale, 0.25);
  cfg.reward_scale = 0.0;
  refused([&] { cfg.validate(); }, "fixed reward scale");

  algo::SdvConfig c = algo::make_config(3, 1, "hopper-medium");
  EXPECT_EQ(c.reward_scaling, algo::RewardScaling::Iql);
  const std::optional<std::string> fixed = "fixed", iqls = "iql", bogus = "bogus", none;
  const std::optional<double> f = 0.3441, zero = 0.0, no_scale;
  algo::set_reward_scaling(c, none, f, "prog");  // a factor alone: fixed
  EXPECT_EQ(c.reward_scaling, algo::RewardScaling::Fixed);
  EXPECT_DOUBLE_EQ(c.reward_scale, 0.3441);
  EXPECT_STREQ(algo::to_string(c.reward_scaling), "fixed");
  algo::set_reward_scaling(c, iqls, no_scale, "prog");
  EXPECT_EQ(c.reward_scaling, algo::RewardScaling::Iql);
  algo::set_reward_scaling(c, fixed, f, "prog");
  EXPECT_EQ(c.reward_scaling, algo::RewardScaling::Fixed);
  refused([&] { algo::set_reward_scaling(c, iqls, f, "prog"); }, "--reward-scaling fixed");
  refused([&] { algo::set_reward_scaling(c, fixed, no_scale, "prog"); }, "--reward-scale VALUE");
  refused([&] { algo::set_reward_scaling(c, none, zero, "prog"); }, "positive finite");
  refused([&] { algo::set_reward_scaling(c, bogus, no_scale, "prog"); }, "none, iql, maxabs or fixed");
}

TEST(RewardShaper, MatchesHandComputation) {
  algo::ShapingConfig c;
  c.lambda = 2.0;
  c.r_min = -1.0;
  c.r_max = 1.0;
  Vector<double> s(2), g(2);
  s << 1.0, 2.0;
  g << 4.0, 6.0;  // distance 5 (L2), 7 (L1)
  double r = 3.0;  // clipped to 1
  EXPECT_DOUBLE_EQ(algo::shape_reward<double>(c, s, g, r), 10.0);
  EXPECT_DOUBLE_EQ(r, 1.0 - 10.0);
  c.norm = algo::PenaltyNorm::L1;
  r = -5.0;  // clipped to -1
  EXPECT_DOUBLE_EQ(algo::shape_reward<double>(c, s, g, r), 14.0);
  EXPECT_DOUBLE_EQ(r, -1.0 - 14.0);
  c.lambda = -1;
  EXPECT_THROW(c.validate("t"), InvalidArgument);
}

TEST(Variants, SetExactlyTheSpecParameters) {
  const auto base = algo::make_config(17, 6, "hopper-medium");
  EXPECT_EQ(base.real_fraction, 0.1);
  EXPECT_EQ(base.shaping.lambda, 5.0);
  EXPECT_EQ(base.rollout.horizon, 1);
  EXPECT_EQ(base.alpha, 10.0);
  for (auto v : {algo::Variant::Sdv, algo::Variant::SdvB, algo::Variant::SdvP, algo::Variant::SdvN}) {
    auto c = base;
    c.apply_variant(v);
    const bool no_alpha = v == algo::Variant::SdvB || v == algo::Variant::SdvN;
    const bool no_lambda = v == algo::Variant::SdvP || v == algo::Variant::SdvN;
    EXPECT_EQ(c.alpha, no_alpha ? 0.0 : 10.0) << algo::to_string(v);
    EXPECT_EQ(c.shaping.lambda, no_lambda ? 0.0 : 5.0) << algo::to_string(v);
    // Nothing else changes.
    EXPECT_EQ(c.real_fraction, base.real_fraction);
    EXPECT_EQ(c.rollout.horizon, base.rollout.horizon);
    EXPECT_EQ(c.model_steps, base.model_steps);
  }
  EXPECT_THROW(algo::make_config(17, 6, "hopper-expert-v9"), InvalidArgument);
  EXPECT_THROW(algo::variant_from_string("sdv-x"), InvalidArgument);
  auto bad = base;
  bad.real_fraction = 1.5;
  EXPECT_THROW(bad.validate(), InvalidArgument);
  bad = base;
  bad.rollout.horizon = 0;
  EXPECT_THROW(bad.validate(), InvalidArgument);
}

namespace {
// Terminates every state whose first coordinate (raw units) exceeds 0.
struct FirstCoordinatePositive {
  template <class S>
  void operator()(const Matrix<S>&, const Matrix<S>&, const Matrix<S>& next, Vector<S>& done) const {
    for (Index j = 0; j < next.cols(); ++j) done(j) = next(0, j) > S(0) ? S(1) : S(0);
  }
};
}  // namespace

TEST(Rollout, StopsTerminatedBranchesAndNeverExceedsK) {
  Rng rng(5);
  algo::ModelsConfig mc;
  mc.obs_dim = 2;
  mc.act_dim = 1;
  mc.transition_width = mc.guidance_width = 8;
  algo::SdvModels<float> m(mc, data::Normalizer<float>(2), rng);
  m.transition.init_pytorch_default(rng);
  // Next-state noise std 1: about half the branches terminate at each step.
  m.transition.raw_log_std().setZero();
  algo::ShapingConfig sc;
  sc.lambda = 1.0;
  algo::LearnedMdp<float, FirstCoordinatePositive> mdp(m, sc, {});
  const int k = 4;
  algo::Rollout<float, FirstCoordinatePositive> ro({.num_starts = 1000, .horizon = k, .chunk = 300}, mdp);
  rl::TanhGaussianActor<float> actor(2, 1, 8, 1);
  actor.net().init_pytorch_default(rng);
  data::ReplayBuffer<float> starts(2, 1, 10), model(2, 1, 100000);
  for (int i = 0; i < 10; ++i) starts.add(Vector<float>::Constant(2, -1.0f), Vector<float>::Zero(1), 0.0, Vector<float>::Zero(2), 0.0);
  const auto st = ro.run(actor, starts, model, rng);
  EXPECT_LE(st.transitions, 1000 * k);
  EXPECT_GT(st.terminated, 0);
  EXPECT_LT(st.transitions, 1000 * k);
  EXPECT_EQ(model.size(), st.transitions);
  // A branch that terminated contributes no later transition: every branch contributes its
  // steps up to and including its terminal step, so #transitions = sum over branches of their
  // lengths, and the number of terminal transitions equals st.terminated.
  Index terminal = 0;
  for (Index i = 0; i < model.size(); ++i) {
    terminal += model.done(i) > 0.5f;
    EXPECT_EQ(model.done(i) > 0.5f, model.next_obs(i)(0) > 0.0f);
  }
  EXPECT_EQ(terminal, st.terminated);
  // Survivors after k steps: 1000 - terminated; lengths sum to transitions.
  EXPECT_GE(st.transitions, 1000 + (1000 - st.terminated));
}

TEST(LearnedMdp, ShapedRewardUsesGuidanceMeanAndClip) {
  Rng rng(6);
  algo::ModelsConfig mc;
  mc.obs_dim = 2;
  mc.act_dim = 1;
  mc.transition_width = mc.guidance_width = 4;
  algo::SdvModels<double> m(mc, data::Normalizer<double>(2), rng);
  // Deterministic constant models: T predicts s' = (1, 1), r = 5 with tiny noise; g predicts (1, 4).
  m.transition.params().setZero();
  m.transition.net().bias(m.transition.net().num_layers() - 1) << 1.0, 1.0, 5.0;
  m.transition.raw_log_std().setConstant(-5.0);
  m.guidance.params().setZero();
  m.guidance.net().bias(m.guidance.net().num_layers() - 1) << 1.0, 4.0;
  m.guidance.raw_log_std().setConstant(-5.0);
  algo::ShapingConfig sc;
  sc.lambda = 0.5;
  sc.use_mean_next_state = true;
  sc.r_min = -2;
  sc.r_max = 2;
  algo::LearnedMdp<double, envs::NeverTerminates> mdp(m, sc, {});
  algo::LearnedMdp<double, envs::NeverTerminates>::Workspace ws;
  Matrix<double> obs = Matrix<double>::Zero(2, 3), act = Matrix<double>::Zero(1, 3), next(2, 3);
  Vector<double> r(3), done(3);
  mdp.step(ws, obs, act, rng, next, r, done);
  for (Index j = 0; j < 3; ++j) {
    EXPECT_NEAR(r(j), 2.0 - 0.5 * 3.0, 1e-12);  // clip(5) = 2, distance |(1,1) - (1,4)| = 3
    EXPECT_NEAR(next(0, j), 1.0, 0.05);
    EXPECT_EQ(done(j), 0.0);
  }
}

TEST(Expectile, AdvantagesAfterUpdateReuseCurrentNextValues) {
  // Reusing V(s') from the Q step must give exactly what recomputing it gives.
  // In both orders (with values_before_update, V(s') of the Q step predates the V step, and
  // after_update must not reuse it).
  for (bool before : {false, true}) {
    Rng rng(9);
    auto cfg = small_value(6);
    cfg.values_before_update = before;
    value::ExpectileValueLearner<double> vl(cfg, rng);
    const auto b = random_batch(3, 2, 6, rng);
    vl.update(b);
    Vector<double> at1, ag1, at2, ag2;
    vl.advantages(b, at1, ag1, /*after_update=*/true);
    vl.advantages(b, at2, ag2);
    EXPECT_TRUE(at1 == at2);
    EXPECT_TRUE(ag1 == ag2);
  }
}

TEST(Expectile, ValuesBeforeUpdateGiveTheAdvantagesAndQTargetOfTheStartingNetworks) {
  // The authors' order: one forward pass before the step gives the advantages and Q's target.
  // The other order takes both from the updated V: its Q loss differs from the starting one.
  for (bool before : {true, false}) {
    Rng rng(12);
    auto cfg = small_value(6);
    cfg.values_before_update = before;
    value::ExpectileValueLearner<double> vl(cfg, rng);
    const auto b = random_batch(3, 2, 6, rng);
    value::ExpectileValueLearner<double> probe = vl;
    Vector<double> at0, ag0, at, ag;
    probe.advantages(b, at0, ag0);
    const double q_loss0 = probe.q_loss_and_gradients(b);
    const auto out = vl.update(b, &at, &ag);
    if (before) {
      EXPECT_TRUE(at == at0);
      EXPECT_TRUE(ag == ag0);
      EXPECT_EQ(out.q_loss, q_loss0);
    } else {
      EXPECT_GT((at - at0).cwiseAbs().maxCoeff(), 0.0);
      EXPECT_NE(out.q_loss, q_loss0);
      Vector<double> at1, ag1;
      vl.advantages(b, at1, ag1);  // the networks after the step
      EXPECT_TRUE(at == at1);
      EXPECT_TRUE(ag == ag1);
    }
  }
}

#include <sdv/algo/model_trainer.hpp>
#if defined(_OPENMP)
#include <omp.h>
TEST(ModelTrainer, TwoThreadsComputeTheSameStep) {
  // Twin heads and the two models run as parallel tasks: same maths, to rounding.
  Vector<double> t[2], g[2], v[2];
  const int keep = omp_get_max_threads();
  for (int th = 0; th < 2; ++th) {
    omp_set_num_threads(th + 1);
    auto cfg = algo::make_config(3, 2, "hopper-medium");
    cfg.batch_size = cfg.value.batch_size = 256;
    cfg.value.width = cfg.models.transition_width = cfg.models.guidance_width = 16;
    Rng rng(31);
    algo::SdvModels<double> models(cfg.models, data::Normalizer<double>(3), rng);
    algo::ModelTrainer<double> trainer(cfg, models, rng);
    Rng data(32);
    const auto b = random_batch(3, 2, 256, data);
    for (int i = 0; i < 3; ++i) trainer.step(b);
    t[th] = models.transition.params();
    g[th] = models.guidance.params();
    v[th] = trainer.values()->v(1).params();
  }
  omp_set_num_threads(keep);
  EXPECT_LT((t[0] - t[1]).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((g[0] - g[1]).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((v[0] - v[1]).cwiseAbs().maxCoeff(), 1e-9);
}
#endif

// --- behaviour cloning ----------------------------------------------------------------------

TEST(BehaviorCloning, GradientMatchesFiniteDifferences) {
  Rng rng(41);
  rl::TanhGaussianActor<double> actor(3, 2, 8, 2);
  actor.net().init_pytorch_default(rng);
  const Index B = 5;
  algo::BehaviorCloning<double> bc(actor, 1e-3, B);
  Matrix<double> obs(3, B), act(2, B);
  for (Index j = 0; j < B; ++j) {
    for (Index i = 0; i < 3; ++i) obs(i, j) = rng.normal();
    for (Index i = 0; i < 2; ++i) act(i, j) = rng.uniform(-1, 1);
  }
  act(0, 0) = 1.0;  // D4RL actions sit on the bounds: the MSE must stay finite there
  const double loss = bc.loss_and_gradients(obs, act);
  // Hand computation of the loss: mean over samples of the summed squared action error.
  nn::Mlp<double>::Workspace ws;
  const Matrix<double> mu = actor.net().forward(ws, obs).topRows(2);
  EXPECT_NEAR(loss, (mu.array().tanh().matrix() - act).squaredNorm() / B, 1e-12);
  const Vector<double> analytic = actor.net().grads();
  EXPECT_LT(gradcheck::max_gradient_error(actor.net().params(), analytic,
                                          [&] { return bc.loss_and_gradients(obs, act); }),
            1e-6);
}

TEST(BehaviorCloning, FitsASmoothPolicy) {
  // Actions tanh(M s) of a fixed linear map: BC must drive the MSE from ~0.5 to near 0.
  Rng rng(42);
  rl::TanhGaussianActor<float> actor(3, 2, 64, 2);
  actor.net().init_pytorch_default(rng);
  const Index B = 64;
  algo::BehaviorCloning<float> bc(actor, 1e-3, B);
  Matrix<float> M(2, 3);
  M << 1.0f, -0.5f, 0.3f, 0.2f, 0.8f, -1.0f;
  Matrix<float> obs(3, B), act(2, B);
  double first = 0, last = 0;
  for (int step = 0; step < 3000; ++step) {
    for (Index j = 0; j < B; ++j)
      for (Index i = 0; i < 3; ++i) obs(i, j) = static_cast<float>(rng.normal());
    act = (M * obs).array().tanh().matrix();
    const double l = bc.step(obs, act);
    if (step == 0) first = l;
    last = l;
  }
  EXPECT_GT(first, 0.1);
  EXPECT_LT(last, 0.005);
}

namespace {
/// A run of `cfg` on `d` stopped at its first epoch's end (its checkpoint written to `path`), then
/// continued to the end in `resumed` (a fresh pipeline of the same settings) from that checkpoint.
void resume_after_first_epoch(const algo::SdvConfig& cfg, const data::Dataset& d, const std::string& path,
                              bad_input::TinyPipeline& resumed) {
  {
    bad_input::TinyPipeline first(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
    first.set_checkpointing(1000000, [&] { io::save_checkpoint(path, first); },
                            [&] { return first.epochs_done() >= 1; });
    first.train_models();
    first.train_policy();
    ASSERT_TRUE(first.stopped());
    ASSERT_EQ(first.epochs_done(), 1);
  }
  io::load_checkpoint(path, resumed);
  resumed.train_policy();
}
}  // namespace

TEST(BehaviorCloning, PipelineVariantTrainsTheActorOnlyAndResumesBitwise) {
  const auto d = bad_input::tiny_pendulum_data(64);
  auto cfg = bad_input::tiny_config(3);
  cfg.apply_variant(algo::Variant::Bc);
  EXPECT_EQ(cfg.model_steps, 0);
  cfg.epochs = 3;
  cfg.steps_per_epoch = 20;
  bad_input::TinyPipeline full(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
  const Vector<float> initial = full.sac().actor().net().params();
  const Vector<float> critic = full.sac().critic(0).params();
  full.train_models();
  full.train_policy();
  EXPECT_EQ(full.model_steps_done(), 0);
  EXPECT_EQ(full.report().eval_scores.size(), 3u);
  EXPECT_GT((full.sac().actor().net().params() - initial).norm(), 0.0f);
  EXPECT_EQ(full.sac().critic(0).params(), critic);  // no SAC update happened

  // Stopped after the first epoch, then resumed from its checkpoint: the same actor, bit for bit.
  const sdv::tests::TempDir dir("sdv");
  bad_input::TinyPipeline resumed(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
  resume_after_first_epoch(cfg, d, dir.file("bc_resume.bin"), resumed);
  EXPECT_EQ(resumed.sac().actor().net().params(), full.sac().actor().net().params());
  EXPECT_EQ(resumed.report().eval_scores, full.report().eval_scores);
}

namespace {
/// The message of the E that f throws, or `none` if it throws none.
template <class E, class F>
std::string error_message(F&& f, const std::string& none) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  return none;
}
}  // namespace

TEST(Td3Bc, PipelineVariantTrainsActorAndCriticsOnTheDataAloneAndResumesBitwise) {
  const auto d = bad_input::tiny_pendulum_data(64);
  auto cfg = bad_input::tiny_config(5);
  ASSERT_NE(cfg.reward_scaling, algo::RewardScaling::None);  // the preset scales; TD3+BC does not
  cfg.apply_variant(algo::Variant::Td3Bc);
  EXPECT_EQ(cfg.model_steps, 0);
  EXPECT_EQ(cfg.reward_scaling, algo::RewardScaling::None);
  EXPECT_FALSE(algo::uses_models(cfg.variant));
  EXPECT_EQ(algo::variant_from_string("td3bc"), algo::Variant::Td3Bc);
  EXPECT_EQ(std::string(algo::to_string(algo::Variant::Td3Bc)), "td3bc");
  cfg.epochs = 3;
  cfg.steps_per_epoch = 5;  // odd: a checkpoint falls between an update with and one without the actor step
  bad_input::TinyPipeline full(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
  const Vector<float> actor = full.sac().actor().net().params(), critic = full.sac().critic(0).params();
  const double sac_alpha = full.sac().alpha();
  std::vector<double> critic_losses;
  full.train_models();
  full.train_policy([&](const algo::PolicyLogRow& r) {
    critic_losses.push_back(r.sac.critic_loss);
    EXPECT_TRUE(std::isnan(r.sac.alpha));  // no temperature: not logged as one
    EXPECT_EQ(r.rollout.transitions, 0);   // no rollouts
  });
  EXPECT_EQ(full.model_steps_done(), 0);
  EXPECT_EQ(full.report().eval_scores.size(), 3u);
  EXPECT_TRUE(full.report().epoch_q_mean.empty());  // the per-epoch series are the model-based runs'
  EXPECT_GT((full.sac().actor().net().params() - actor).norm(), 0.0f);
  EXPECT_GT((full.sac().critic(0).params() - critic).norm(), 0.0f);
  EXPECT_EQ(full.sac().alpha(), sac_alpha);  // SAC's own update never ran
  ASSERT_EQ(critic_losses.size(), 3u);
  for (double l : critic_losses) EXPECT_TRUE(std::isfinite(l) && l > 0);
  // The data's own rewards: no scale applied.
  EXPECT_EQ(full.reward_scale().scale, 1.0);

  const sdv::tests::TempDir dir("sdv");
  bad_input::TinyPipeline resumed(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
  resume_after_first_epoch(cfg, d, dir.file("td3bc_resume.bin"), resumed);
  EXPECT_EQ(resumed.sac().actor().net().params(), full.sac().actor().net().params());
  EXPECT_EQ(resumed.sac().critic(1).params(), full.sac().critic(1).params());
  EXPECT_EQ(resumed.sac().target_critic(0).params(), full.sac().target_critic(0).params());
  EXPECT_EQ(resumed.report().eval_scores, full.report().eval_scores);

  // No models to take, and none to write.
  algo::SdvModels<float> models = full.models();
  bad_input::TinyPipeline fresh(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
  const std::string msg = error_message<InvalidArgument>([&] { fresh.use_models(models); }, "accepted");
  EXPECT_NE(msg.find("td3bc uses no models"), std::string::npos) << msg;
}


TEST(Pipeline, PretrainedModelsGiveTheSamePhaseTwoAsFittingThem) {
  const auto d = bad_input::tiny_pendulum_data(64);
  auto cfg = bad_input::tiny_config(4);
  cfg.model_steps = 6;
  bad_input::TinyPipeline fitted(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
  fitted.train_models();
  const algo::SdvModels<float> models = fitted.models();
  fitted.train_policy();

  // Phase 2 draws from its own RNG streams: starting from the same models gives the same policy.
  bad_input::TinyPipeline reused(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
  reused.use_models(models);
  EXPECT_TRUE(reused.phase1_done());
  reused.train_models();  // nothing left to do
  reused.train_policy();
  EXPECT_EQ(reused.sac().actor().net().params(), fitted.sac().actor().net().params());
  EXPECT_EQ(reused.report().eval_scores, fitted.report().eval_scores);
  EXPECT_THROW(reused.use_models(models), InvalidArgument);  // not after training

  // Models of other data or another architecture are refused, naming what differs.
  auto other = bad_input::tiny_pendulum_data(64);
  other.observations.row(2).array() += 1.0;
  bad_input::TinyPipeline elsewhere(cfg, other, envs::Pendulum(), envs::Pendulum::termination());
  const std::string other_data = error_message<InvalidArgument>([&] { elsewhere.use_models(models); }, "accepted");
  EXPECT_NE(other_data.find("normaliser differs"), std::string::npos) << other_data;
  auto wide = cfg;
  wide.models.transition_width = 16;
  bad_input::TinyPipeline wider(wide, d, envs::Pendulum(), envs::Pendulum::termination());
  const std::string other_width = error_message<InvalidArgument>([&] { wider.use_models(models); }, "accepted");
  EXPECT_NE(other_width.find("transition model architecture differs"), std::string::npos) << other_width;
  auto bc = cfg;
  bc.apply_variant(algo::Variant::Bc);
  bad_input::TinyPipeline cloning(bc, d, envs::Pendulum(), envs::Pendulum::termination());
  EXPECT_THROW(cloning.use_models(models), InvalidArgument);
}

TEST(Pipeline, ModelsAndFitFilesRecordTheRewardScaleTheirTransitionModelLearnt) {
  const auto d = bad_input::tiny_pendulum_data(64);
  auto cfg = bad_input::tiny_config(4);
  cfg.model_steps = 6;
  bad_input::TinyPipeline fitted(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
  fitted.train_models();
  const data::RewardScale scale = fitted.reward_scale();
  ASSERT_NE(scale.scale, 0.25);

  const sdv::tests::TempDir dir("sdv");
  const std::string models_path = dir.file("models.bin"), fit_path = dir.file("fit.bin"), old_path = dir.file("old.bin");
  io::save_models_file(models_path, fitted.models(), scale);
  io::save_fit(fit_path, fitted);
  nn::save_parameters(old_path, fitted.models(), io::kModelsKind);  // as models.bin was written before
  auto quarter = cfg;  // the same run at a fixed reward factor of 0.25
  quarter.reward_scaling = algo::RewardScaling::Fixed;
  quarter.reward_scale = 0.25;
  auto fresh = [&] {
    Rng unused(0);
    return algo::SdvModels<float>(fitted.models().cfg, data::Normalizer<float>(d.obs_dim()), unused);
  };
  for (const std::string& path : {models_path, fit_path, old_path}) {
    algo::SdvModels<float> m = fresh();
    const io::ModelsFileInfo info = io::load_models_file(path, m);
    EXPECT_EQ(m.transition.net().params(), fitted.models().transition.net().params()) << path;
    EXPECT_EQ(m.state_norm.mean(), fitted.models().state_norm.mean()) << path;
    EXPECT_EQ(info.fit.has_value(), path == fit_path);
    if (path == old_path) EXPECT_FALSE(info.reward_scale.has_value());
    else EXPECT_EQ(info.reward_scale, scale) << path;

    // A run of the same scaling takes them; one of another scale refuses files that record theirs.
    bad_input::TinyPipeline same(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
    EXPECT_NO_THROW(same.use_models(m, info.reward_scale)) << path;
    bad_input::TinyPipeline other(quarter, d, envs::Pendulum(), envs::Pendulum::termination());
    const std::string msg = error_message<InvalidArgument>([&] { other.use_models(m, info.reward_scale); }, "accepted");
    if (path == old_path) {
      EXPECT_EQ(msg, "accepted");  // nothing recorded, nothing to check
    } else {
      EXPECT_NE(msg.find("another scale"), std::string::npos) << msg;
      EXPECT_NE(msg.find("expected reward scale 0.25"), std::string::npos) << msg;
      EXPECT_FALSE(other.phase1_done());
    }
  }
  // Resuming from a fit checks the scale as well: the fingerprint covers only the data and seed.
  bad_input::TinyPipeline resumed(quarter, d, envs::Pendulum(), envs::Pendulum::termination());
  const std::string msg = error_message<IoError>([&] { io::load_fit(fit_path, resumed); }, "accepted");
  EXPECT_NE(msg.find("another scale"), std::string::npos) << msg;
  EXPECT_NE(msg.find(fit_path), std::string::npos) << msg;
  EXPECT_EQ(resumed.model_steps_done(), 0);

  // Bytes after the models other than the tag are refused, naming the file; the models stay as they were.
  struct Trailing {
    const algo::SdvModels<float>& m;
    void write(BinaryWriter& w) const {
      m.write(w);
      w.put<double>(1.0);
    }
  };
  nn::save_parameters(old_path, Trailing{fitted.models()}, io::kModelsKind);
  algo::SdvModels<float> untouched = fresh();
  const std::string bad = error_message<IoError>([&] { io::load_models_file(old_path, untouched); }, "accepted");
  EXPECT_NE(bad.find("unexpected data after the models"), std::string::npos) << bad;
  EXPECT_NE(bad.find(old_path), std::string::npos) << bad;
  EXPECT_EQ(untouched.state_norm.mean(), fresh().state_norm.mean());
}

TEST(Policy, PolicyFileActsOnRawObservationsThroughTheTrainingNormaliser) {
  const auto d = bad_input::tiny_pendulum_data(64);
  auto cfg = bad_input::tiny_config(5);
  cfg.model_steps = 4;
  cfg.epochs = 1;
  ASSERT_TRUE(cfg.normalize_states && cfg.sac_normalized_states);
  bad_input::TinyPipeline run(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
  run.train_models();
  run.train_policy();
  ASSERT_NE(run.policy_normalizer(), nullptr);

  const sdv::tests::TempDir dir("sdv");
  const std::string path = dir.file("policy.bin");
  algo::save_policy(path, algo::Policy(run.sac().actor(), run.policy_normalizer()));
  const algo::Policy loaded = algo::load_policy(path);
  EXPECT_EQ(loaded.states.mean(), run.policy_normalizer()->mean());
  EXPECT_EQ(loaded.states.stddev(), run.policy_normalizer()->stddev());

  // Raw observations in: the actions are the actor's on the normalised states, bit for bit.
  const Matrix<float> raw = d.observations.leftCols(9).cast<float>();
  Matrix<float> normalised = raw;
  run.policy_normalizer()->normalize(normalised);
  rl::TanhGaussianActor<float>::Workspace a, b;
  loaded.act(a, raw, nullptr);
  run.sac().actor().forward(b, normalised, nullptr);
  EXPECT_EQ(a.action, b.action);
  // ... and not the actor's on the raw states: the normaliser is not the identity here.
  rl::TanhGaussianActor<float>::Workspace c;
  run.sac().actor().forward(c, raw, nullptr);
  EXPECT_GT((a.action - c.action).cwiseAbs().maxCoeff(), 1e-4);

  // A bare actor file (sdv_online_sac, older policy.bin) loads with an identity normaliser.
  nn::save_parameters(path, run.sac().actor(), "tanh_gaussian_actor");
  const algo::Policy bare = algo::load_policy(path);
  rl::TanhGaussianActor<float>::Workspace e;
  bare.act(e, raw, nullptr);
  EXPECT_EQ(e.action, c.action);
  // Other kinds are refused naming the file and the kinds it takes.
  nn::save_parameters(path, run.models(), "sdv_models");
  const std::string m = error_message<IoError>([&] { algo::load_policy(path); }, "accepted models.bin");
  EXPECT_NE(m.find("sdv_policy"), std::string::npos) << m;
  EXPECT_NE(m.find(path), std::string::npos) << m;
}

// --- divergence: detected where it arises, never checkpointed ----------------------------------

namespace {
template <class F>
std::string divergence_message(F&& f) {
  return error_message<DivergenceError>(std::forward<F>(f), "no DivergenceError");
}
}  // namespace

TEST(Divergence, NonFiniteRewardStopsModelTrainingNamingTheStep) {
  auto cfg = bad_input::tiny_config(0);
  Rng rng(5);
  algo::SdvModels<float> models(cfg.models, data::Normalizer<float>(3), rng);
  cfg.value.batch_size = cfg.batch_size;
  algo::ModelTrainer<float> trainer(cfg, models, rng);
  data::TransitionBatch<float> b;
  b.resize(3, 1, cfg.batch_size);
  b.obs.setRandom();
  b.next_obs.setRandom();
  b.act.setZero();
  b.reward.setZero();
  b.done.setZero();
  trainer.step(b, 1);
  b.reward(3) = std::numeric_limits<float>::infinity();
  const std::string msg = divergence_message([&] { trainer.step(b, 2); });
  EXPECT_NE(msg.find("phase 1, step 2"), std::string::npos) << msg;
  EXPECT_NE(msg.find("non-finite loss"), std::string::npos) << msg;
}

TEST(Divergence, NonFiniteModelPredictionStopsTheRolloutNamingTheModel) {
  const auto cfg = bad_input::tiny_config(0);
  Rng rng(6);
  algo::SdvModels<float> models(cfg.models, data::Normalizer<float>(3), rng);
  algo::LearnedMdp<float, envs::NeverTerminates> mdp(models, cfg.shaping, {});
  typename algo::LearnedMdp<float, envs::NeverTerminates>::Workspace ws;
  Matrix<float> obs = Matrix<float>::Random(3, 4), act = Matrix<float>::Zero(1, 4), next;
  Vector<float> reward(4), done(4);
  next.resize(3, 4);
  mdp.step(ws, obs, act, rng, next, reward, done);  // finite: fine
  models.transition.params()(0) = std::numeric_limits<float>::quiet_NaN();
  const std::string msg = divergence_message([&] { mdp.step(ws, obs, act, rng, next, reward, done); });
  EXPECT_NE(msg.find("transition model"), std::string::npos) << msg;
}

TEST(Divergence, NoCheckpointHoldsNaNAndTheLastGoodOneSurvives) {
  const auto d = bad_input::tiny_pendulum_data(64);
  const auto cfg = bad_input::tiny_config(1);
  bad_input::TinyPipeline run(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
  run.train_models();
  const sdv::tests::TempDir dir("sdv");
  const std::string path = dir.file("divergence.bin");
  io::save_checkpoint(path, run);
  const auto good_size = std::filesystem::file_size(path);
  // Each network the checkpoint holds, poisoned in turn: the save refuses, naming it, and the
  // good file is left as it was.
  struct Case {
    const char* name;
    Vector<float>* params;
  };
  const std::vector<Case> cases = {{"transition model", &run.models().transition.params()},
                                   {"guidance model", &run.models().guidance.params()},
                                   {"SAC actor", &run.sac().actor().net().params()},
                                   {"SAC critic 2", &run.sac().critic(1).params()},
                                   {"SAC target critic 1", &run.sac().target_critic(0).params()},
                                   {"value function V1", &run.model_trainer().values()->v(0).params()},
                                   {"target Q function 2", &run.model_trainer().values()->q_target(1).params()}};
  for (const auto& c : cases) {
    const float keep = (*c.params)(1);
    (*c.params)(1) = std::numeric_limits<float>::quiet_NaN();
    const std::string msg = divergence_message([&] { io::save_checkpoint(path, run); });
    EXPECT_NE(msg.find(c.name), std::string::npos) << msg;
    EXPECT_NE(msg.find("no checkpoint written"), std::string::npos) << msg;
    (*c.params)(1) = keep;
  }
  EXPECT_EQ(std::filesystem::file_size(path), good_size);
  bad_input::TinyPipeline back(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
  EXPECT_NO_THROW(io::load_checkpoint(path, back));
}

TEST(Divergence, NonFiniteSacLossStopsPolicyTrainingNamingEpochAndStep) {
  const auto d = bad_input::tiny_pendulum_data(64);
  auto cfg = bad_input::tiny_config(2);
  bad_input::TinyPipeline run(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
  run.train_models();
  run.sac().critic(0).params()(0) = std::numeric_limits<float>::infinity();
  const std::string msg = divergence_message([&] { run.train_policy(); });
  EXPECT_NE(msg.find("non-finite SAC loss"), std::string::npos) << msg;
  EXPECT_NE(msg.find("epoch 1, step 1"), std::string::npos) << msg;
}

// --- divergence that stays finite: Q above its honest bound, a temperature that only grows ------

TEST(DivergenceGuard, BoundAndLimitAreTheStatedFormulas) {
  // r in [-2, 1], gamma 0.9, A = 3: Q_max = (1 + alpha 3 ln 2) / 0.1; limit with m = 2 adds
  // (max(|r|) + alpha 3 ln 2) / 0.1 = (2 + alpha 3 ln 2) / 0.1.
  const algo::DivergenceGuard g({.q_margin = 2.0}, -2.0, 1.0, 0.9, 3);
  const double h = 3 * std::log(2.0);
  EXPECT_NEAR(g.q_bound(0.5), (1 + 0.5 * h) / 0.1, 1e-12);
  EXPECT_NEAR(g.q_limit(0.5), (1 + 0.5 * h) / 0.1 + (2 + 0.5 * h) / 0.1, 1e-12);
  EXPECT_NO_THROW(g.check_step(g.q_limit(0.5), 0.5, 3, 2001));
  const std::string msg = divergence_message([&] { g.check_step(g.q_limit(0.5) * 1.01, 0.5, 3, 2001); });
  EXPECT_NE(msg.find("mean Q exceeds its honest bound"), std::string::npos) << msg;
  EXPECT_NE(msg.find("epoch 3, step 2001"), std::string::npos) << msg;
  EXPECT_NE(msg.find(to_text(g.q_limit(0.5))), std::string::npos) << msg;
  // Off: margin 0, or gamma = 1 (no bound).
  EXPECT_NO_THROW(algo::DivergenceGuard({.q_margin = 0.0}, -2.0, 1.0, 0.9, 3).check_step(1e30, 0.5, 1, 1));
  EXPECT_NO_THROW(algo::DivergenceGuard({}, -2.0, 1.0, 1.0, 3).check_step(1e30, 0.5, 1, 1));
  EXPECT_THROW(algo::DivergenceGuardConfig{.q_margin = 0.5}.validate("test"), InvalidArgument);
}

TEST(DivergenceGuard, AlphaStopsOnlyAfterRisingEveryEpochByTheFactor) {
  algo::DivergenceGuard g({.alpha_growth_epochs = 3, .alpha_growth_factor = 10.0}, -1.0, 0.0, 0.99, 1);
  // Rising three times but only 8-fold: no stop; one fall resets the streak.
  for (double a : {1.0, 2.0, 4.0, 8.0, 7.0, 20.0, 40.0}) EXPECT_NO_THROW(g.end_epoch(a, 1));
  EXPECT_EQ(g.alpha_streak(), 2);
  const std::string msg = divergence_message([&] { g.end_epoch(80.0, 9); });  // 7 -> 80 over 3 rises
  EXPECT_NE(msg.find("temperature alpha keeps growing"), std::string::npos) << msg;
  EXPECT_NE(msg.find("epoch 9"), std::string::npos) << msg;
  EXPECT_NE(msg.find("alpha 7 -> 80 over the last 3 epochs"), std::string::npos) << msg;
}

namespace {
/// Runs phase 2 with a checkpoint at every epoch; returns the DivergenceError's message and the
/// epoch the last checkpoint holds (checked to load and to be finite).
std::pair<std::string, std::int64_t> diverge_keeping_checkpoints(const algo::SdvConfig& cfg, const data::Dataset& d,
                                                                 const std::string& name) {
  const sdv::tests::TempDir dir("sdv");
  const std::string path = dir.file(name);
  bad_input::TinyPipeline run(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
  run.set_checkpointing(cfg.steps_per_epoch, [&] { io::save_checkpoint(path, run); });
  run.train_models();
  const std::string msg = divergence_message([&] { run.train_policy(); });
  bad_input::TinyPipeline back(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
  io::load_checkpoint(path, back);
  const std::int64_t epoch = back.epochs_done();
  return {msg, epoch};
}
}  // namespace

TEST(DivergenceGuard, AnUnreachableEntropyTargetStopsTheRunAndKeepsTheLastGoodCheckpoint) {
  // The entropy of a tanh-squashed policy on [-1, 1] is at most ln 2; a target of 5 is never
  // reached, so alpha rises at every step (0.1 per step in log alpha with this learning rate:
  // 0.4 per epoch, e^4 over 10 epochs). Epoch 1 sets the reference; epochs 2-11 rise: it stops
  // at epoch 11, and the last checkpoint is that of epoch 10.
  const auto d = bad_input::tiny_pendulum_data(64);
  auto cfg = bad_input::tiny_config(7);
  cfg.epochs = 40;
  cfg.steps_per_epoch = 4;
  cfg.sac.target_entropy = 5.0;
  cfg.sac.alpha_lr = 0.1;
  const auto [msg, kept] = diverge_keeping_checkpoints(cfg, d, "sdv_test_alpha_runaway.bin");
  EXPECT_NE(msg.find("temperature alpha keeps growing"), std::string::npos) << msg;
  EXPECT_NE(msg.find("policy training, epoch 11"), std::string::npos) << msg;
  EXPECT_EQ(kept, 10);
  // Off, the same run goes on to its end.
  cfg.guard.alpha_growth_epochs = 0;
  cfg.epochs = 12;
  bad_input::TinyPipeline run(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
  run.train_models();
  EXPECT_NO_THROW(run.train_policy());
  EXPECT_GT(run.sac().alpha(), 100.0);
}

// --- phase 1: diagnostics and stopping criteria -------------------------------------------------

TEST(Phase1Stopping, ValuesConvergeWhenMeanVMovesLessThanTheToleranceOverTheWindow) {
  // Log rows every 1000 steps, window 2000: today's mean V against the one two rows back.
  algo::Phase1Stopper<float> st({.value_tol = 0.01, .value_window = 2000}, 1000);
  const Vector<float> none;
  EXPECT_FALSE(st.observe(100.0, NAN, NAN, none, none));
  EXPECT_FALSE(st.observe(150.0, NAN, NAN, none, none));  // not enough history
  EXPECT_FALSE(st.observe(180.0, NAN, NAN, none, none));  // 80% above two rows back
  EXPECT_FALSE(st.observe(181.0, NAN, NAN, none, none));  // 0.6% above the last row, 21% above two back
  EXPECT_TRUE(st.observe(181.5, NAN, NAN, none, none));   // 0.8% above two rows back
  EXPECT_THROW((algo::Phase1StopConfig{.value_tol = 0.01, .value_window = 1500}.validate("test", 1000, 0.0)),
               InvalidArgument);
  EXPECT_NO_THROW((algo::Phase1StopConfig{.value_window = 1500}.validate("test", 1000, 0.0)));  // off
  EXPECT_THROW((algo::Phase1StopConfig{.model_patience = 5}.validate("test", 1000, 0.0)), InvalidArgument);
}

TEST(Phase1Stopping, ModelsStopAfterPatienceRowsWithoutAOnePercentGainAndKeepTheBest) {
  algo::Phase1Stopper<float> st({.model_patience = 2}, 1000);
  Vector<float> t(1), g(1);
  auto row = [&](double tl, double gl, float tp, float gp) {
    t(0) = tp;
    g(0) = gp;
    return st.observe(NAN, tl, gl, t, g);
  };
  EXPECT_FALSE(row(1.0, 1.0, 1, 1));
  EXPECT_FALSE(row(0.5, 0.995, 2, 2));  // T better; g not by 1%: g stalls once
  EXPECT_FALSE(row(0.498, 0.9, 3, 3));  // T not by 1%: stalls once; g better
  EXPECT_FALSE(row(0.6, 0.95, 4, 4));   // T stalls twice, g once
  EXPECT_TRUE(row(0.7, 0.91, 5, 5));    // both stalled twice
  EXPECT_EQ(st.best_transition()(0), 2.0f);
  EXPECT_EQ(st.best_guidance()(0), 3.0f);
  EXPECT_DOUBLE_EQ(st.best_transition_loss(), 0.5);
}

TEST(Phase1Stopping, PipelineEndsPhaseOneEarlyRestoresTheBestModelsAndResumes) {
  const auto d = bad_input::tiny_pendulum_data(64);
  auto cfg = bad_input::tiny_config(3);
  cfg.model_steps = 100;
  cfg.log_every = 2;
  cfg.phase1_stop.value_tol = 1e6;  // always within tolerance: ends once the window has history
  cfg.phase1_stop.value_window = 4;
  bad_input::TinyPipeline run(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
  run.train_models();
  EXPECT_TRUE(run.phase1_done());
  EXPECT_TRUE(run.phase1_stopped_early());
  EXPECT_EQ(run.report().phase1_steps, 6);  // rows at 2, 4, 6: the third has a row 4 steps back
  const sdv::tests::TempDir dir("sdv");
  const std::string path = dir.file("phase1_stop.bin");
  io::save_checkpoint(path, run);
  bad_input::TinyPipeline back(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
  io::load_checkpoint(path, back);
  EXPECT_TRUE(back.phase1_done());
  back.train_models();  // nothing left to do
  EXPECT_EQ(back.model_steps_done(), 6);
  run.train_policy();
  back.train_policy();
  EXPECT_EQ(run.report().eval_scores, back.report().eval_scores);

  // T and g tracked on a holdout, never stalling long enough to stop: at the end of the budget
  // each model holds its best parameters.
  auto cfg2 = bad_input::tiny_config(4);
  cfg2.model_steps = 40;
  cfg2.log_every = 4;
  cfg2.holdout_fraction = 0.25;
  cfg2.phase1_stop.value_window = 4;
  cfg2.phase1_stop.model_patience = 1000;
  bad_input::TinyPipeline run2(cfg2, d, envs::Pendulum(), envs::Pendulum::termination());
  run2.train_models();
  EXPECT_FALSE(run2.phase1_stopped_early());
  EXPECT_EQ(run2.report().phase1_steps, 40);
  EXPECT_TRUE(run2.models().transition.params() == run2.phase1_stopper().best_transition());
  EXPECT_TRUE(run2.models().guidance.params() == run2.phase1_stopper().best_guidance());
  EXPECT_TRUE(std::isfinite(run2.phase1_stopper().best_transition_loss()));
}

TEST(Phase1Diagnostics, WeightsAtTheCapAndModelStatisticsAreInRange) {
  const auto d = bad_input::tiny_pendulum_data(64);
  for (double w_max : {1e-30, 1e30}) {
    auto cfg = bad_input::tiny_config(5);
    cfg.w_max = w_max;
    cfg.holdout_fraction = 0.25;
    bad_input::TinyPipeline run(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
    run.train_models();
    const auto diag = run.phase1_diagnostics();
    const double at_cap = w_max < 1 ? 1.0 : 0.0;  // every weight is clipped / none is
    EXPECT_EQ(diag.t_at_cap, at_cap);
    EXPECT_EQ(diag.g_at_cap, at_cap);
    EXPECT_TRUE(std::isfinite(diag.v_mean) && std::isfinite(diag.q_mean));
    EXPECT_GT(diag.t_rms_error, 0.0);
    EXPECT_GT(diag.t_mean_std, 0.0);
    EXPECT_GT(diag.tg_rms, 0.0);
    EXPECT_GE(diag.t_rms_std, diag.t_mean_std * 0.999);  // RMS >= mean, per transition
    // The same numbers at a second call: a fixed sample, and no training state touched.
    const auto again = run.phase1_diagnostics();
    EXPECT_EQ(again.tg_rms, diag.tg_rms);
    EXPECT_EQ(again.v_mean, diag.v_mean);
  }
  // Without value functions (alpha = 0) there are no values or weights to report.
  auto cfg = bad_input::tiny_config(5);
  cfg.apply_variant(algo::Variant::SdvN);
  bad_input::TinyPipeline run(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
  run.train_models();
  const auto diag = run.phase1_diagnostics();
  EXPECT_TRUE(std::isnan(diag.v_mean) && std::isnan(diag.t_at_cap));
  EXPECT_GT(diag.t_rms_error, 0.0);
}

TEST(DivergenceGuard, CriticsAboveTheBoundStopTheRunNamingQEpochAndBoundAndKeepTheCheckpoint) {
  // Critics (and their targets) shifted far above what the rewards allow: rewards in [-1.06, -1]
  // (scaled into [-1, -0.94]) bound Q by (r_max + alpha ln 2)/(1 - gamma), about -25 at alpha 1
  // (the stop limit, margin 2, is about 144).
  // The first SAC step sees a mean Q near 1e4 and stops the run; the last checkpoint is phase 1's.
  const auto d = bad_input::tiny_pendulum_data(64);
  const auto cfg = bad_input::tiny_config(8);
  const sdv::tests::TempDir dir("sdv");
  const std::string path = dir.file("q_runaway.bin");
  bad_input::TinyPipeline run(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
  run.set_checkpointing(cfg.steps_per_epoch, [&] { io::save_checkpoint(path, run); });
  run.train_models();
  for (int k = 0; k < 2; ++k)
    for (nn::Mlp<float>* q : {&run.sac().critic(k), &run.sac().target_critic(k)}) q->bias(q->num_layers() - 1)(0) += 1e4f;
  const std::string msg = divergence_message([&] { run.train_policy(); });
  EXPECT_NE(msg.find("mean Q exceeds its honest bound"), std::string::npos) << msg;
  EXPECT_NE(msg.find("policy training, epoch 1, step 1"), std::string::npos) << msg;
  EXPECT_NE(msg.find("r_max -0.94"), std::string::npos) << msg;
  bad_input::TinyPipeline back(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
  io::load_checkpoint(path, back);
  EXPECT_TRUE(back.phase1_done());
  EXPECT_EQ(back.epochs_done(), 0);
}

namespace {
// Models whose weights are all zero: each outputs its last layer's bias whatever the input, so
// every error and distance below has a closed form.
algo::SdvModels<double> constant_models(const data::Dataset& d, const Vector<double>& t_out, const Vector<double>& g_out) {
  algo::ModelsConfig c;
  c.obs_dim = d.obs_dim();
  c.act_dim = d.act_dim();
  c.transition_width = c.guidance_width = 4;
  c.transition_depth = c.guidance_depth = 1;
  Rng rng(3);
  algo::SdvModels<double> m(c, data::Normalizer<double>::fit(d.observations), rng);
  for (auto* g : {&m.transition, &m.guidance}) g->params().setZero();
  m.transition.net().bias(m.transition.net().num_layers() - 1) = t_out;
  m.guidance.net().bias(m.guidance.net().num_layers() - 1) = g_out;
  m.transition.raw_log_std().setConstant(-5);  // the clamp's floor: T's samples lie within ~0.007 of its mean
  return m;
}
}  // namespace

TEST(ModelErrors, PerDimensionErrorsAndPenaltyDistancesMatchHandComputation) {
  data::Dataset d;
  d.observations.resize(2, 5);
  d.observations << 0.1, 0.4, -0.2, 0.8, 0.3, 1.0, 2.0, 1.5, 0.5, 3.0;
  d.next_observations.resize(2, 5);
  d.next_observations << 0.2, 0.1, 0.5, 0.9, -0.4, 1.2, 2.5, 1.0, 0.0, 2.0;
  d.actions.resize(1, 5);
  d.actions << 0.5, -0.5, 0.1, 0.9, -0.9;
  d.rewards.resize(5);
  d.rewards << 1.0, 2.0, 3.0, 4.0, 5.0;
  d.terminals.assign(5, 0);
  d.timeouts.assign(5, 0);
  Vector<double> t_out(3), g_out(2);
  t_out << 0.3, -0.2, 1.1;
  g_out << -0.1, 0.4;
  const auto m = constant_models(d, t_out, g_out);
  data::RewardScale rs;
  rs.scale = 0.5;
  algo::ShapingConfig shaping;

  // 3 of 5 transitions, evenly spaced: k * 5 / 3 = 0, 1, 3.
  const std::vector<Index> used = {0, 1, 3};
  const auto& nm = m.state_norm;
  double t2[3] = {0, 0, 0}, g2[2] = {0, 0}, dist_data = 0, dist_l1 = 0, reward = 0;
  for (Index i : used) {
    double e2 = 0, e1 = 0;
    for (Index k = 0; k < 2; ++k) {
      const double nx = (d.next_observations(k, i) - nm.mean()(k)) / nm.stddev()(k);
      t2[k] += (t_out(k) - nx) * (t_out(k) - nx);
      g2[k] += (g_out(k) - nx) * (g_out(k) - nx);
      e2 += (g_out(k) - nx) * (g_out(k) - nx);
      e1 += std::abs(g_out(k) - nx);
    }
    t2[2] += (t_out(2) - 0.5 * d.rewards(i)) * (t_out(2) - 0.5 * d.rewards(i));
    dist_data += std::sqrt(e2) / 3;
    dist_l1 += e1 / 3;
    reward += 0.5 * d.rewards(i) / 3;
  }
  const double dist_t = std::hypot(g_out(0) - t_out(0), g_out(1) - t_out(1));

  const auto e = algo::measure_model_errors(m, d, rs, shaping, 3);
  ASSERT_EQ(e.transitions, 3);
  ASSERT_EQ(e.t_rms.size(), 3u);
  ASSERT_EQ(e.g_rms.size(), 2u);
  for (std::size_t k = 0; k < 3; ++k) EXPECT_NEAR(e.t_rms[k], std::sqrt(t2[k] / 3), 1e-12) << k;
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_NEAR(e.g_rms[k], std::sqrt(g2[k] / 3), 1e-12) << k;
    EXPECT_NEAR(e.state_std[k], nm.stddev()(static_cast<Index>(k)), 0) << k;
  }
  EXPECT_NEAR(e.reward_mean, reward, 1e-12);
  EXPECT_NEAR(e.t_reward_mean, 1.1, 1e-12);
  EXPECT_NEAR(e.dist_data, dist_data, 1e-12);
  EXPECT_NEAR(e.dist_t_mean, dist_t, 1e-12);
  EXPECT_NEAR(e.dist_sample, dist_t, 0.03);  // T's noise, std e^-5 per dimension
  EXPECT_GT(std::abs(e.dist_sample - dist_t), 0.0);  // ... but a sample, not the mean

  shaping.norm = algo::PenaltyNorm::L1;
  EXPECT_NEAR(algo::measure_model_errors(m, d, rs, shaping, 3).dist_data, dist_l1, 1e-12);
  // More samples than transitions: all of them, once each.
  EXPECT_EQ(algo::measure_model_errors(m, d, rs, shaping, 100).transitions, 5);
}

TEST(ModelErrors, DistanceBetweenTwoFitsIsTheDifferenceOfTheirMeansAndNeedsTheSameNormaliser) {
  data::Dataset d;
  d.observations = Eigen::MatrixXd::Random(3, 40);
  d.next_observations = Eigen::MatrixXd::Random(3, 40);
  d.actions = Eigen::MatrixXd::Random(2, 40) * 0.5;
  d.rewards = Eigen::VectorXd::Random(40);
  d.terminals.assign(40, 0);
  d.timeouts.assign(40, 0);
  Vector<double> ta(4), tb(4), ga(3), gb(3);
  ta << 0.1, 0.2, 0.3, 0.4;
  tb << 0.1, -0.2, 0.5, 0.0;
  ga << 1.0, 0.0, -1.0;
  gb << 0.5, 0.0, -2.0;
  const auto a = constant_models(d, ta, ga), b = constant_models(d, tb, gb);
  const auto r = algo::measure_model_distance(a, b, d, 1000);
  EXPECT_EQ(r.transitions, 40);
  for (Index k = 0; k < 4; ++k) EXPECT_NEAR(r.t_rms[static_cast<std::size_t>(k)], std::abs(ta(k) - tb(k)), 1e-12) << k;
  for (Index k = 0; k < 3; ++k) EXPECT_NEAR(r.g_rms[static_cast<std::size_t>(k)], std::abs(ga(k) - gb(k)), 1e-12) << k;

  data::Dataset other = d;
  other.observations.array() += 1.0;  // another normaliser
  const auto c = constant_models(other, tb, gb);
  EXPECT_THROW(algo::measure_model_distance(a, c, d, 1000), InvalidArgument);
  data::Dataset wrong = d;
  wrong.observations.conservativeResize(2, 40);
  wrong.next_observations.conservativeResize(2, 40);
  EXPECT_THROW(algo::measure_model_errors(a, wrong, data::RewardScale{}, algo::ShapingConfig{}, 10), InvalidArgument);
}

TEST(ModelErrors, TerminationAgreementCountsWhereTheModelEndsWhatTheDataEnded) {
  // Six transitions, two flagged terminal; the function ends a transition whose next state's first
  // coordinate passes 1. On the data's own next states it agrees with the flags on 4 of 6: the
  // second terminal one (column 4) stays below 1, and column 1, not terminal, passes it.
  data::Dataset d;
  d.observations.resize(2, 6);
  d.observations << 0.1, 0.4, -0.2, 0.8, 0.3, 0.0, 1.0, 2.0, 1.5, 0.5, 3.0, 1.0;
  d.next_observations.resize(2, 6);
  d.next_observations << 0.2, 1.5, 0.5, 1.9, 0.4, 0.1, 1.2, 2.5, 1.0, 0.0, 2.0, 1.0;
  d.actions = Eigen::MatrixXd::Constant(1, 6, 0.2);
  d.rewards = Eigen::VectorXd::Ones(6);
  d.terminals = {0, 0, 0, 1, 1, 0};
  d.timeouts.assign(6, 0);
  const auto past_one = [](const Matrix<double>&, const Matrix<double>&, const Matrix<double>& next, Vector<double>& done) {
    for (Index j = 0; j < next.cols(); ++j) done(j) = next(0, j) > 1.0 ? 1.0 : 0.0;
  };
  Vector<double> t_out(3), g_out(2);
  g_out << 0.0, 0.0;
  // T's next state 10 stds above the data's mean (raw about 3.5): it ends every transition.
  t_out << 10.0, 0.0, 1.0;
  auto r = algo::measure_termination_agreement(constant_models(d, t_out, g_out), d, past_one, 100);
  EXPECT_EQ(r.transitions, 6);
  EXPECT_EQ(r.terminal, 2);
  EXPECT_EQ(r.function_agrees, 4);  // columns 0, 2, 3, 5 (1 ends unflagged, 4 is flagged but does not end)
  EXPECT_EQ(r.sample_ends_terminal, 2);
  EXPECT_EQ(r.sample_ends_other, 4);
  EXPECT_EQ(r.mean_ends_terminal, 2);
  EXPECT_EQ(r.mean_ends_other, 4);
  // 10 stds below: it ends none, so the learned MDP would never show a fall.
  t_out(0) = -10.0;
  r = algo::measure_termination_agreement(constant_models(d, t_out, g_out), d, past_one, 100);
  EXPECT_EQ(r.function_agrees, 4);
  EXPECT_EQ(r.sample_ends_terminal + r.sample_ends_other + r.mean_ends_terminal + r.mean_ends_other, 0);
  // Fewer samples than transitions: evenly spaced columns 0, 2, 4 (one terminal).
  t_out(0) = 10.0;
  r = algo::measure_termination_agreement(constant_models(d, t_out, g_out), d, past_one, 3);
  EXPECT_EQ(r.transitions, 3);
  EXPECT_EQ(r.terminal, 1);
  EXPECT_EQ(r.function_agrees, 2);
  EXPECT_EQ(r.sample_ends_terminal, 1);
  EXPECT_EQ(r.sample_ends_other, 2);
}

TEST(GuidanceFollower, TakesTheActionWhosePredictedNextStateIsNearestTheGuidanceMean) {
  // T (identity activations) predicts s' = 0.5 s + a and reward 0; g says s' = 0.3 whatever s.
  // From s = 0.4 the follower should act a = 0.3 - 0.2 = 0.1; no action reaches 1.9 (a <= 1).
  algo::ModelsConfig c;
  c.obs_dim = 1;
  c.act_dim = 1;
  c.transition_width = c.guidance_width = 2;
  c.transition_depth = c.guidance_depth = 1;
  c.transition_activation = nn::Activation::Identity;
  Rng init(1);
  algo::SdvModels<double> m(c, data::Normalizer<double>(1), init);
  m.transition.params().setZero();
  m.guidance.params().setZero();
  auto& tn = m.transition.net();
  tn.weight(0)(0, 0) = 0.5;  // hidden 0 = 0.5 s
  tn.weight(0)(1, 1) = 1.0;  // hidden 1 = a
  tn.weight(1)(0, 0) = tn.weight(1)(0, 1) = 1.0;  // s' = hidden 0 + hidden 1
  m.guidance.net().bias(m.guidance.net().num_layers() - 1)(0) = 0.3;
  algo::FollowerConfig fc;
  fc.candidates = 64;
  algo::GuidanceFollower<double> f(m, fc);
  Rng rng(2);
  Eigen::VectorXd s(1);
  s << 0.4;
  double d = -1;
  EXPECT_NEAR(f.act(s, rng, d)(0), 0.1, 0.005);
  EXPECT_LT(d, 0.005);
  m.guidance.net().bias(m.guidance.net().num_layers() - 1)(0) = 1.9;
  algo::GuidanceFollower<double> g(m, fc);
  EXPECT_NEAR(g.act(s, rng, d)(0), 1.0, 1e-12);  // the bound, the nearest it can get
  EXPECT_NEAR(d, 1.9 - 1.2, 1e-12);

  // In an environment: one-step toy episodes, a score per episode; same seed, same episodes.
  envs::ToyContinuous env;
  Rng r1(5), r2(5);
  const auto a = algo::evaluate_follower(m, env, 3, fc, r1);
  const auto b = algo::evaluate_follower(m, env, 3, fc, r2);
  ASSERT_EQ(a.scores.size(), 3u);
  EXPECT_EQ(a.mean_length, 1.0);
  EXPECT_EQ(a.scores, b.scores);
  EXPECT_TRUE(std::isfinite(a.mean_score));
  fc.candidates = 0;
  EXPECT_THROW(algo::GuidanceFollower<double>(m, fc), InvalidArgument);
}

TEST(SdvPipeline, ARunStartedFromAFitKeepsItsPhase1DiagnosticsAcrossAResume) {
  // A run that starts phase 2 from a phase-1 fit never trains its own values; stopped in phase 2
  // and resumed from its checkpoint, it must still report the fit's diagnostics, not a measurement
  // of the untrained values (mean V near 0, every weight at w_max), and write the fit's into a fit.
  const auto d = bad_input::tiny_pendulum_data(64);
  auto cfg = bad_input::tiny_config(5);
  cfg.model_steps = 40;
  cfg.epochs = 3;
  const sdv::tests::TempDir dir("sdv");
  const std::string fit = dir.file("fit_diag.fit"), ckpt = dir.file("fit_diag.ckpt");
  bad_input::TinyPipeline fitted(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
  fitted.train_models();
  io::save_fit(fit, fitted);
  const algo::Phase1Diagnostics want = fitted.phase1_diagnostics();
  ASSERT_TRUE(std::isfinite(want.v_mean));
  {
    bad_input::TinyPipeline first(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
    io::load_fit(fit, first);
    first.set_checkpointing(1000000, [&] { io::save_checkpoint(ckpt, first); }, [&] { return first.epochs_done() >= 1; });
    first.train_policy();
    ASSERT_TRUE(first.stopped());
  }
  bad_input::TinyPipeline resumed(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
  io::load_checkpoint(ckpt, resumed);
  ASSERT_EQ(resumed.epochs_done(), 1);
  const auto got = algo::diagnostic_values(resumed.phase1_diagnostics());
  const auto expected = algo::diagnostic_values(want);
  for (std::size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i], expected[i]) << "diagnostic " << i;
  // The values measured as they are in the resumed run are not the fit's: what the test guards against.
  bad_input::TinyPipeline untrained(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
  EXPECT_NE(untrained.phase1_diagnostics().v_mean, want.v_mean);
  // A fit written by the resumed run carries the same diagnostics (sdv_train rewrites fit.bin).
  const std::string refit = dir.file("fit_diag_2.fit");
  bad_input::TinyPipeline again(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
  io::load_checkpoint(ckpt, again);
  io::save_fit(refit, again);
  bad_input::TinyPipeline from_refit(cfg, d, envs::Pendulum(), envs::Pendulum::termination());
  io::load_fit(refit, from_refit);
  const auto refit_got = algo::diagnostic_values(from_refit.phase1_diagnostics());
  for (std::size_t i = 0; i < refit_got.size(); ++i) EXPECT_EQ(refit_got[i], expected[i]) << "diagnostic " << i;
}
