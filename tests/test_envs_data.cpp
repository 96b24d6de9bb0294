#include <sdv/core/binary_io.hpp>
#include <sdv/core/error.hpp>
#include <sdv/core/rng.hpp>
#include <sdv/data/mixed_sampler.hpp>
#include <sdv/data/replay_buffer.hpp>
#include <sdv/data/transition_batch.hpp>
#include <sdv/envs/environment.hpp>
#include <sdv/envs/pendulum.hpp>
#include <sdv/envs/termination.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

using namespace sdv;
using sdv::data::MixedSampler;
using sdv::data::ReplayBuffer;
using sdv::data::TransitionBatch;
using sdv::envs::Pendulum;

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

struct NotAnEnvironment {
  int obs_dim() const { return 3; }
};

static_assert(envs::check_environment<Pendulum>());
static_assert(envs::Environment<Pendulum>);
static_assert(!envs::Environment<NotAnEnvironment>);
static_assert(envs::TerminationFunction<envs::NeverTerminates, float>);
static_assert(envs::TerminationFunction<envs::NeverTerminates, double>);
static_assert(envs::TerminationFunction<Pendulum::Termination, float>);

Eigen::VectorXd action(double a) {
  Eigen::VectorXd v(1);
  v(0) = a;
  return v;
}

/// A buffer whose transition k has obs = (k, k+0.5), act = -k, reward = k, next_obs = obs + 1.
void add_numbered(ReplayBuffer<float>& buf, int first, int count) {
  for (int k = first; k < first + count; ++k) {
    const Eigen::Vector2f o{float(k), float(k) + 0.5f};
    const Eigen::Matrix<float, 1, 1> a{-float(k)};
    buf.add(o, a, double(k), (o.array() + 1.0f).matrix(), k % 2 == 1);
  }
}

void expect_numbered(const ReplayBuffer<float>& buf, Index i, int k) {
  EXPECT_EQ(buf.obs(i)(0), float(k));
  EXPECT_EQ(buf.obs(i)(1), float(k) + 0.5f);
  EXPECT_EQ(buf.act(i)(0), -float(k));
  EXPECT_EQ(buf.reward(i), float(k));
  EXPECT_EQ(buf.next_obs(i)(0), float(k) + 1.0f);
  EXPECT_EQ(buf.done(i), k % 2 == 1 ? 1.0f : 0.0f);
}

}  // namespace

// ----------------------------------------------------------------------------- environment ----

TEST(Environment, NormalizedScore) {
  const envs::ReferenceReturns r{-1200.0, -150.0};
  EXPECT_DOUBLE_EQ(envs::normalized_score(-1200.0, r), 0.0);
  EXPECT_DOUBLE_EQ(envs::normalized_score(-150.0, r), 100.0);
  EXPECT_DOUBLE_EQ(envs::normalized_score(-675.0, r), 50.0);
  EXPECT_THROW(envs::normalized_score(0.0, {1.0, 1.0}), InvalidArgument);
}

TEST(Environment, ValidateActionMessages) {
  Eigen::VectorXd a(2);
  a << 0.5, 3.0;  // outside [-1, 1] is clipped by the environment, not an error
  EXPECT_NO_THROW(envs::validate_action(a, 2, "test"));
  try {
    envs::validate_action(a, 3, "test");
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.expected(), "3 entries");
    EXPECT_EQ(e.got(), "2 entries");
    EXPECT_TRUE(contains(e.what(), "action"));
  }
  a(1) = kNaN;
  try {
    envs::validate_action(a, 2, "test");
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_TRUE(contains(e.what(), "index 1")) << e.what();
    EXPECT_TRUE(contains(e.expected(), "finite"));
    EXPECT_EQ(e.got(), "nan");
  }
}

TEST(Termination, NeverTerminatesWritesZeros) {
  Matrix<float> obs = Matrix<float>::Ones(3, 4), act = Matrix<float>::Ones(1, 4);
  Vector<float> done = Vector<float>::Constant(4, 7.0f);
  envs::NeverTerminates()(obs, act, obs, done);
  EXPECT_EQ(done, Vector<float>::Zero(4));
}

// -------------------------------------------------------------------------------- pendulum ----

TEST(Pendulum, Metadata) {
  Pendulum env;
  EXPECT_EQ(env.obs_dim(), 3);
  EXPECT_EQ(env.act_dim(), 1);
  EXPECT_EQ(env.max_episode_steps(), 200);
  EXPECT_EQ(env.name(), "pendulum");
  EXPECT_EQ(env.reference_returns().random, envs::kPendulumRandomReturn);
  EXPECT_EQ(env.reference_returns().expert, envs::kPendulumExpertReturn);
}

TEST(Pendulum, OneStepMatchesHandComputation) {
  Pendulum env;
  Eigen::VectorXd obs;
  env.set_state(1.0, 0.5);
  const auto r = env.step(action(0.3), obs);
  // u = 0.6; cost = 1^2 + 0.1 * 0.5^2 + 0.001 * 0.6^2
  EXPECT_NEAR(r.reward, -1.02536, 1e-14);
  // newthdot = 0.5 + (15 sin(1) + 3 * 0.6) * 0.05, sin(1) = 0.8414709848078965
  const double thdot = 0.5 + (15.0 * 0.8414709848078965 + 1.8) * 0.05;
  EXPECT_NEAR(thdot, 1.2211032386059224, 1e-14);
  EXPECT_NEAR(env.thetadot(), thdot, 1e-14);
  EXPECT_NEAR(env.theta(), 1.0 + thdot * 0.05, 1e-14);
  ASSERT_EQ(obs.size(), 3);
  EXPECT_NEAR(obs(0), std::cos(1.0 + thdot * 0.05), 1e-14);
  EXPECT_NEAR(obs(1), std::sin(1.0 + thdot * 0.05), 1e-14);
  EXPECT_NEAR(obs(2), thdot, 1e-14);
  EXPECT_FALSE(r.terminated);
  EXPECT_FALSE(r.truncated);
}

TEST(Pendulum, ActionAndSpeedClipping) {
  Pendulum env;
  Eigen::VectorXd obs;
  // a = 5 clips to u = 2; from theta = pi/2, thetadot = 7.9 the speed 7.9 + (15 + 6) * 0.05
  // clips to 8.
  env.set_state(kPi / 2, 7.9);
  const auto r = env.step(action(5.0), obs);
  EXPECT_NEAR(r.reward, -(kPi * kPi / 4 + 0.1 * 7.9 * 7.9 + 0.001 * 4.0), 1e-13);
  EXPECT_DOUBLE_EQ(env.thetadot(), 8.0);
  EXPECT_NEAR(env.theta(), kPi / 2 + 8.0 * 0.05, 1e-14);
  env.set_state(-kPi / 2, -7.9);
  env.step(action(-5.0), obs);
  EXPECT_DOUBLE_EQ(env.thetadot(), -8.0);
}

TEST(Pendulum, AngleWrapInReward) {
  EXPECT_DOUBLE_EQ(envs::angle_normalize(kPi), -kPi);  // Python's % gives [-pi, pi)
  EXPECT_NEAR(envs::angle_normalize(-3 * kPi / 2), kPi / 2, 1e-14);
  EXPECT_NEAR(envs::angle_normalize(7 * kPi), -kPi, 1e-12);
  Pendulum env;
  Eigen::VectorXd obs;
  env.set_state(3 * kPi / 2, 0.0);
  const double r1 = env.step(action(0.0), obs).reward;
  env.set_state(-kPi / 2, 0.0);
  const double r2 = env.step(action(0.0), obs).reward;
  EXPECT_NEAR(r1, r2, 1e-12);
  EXPECT_NEAR(r1, -kPi * kPi / 4, 1e-12);
}

TEST(Pendulum, TruncatesExactlyAt200) {
  Pendulum env;
  Rng rng(11);
  Eigen::VectorXd obs;
  env.reset(rng, obs);
  for (int t = 1; t < 200; ++t) {
    const auto r = env.step(action(0.1), obs);
    ASSERT_FALSE(r.truncated) << "step " << t;
    ASSERT_FALSE(r.terminated);
  }
  const auto last = env.step(action(0.1), obs);
  EXPECT_TRUE(last.truncated);
  EXPECT_FALSE(last.terminated);
  EXPECT_EQ(env.steps(), 200);
  EXPECT_THROW(env.step(action(0.1), obs), InvalidArgument);
  env.reset(rng, obs);
  EXPECT_EQ(env.steps(), 0);
  EXPECT_NO_THROW(env.step(action(0.1), obs));
}

TEST(Pendulum, StepBeforeResetThrows) {
  Pendulum env;
  Eigen::VectorXd obs;
  EXPECT_THROW(env.step(action(0.0), obs), InvalidArgument);
}

TEST(Pendulum, ResetIsDeterministicPerSeed) {
  Pendulum a, b, c;
  Rng ra(5), rb(5), rc(6);
  Eigen::VectorXd oa, ob, oc;
  a.reset(ra, oa);
  b.reset(rb, ob);
  c.reset(rc, oc);
  EXPECT_EQ(oa, ob);
  EXPECT_NE(oa, oc);
  EXPECT_EQ(a.theta(), b.theta());
  EXPECT_EQ(a.thetadot(), b.thetadot());
  // reset ranges: theta in [-pi, pi), thetadot in [-1, 1)
  Rng rng(9);
  for (int i = 0; i < 1000; ++i) {
    a.reset(rng, oa);
    ASSERT_GE(a.theta(), -kPi);
    ASSERT_LT(a.theta(), kPi);
    ASSERT_GE(a.thetadot(), -1.0);
    ASSERT_LT(a.thetadot(), 1.0);
    ASSERT_NEAR(oa(0) * oa(0) + oa(1) * oa(1), 1.0, 1e-12);
  }
}

TEST(Pendulum, ActionErrorsNameExpectedAndGot) {
  Pendulum env;
  Rng rng(1);
  Eigen::VectorXd obs;
  env.reset(rng, obs);
  try {
    env.step(Eigen::VectorXd::Zero(2), obs);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.where(), "Pendulum::step");
    EXPECT_EQ(e.expected(), "1 entries");
    EXPECT_EQ(e.got(), "2 entries");
    EXPECT_TRUE(contains(e.what(), "dimension of action")) << e.what();
  }
  try {
    env.step(action(kNaN), obs);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_TRUE(contains(e.what(), "non-finite value in action at index 0")) << e.what();
    EXPECT_EQ(e.got(), "nan");
  }
  EXPECT_EQ(env.steps(), 0);  // rejected actions do not advance the episode
  EXPECT_THROW(env.set_state(kNaN, 0.0), InvalidArgument);
}

TEST(Pendulum, RandomPolicyReturnIsPlausible) {
  Pendulum env;
  Rng rng(123);
  Eigen::VectorXd obs;
  const double worst_step = -(kPi * kPi + 0.1 * 64.0 + 0.001 * 4.0);
  double total = 0.0;
  const int episodes = 20;
  for (int e = 0; e < episodes; ++e) {
    env.reset(rng, obs);
    double ret = 0.0;
    for (;;) {
      const auto r = env.step(action(rng.uniform(-1.0, 1.0)), obs);
      ASSERT_LE(r.reward, 0.0);
      ASSERT_GE(r.reward, worst_step);
      ret += r.reward;
      if (r.terminated || r.truncated) break;
    }
    total += ret;
  }
  const double mean = total / episodes;
  EXPECT_GT(mean, -1800.0);
  EXPECT_LT(mean, -600.0);
}

// ----------------------------------------------------------------------- transition batch ----

TEST(TransitionBatch, ResizeKeepsBuffers) {
  TransitionBatch<float> b;
  b.resize(3, 1, 8);
  EXPECT_EQ(b.size(), 8);
  EXPECT_EQ(b.obs.rows(), 3);
  EXPECT_EQ(b.act.rows(), 1);
  EXPECT_EQ(b.next_obs.cols(), 8);
  EXPECT_EQ(b.done.size(), 8);
  const float* p[] = {b.obs.data(), b.act.data(), b.next_obs.data(), b.reward.data(), b.done.data()};
  b.resize(3, 1, 8);
  const float* q[] = {b.obs.data(), b.act.data(), b.next_obs.data(), b.reward.data(), b.done.data()};
  for (int i = 0; i < 5; ++i) EXPECT_EQ(p[i], q[i]);
  EXPECT_THROW(b.resize(0, 1, 8), InvalidArgument);
  EXPECT_THROW(b.resize(3, 1, -1), InvalidArgument);
}

// -------------------------------------------------------------------------- replay buffer ----

TEST(ReplayBuffer, SingleAddWrapsAround) {
  ReplayBuffer<float> buf(2, 1, 5);
  EXPECT_TRUE(buf.empty());
  add_numbered(buf, 0, 3);
  EXPECT_EQ(buf.size(), 3);
  EXPECT_EQ(buf.position(), 3);
  add_numbered(buf, 3, 4);  // 7 in all: transitions 0 and 1 overwritten
  EXPECT_EQ(buf.size(), 5);
  EXPECT_EQ(buf.capacity(), 5);
  EXPECT_TRUE(buf.full());
  EXPECT_EQ(buf.position(), 2);
  const int expected[] = {5, 6, 2, 3, 4};
  for (Index i = 0; i < 5; ++i) expect_numbered(buf, i, expected[i]);
  EXPECT_THROW(buf.obs(5), InvalidArgument);
  buf.clear();
  EXPECT_EQ(buf.size(), 0);
  EXPECT_EQ(buf.position(), 0);
  EXPECT_THROW(buf.reward(0), InvalidArgument);
}

TEST(ReplayBuffer, AddBatchWrapsAroundLikeSingleAdds) {
  // Batches of every size from 1 to 12 into capacity 5 (some larger than the capacity), with the
  // ring at every starting position, must equal the same transitions added one at a time.
  for (int start = 0; start < 5; ++start)
    for (int n = 1; n <= 12; ++n) {
      ReplayBuffer<float> batched(2, 1, 5), single(2, 1, 5);
      add_numbered(batched, 100, start);
      add_numbered(single, 100, start);
      Matrix<double> o(2, n), a(1, n), no(2, n);
      Vector<double> r(n), d(n);
      for (int j = 0; j < n; ++j) {
        const int k = j;
        o.col(j) << k, k + 0.5;
        a(0, j) = -k;
        no.col(j) = o.col(j).array() + 1.0;
        r(j) = k;
        d(j) = k % 2 == 1 ? 1.0 : 0.0;
      }
      batched.add_batch(o, a, r, no, d);
      add_numbered(single, 0, n);
      ASSERT_EQ(batched.size(), single.size());
      ASSERT_EQ(batched.position(), single.position());
      for (Index i = 0; i < batched.size(); ++i) {
        ASSERT_EQ(batched.obs(i), single.obs(i)) << "start " << start << " n " << n << " i " << i;
        ASSERT_EQ(batched.act(i), single.act(i));
        ASSERT_EQ(batched.next_obs(i), single.next_obs(i));
        ASSERT_EQ(batched.reward(i), single.reward(i));
        ASSERT_EQ(batched.done(i), single.done(i));
      }
    }
}

TEST(ReplayBuffer, AddBatchCapacity5Add7) {
  ReplayBuffer<float> buf(2, 1, 5);
  Matrix<float> o(2, 7), a(1, 7), no(2, 7);
  RowVector<float> r(7), d(7);  // row vectors are accepted too
  for (int k = 0; k < 7; ++k) {
    o.col(k) << float(k), float(k) + 0.5f;
    a(0, k) = -float(k);
    no.col(k) = o.col(k).array() + 1.0f;
    r(k) = float(k);
    d(k) = k % 2 == 1 ? 1.0f : 0.0f;
  }
  buf.add_batch(o, a, r, no, d);
  EXPECT_EQ(buf.size(), 5);
  EXPECT_EQ(buf.position(), 2);
  const int expected[] = {5, 6, 2, 3, 4};
  for (Index i = 0; i < 5; ++i) expect_numbered(buf, i, expected[i]);
}

TEST(ReplayBuffer, InputErrors) {
  EXPECT_THROW(ReplayBuffer<float>(2, 1, 0), InvalidArgument);
  try {
    ReplayBuffer<float>(2, 1, 0);
  } catch (const InvalidArgument& e) {
    EXPECT_TRUE(contains(e.what(), "capacity")) << e.what();
    EXPECT_EQ(e.expected(), ">= 1");
    EXPECT_EQ(e.got(), "0");
  }
  EXPECT_THROW(ReplayBuffer<float>(0, 1, 5), InvalidArgument);
  ReplayBuffer<float> buf(2, 1, 5);
  const Eigen::Vector2d o(1, 2);
  const Eigen::Matrix<double, 1, 1> a(0.5);
  try {
    buf.add(Eigen::Vector3d(1, 2, 3), a, 0.0, o, false);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_TRUE(contains(e.what(), "obs")) << e.what();
    EXPECT_EQ(e.expected(), "2x1");
    EXPECT_EQ(e.got(), "3x1");
  }
  try {
    buf.add(o, a, 0.0, Eigen::Vector2d(1, kNaN), false);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_TRUE(contains(e.what(), "next_obs at row 1")) << e.what();
    EXPECT_EQ(e.got(), "nan");
  }
  try {
    buf.add(o, a, std::numeric_limits<double>::infinity(), o, false);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_TRUE(contains(e.what(), "reward")) << e.what();
    EXPECT_EQ(e.got(), "inf");
  }
  try {
    buf.add(o, a, 0.0, o, 2.0);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_TRUE(contains(e.what(), "done")) << e.what();
    EXPECT_EQ(e.got(), "2");
  }
  EXPECT_EQ(buf.size(), 0);
  buf.add(o, a, 0.0, o, 1.0);  // done as a number, as well as a bool
  EXPECT_EQ(buf.done(0), 1.0f);
  buf.clear();
  Matrix<float> ob = Matrix<float>::Zero(2, 3), ab = Matrix<float>::Zero(1, 3);
  Vector<float> r = Vector<float>::Zero(3), d = Vector<float>::Zero(3);
  try {
    buf.add_batch(ob, ab, Vector<float>::Zero(2), ob, d);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_TRUE(contains(e.what(), "reward")) << e.what();
    EXPECT_EQ(e.expected(), "a vector of 3 entries");
    EXPECT_EQ(e.got(), "2x1");
  }
  d(2) = 0.5f;
  try {
    buf.add_batch(ob, ab, r, ob, d);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_TRUE(contains(e.what(), "done flag at index 2")) << e.what();
    EXPECT_EQ(e.got(), "0.5");
  }
  d(2) = 0.0f;
  ab(0, 1) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(buf.add_batch(ob, ab, r, ob, d), InvalidArgument);
  EXPECT_EQ(buf.size(), 0);  // nothing written by a rejected batch
  EXPECT_THROW(buf.add_batch(ob, Matrix<float>::Zero(2, 3), r, ob, d), InvalidArgument);
}

TEST(ReplayBuffer, SamplingIsUniform) {
  ReplayBuffer<float> buf(2, 1, 20);
  add_numbered(buf, 0, 10);  // only storage indices 0..9 are valid
  TransitionBatch<float> out;
  out.resize(2, 1, 1000);
  Rng rng(2024);
  std::vector<int> counts(10, 0);
  const int rounds = 100, n = rounds * 1000;
  for (int r = 0; r < rounds; ++r) {
    buf.sample(rng, out);
    for (Index j = 0; j < out.size(); ++j) {
      const int k = static_cast<int>(out.reward(j));
      ASSERT_GE(k, 0);
      ASSERT_LT(k, 10);
      // columns are whole transitions
      ASSERT_EQ(out.obs(0, j), float(k));
      ASSERT_EQ(out.act(0, j), -float(k));
      ASSERT_EQ(out.next_obs(1, j), float(k) + 1.5f);
      ASSERT_EQ(out.done(j), k % 2 == 1 ? 1.0f : 0.0f);
      ++counts[k];
    }
  }
  double chi2 = 0.0;
  const double e = n / 10.0;
  for (int c : counts) chi2 += (c - e) * (c - e) / e;
  // 9 degrees of freedom: P(chi2 > 27.9) = 0.001.
  EXPECT_LT(chi2, 27.9);
}

TEST(ReplayBuffer, SampleIntoOffsetRangeLeavesOtherColumns) {
  ReplayBuffer<float> buf(2, 1, 5);
  add_numbered(buf, 1, 5);
  TransitionBatch<float> out;
  out.resize(2, 1, 10);
  out.obs.setConstant(-7);
  out.act.setConstant(-7);
  out.next_obs.setConstant(-7);
  out.reward.setConstant(-7);
  out.done.setConstant(-7);
  Rng rng(3);
  buf.sample(rng, out, 3, 4);
  for (Index j = 0; j < 10; ++j) {
    const bool inside = j >= 3 && j < 7;
    if (inside) {
      const float k = out.reward(j);
      EXPECT_GE(k, 1.0f);
      EXPECT_LE(k, 5.0f);
      EXPECT_EQ(out.obs(1, j), k + 0.5f);
    } else {
      EXPECT_EQ(out.reward(j), -7.0f);
      EXPECT_EQ(out.done(j), -7.0f);
      EXPECT_EQ(out.obs.col(j), Vector<float>::Constant(2, -7));
      EXPECT_EQ(out.act(0, j), -7.0f);
      EXPECT_EQ(out.next_obs.col(j), Vector<float>::Constant(2, -7));
    }
  }
}

TEST(ReplayBuffer, SamplingErrors) {
  ReplayBuffer<float> buf(2, 1, 5);
  TransitionBatch<float> out;
  out.resize(2, 1, 4);
  Rng rng(1);
  try {
    buf.sample(rng, out);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_TRUE(contains(e.what(), "empty")) << e.what();
    EXPECT_EQ(e.got(), "0");
  }
  EXPECT_NO_THROW(buf.sample(rng, out, 0, 0));  // nothing asked of an empty buffer
  add_numbered(buf, 0, 2);
  try {
    buf.sample(rng, out, 2, 3);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_TRUE(contains(e.expected(), "offset + count <= 4")) << e.what();
    EXPECT_EQ(e.got(), "offset 2, count 3");
  }
  EXPECT_THROW(buf.sample(rng, out, -1, 1), InvalidArgument);
  EXPECT_THROW(buf.sample(rng, out, 0, -1), InvalidArgument);
  TransitionBatch<float> wrong;
  wrong.resize(3, 1, 4);
  try {
    buf.sample(rng, wrong);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_TRUE(contains(e.what(), "out.obs")) << e.what();
    EXPECT_EQ(e.expected(), "2x4");
    EXPECT_EQ(e.got(), "3x4");
  }
}

TEST(ReplayBuffer, WriteReadRoundTrip) {
  ReplayBuffer<float> buf(2, 1, 5);
  add_numbered(buf, 0, 7);
  BinaryWriter w;
  buf.write(w);
  w.finish();
  BinaryReader r(w.bytes(), "memory");
  r.verify_checksum();
  ReplayBuffer<float> back(2, 1, 5);
  back.read(r);
  r.expect_end();
  ASSERT_EQ(back.size(), buf.size());
  ASSERT_EQ(back.position(), buf.position());
  for (Index i = 0; i < buf.size(); ++i) {
    EXPECT_EQ(back.obs(i), buf.obs(i));
    EXPECT_EQ(back.act(i), buf.act(i));
    EXPECT_EQ(back.next_obs(i), buf.next_obs(i));
    EXPECT_EQ(back.reward(i), buf.reward(i));
    EXPECT_EQ(back.done(i), buf.done(i));
  }
  // The ring continues where it left off.
  add_numbered(buf, 7, 1);
  add_numbered(back, 7, 1);
  for (Index i = 0; i < buf.size(); ++i) EXPECT_EQ(back.reward(i), buf.reward(i));

  // A partly filled buffer, and a mismatched reader.
  ReplayBuffer<float> part(2, 1, 5);
  add_numbered(part, 0, 2);
  BinaryWriter w2;
  part.write(w2);
  w2.finish();
  BinaryReader r2(w2.bytes(), "memory");
  r2.verify_checksum();
  ReplayBuffer<float> back2(2, 1, 5);
  add_numbered(back2, 50, 5);
  back2.read(r2);
  EXPECT_EQ(back2.size(), 2);
  EXPECT_EQ(back2.position(), 2);
  expect_numbered(back2, 1, 1);

  BinaryReader r3(w2.bytes(), "memory");
  r3.verify_checksum();
  ReplayBuffer<float> other(2, 1, 6);
  add_numbered(other, 0, 1);
  try {
    other.read(r3);
    FAIL();
  } catch (const IoError& e) {
    EXPECT_EQ(e.expected(), "obs_dim 2, act_dim 1, capacity 6");
    EXPECT_EQ(e.got(), "obs_dim 2, act_dim 1, capacity 5");
  }
  EXPECT_EQ(other.size(), 1);  // unchanged on error
  BinaryReader r4(w2.bytes(), "memory");
  r4.verify_checksum();
  ReplayBuffer<double> wrong_scalar(2, 1, 5);
  EXPECT_THROW(wrong_scalar.read(r4), IoError);
}

// -------------------------------------------------------------------------- mixed sampler ----

TEST(MixedSampler, RatioIsExact) {
  ReplayBuffer<float> real(2, 1, 50), model(2, 1, 50);
  for (int k = 0; k < 50; ++k) {
    const Eigen::Vector2f o(float(k), 0.0f);
    const Eigen::Matrix<float, 1, 1> a(0.0f);
    real.add(o, a, 1.0, o, false);
    model.add(o, a, 0.0, o, false);
  }
  Rng rng(8);
  for (double f : {0.0, 0.05, 0.25, 0.5, 0.7, 1.0})
    for (Index batch : {1, 7, 100, 256}) {
      const MixedSampler<float> sampler(f);
      const Index n_real = sampler.real_count(batch);
      EXPECT_EQ(n_real, static_cast<Index>(std::llround(f * batch)));
      TransitionBatch<float> out;
      out.resize(2, 1, batch);
      sampler.sample(real, model, rng, out);
      for (Index j = 0; j < batch; ++j)
        ASSERT_EQ(out.reward(j), j < n_real ? 1.0f : 0.0f) << "f " << f << " batch " << batch;
    }
  EXPECT_EQ(MixedSampler<float>(0.05).real_count(256), 13);  // 12.8 rounds to 13
  EXPECT_EQ(MixedSampler<float>(0.5).real_count(255), 128);  // 127.5 rounds away from zero
}

TEST(MixedSampler, EmptyBufferAllowedOnlyWhenUnused) {
  ReplayBuffer<float> full(2, 1, 4), empty(2, 1, 4);
  add_numbered(full, 0, 4);
  TransitionBatch<float> out;
  out.resize(2, 1, 8);
  Rng rng(1);
  EXPECT_NO_THROW(MixedSampler<float>(1.0).sample(full, empty, rng, out));
  EXPECT_NO_THROW(MixedSampler<float>(0.0).sample(empty, full, rng, out));
  EXPECT_NO_THROW(MixedSampler<float>(0.01).sample(empty, full, rng, out));  // 0.08 rounds to 0
  try {
    MixedSampler<float>(0.5).sample(empty, full, rng, out);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_TRUE(contains(e.what(), "real buffer is empty")) << e.what();
  }
  try {
    MixedSampler<float>(0.5).sample(full, empty, rng, out);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_TRUE(contains(e.what(), "model buffer is empty")) << e.what();
  }
}

TEST(MixedSampler, FractionErrors) {
  for (double f : {-0.1, 1.5, kNaN, std::numeric_limits<double>::infinity()}) {
    try {
      MixedSampler<float> s(f);
      FAIL() << f;
    } catch (const InvalidArgument& e) {
      EXPECT_TRUE(contains(e.what(), "real_fraction")) << e.what();
      EXPECT_EQ(e.expected(), "[0, 1]");
      EXPECT_EQ(e.got(), to_text(f));
    }
  }
  EXPECT_NO_THROW(MixedSampler<float>(0.0));
  EXPECT_NO_THROW(MixedSampler<float>(1.0));
}
