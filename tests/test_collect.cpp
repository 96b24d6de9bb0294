// Dataset collection: flags at episode ends, the cut at the end, random actions in the box, the
// medium-replay buffer, and make_datasets' bookkeeping. Tiny SAC networks keep it fast.
#include <sdv/collect/d4rl_collect.hpp>
#include <sdv/envs/pendulum.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>
#include <vector>

using namespace sdv;
using sdv::data::Dataset;

namespace {

/// obs = (counter, steps). reset draws counter in {0, 1, 2}; every step adds 1 to both. The
/// episode terminates when counter reaches 5, and is truncated at 4 steps if it has not: starts
/// 1 and 2 terminate (after 4 and 3 steps), start 0 is truncated after 4.
class CounterEnv {
 public:
  Index obs_dim() const { return 2; }
  Index act_dim() const { return 1; }
  int max_episode_steps() const { return 4; }
  std::string name() const { return "counter"; }
  envs::ReferenceReturns reference_returns() const { return {0.0, 4.0}; }
  void reset(Rng& rng, Eigen::VectorXd& obs) {
    counter_ = static_cast<int>(rng.uniform_index(3));
    steps_ = 0;
    observe(obs);
  }
  envs::StepResult step(const Eigen::VectorXd& action, Eigen::VectorXd& next_obs) {
    envs::validate_action(action, 1, "CounterEnv::step");
    ++counter_;
    ++steps_;
    observe(next_obs);
    const bool terminated = counter_ >= 5;
    return {1.0, terminated, !terminated && steps_ >= max_episode_steps()};
  }

 private:
  void observe(Eigen::VectorXd& obs) const {
    obs.resize(2);
    obs << counter_, steps_;
  }
  int counter_ = 0, steps_ = 0;
};
static_assert(envs::check_environment<CounterEnv>());

auto constant_policy(double a) {
  return [a](const Eigen::VectorXd&, Eigen::VectorXd& action) { action.setConstant(1, a); };
}

/// Small enough that the SAC runs below take well under a second each.
data::CollectConfig tiny_config() {
  data::CollectConfig c;
  c.n_steps = 500;
  c.sac.actor_width = c.sac.critic_width = 16;
  c.sac.batch_size = 32;
  c.max_train_steps = 600;
  c.online.start_steps = 100;
  c.online.eval_every = 200;
  c.online.eval_episodes = 1;
  c.behavior_episodes = 2;
  c.progress_every = 100;
  c.seed = 7;
  return c;
}

int count(const std::vector<std::uint8_t>& flags) {
  int n = 0;
  for (auto f : flags) n += f;
  return n;
}

}  // namespace

TEST(CollectPolicy, PendulumHasTimeoutsAtEpisodeEndsAndNoTerminals) {
  Rng rng(1), act_rng(2);
  const Index n = 450;  // two full episodes and a cut one
  const Dataset d = data::collect_policy(
      envs::Pendulum(), [&](const Eigen::VectorXd&, Eigen::VectorXd& a) { a.setConstant(1, act_rng.uniform(-1, 1)); },
      n, rng, "test");
  ASSERT_EQ(d.size(), n);
  EXPECT_EQ(count(d.terminals), 0);
  for (Index i = 0; i < n; ++i)
    EXPECT_EQ(d.timeouts[std::size_t(i)], (i == 199 || i == 399 || i == 449) ? 1 : 0) << "transition " << i;
  const auto eps = data::episodes(d);
  ASSERT_EQ(eps.size(), 3u);
  EXPECT_EQ(eps[0], (std::pair<Index, Index>{0, 200}));
  EXPECT_EQ(eps[2], (std::pair<Index, Index>{400, 450}));
  // Within an episode each step starts where the last one ended.
  for (Index i = 0; i + 1 < n; ++i)
    if (!d.timeouts[std::size_t(i)]) {
      EXPECT_EQ(d.next_observations.col(i), d.observations.col(i + 1));
    }
  EXPECT_EQ(d.metadata.env, "pendulum");
  EXPECT_EQ(d.metadata.kind, "test");
  EXPECT_TRUE(std::isnan(d.metadata.behavior_score));
}

TEST(CollectPolicy, TerminalsWhereTheEnvTerminatesTimeoutsWhereItTruncates) {
  Rng rng(3);
  const Index n = 300;
  const Dataset d = data::collect_policy(CounterEnv(), constant_policy(0.5), n, rng, "test");
  ASSERT_EQ(d.size(), n);
  int terminals = 0, truncations = 0;
  for (Index i = 0; i < n; ++i) {
    const auto k = std::size_t(i);
    const bool terminal = d.next_observations(0, i) >= 5;
    const bool truncated = !terminal && d.next_observations(1, i) >= 4;
    EXPECT_EQ(d.terminals[k], terminal ? 1 : 0) << "transition " << i;
    EXPECT_EQ(d.timeouts[k], (truncated || (i + 1 == n && !terminal)) ? 1 : 0) << "transition " << i;
    EXPECT_FALSE(d.terminals[k] && d.timeouts[k]);
    // After an episode end the next transition starts from a reset (steps = 0).
    if (i + 1 < n && (terminal || truncated)) {
      EXPECT_EQ(d.observations(1, i + 1), 0.0);
    }
    terminals += terminal;
    truncations += truncated;
  }
  // Both ends happen often in 300 steps (each start has probability 1/3).
  EXPECT_GT(terminals, 20);
  EXPECT_GT(truncations, 10);
}

TEST(CollectPolicy, CutAtTheEndIsATimeoutUnlessTerminal) {
  {
    Rng rng(4);
    const Dataset d = data::collect_policy(envs::Pendulum(), constant_policy(0.0), 7, rng, "cut");
    EXPECT_EQ(d.timeouts.back(), 1);
    EXPECT_EQ(d.terminals.back(), 0);
    EXPECT_EQ(count(d.timeouts), 1);
  }
  // Stop exactly on a terminal step: it stays a terminal and is not also a timeout.
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    Rng rng(seed);
    const Dataset full = data::collect_policy(CounterEnv(), constant_policy(0.0), 20, rng, "t");
    for (Index i = 0; i < full.size(); ++i) {
      if (!full.terminals[std::size_t(i)]) continue;
      Rng again(seed);
      const Dataset cut = data::collect_policy(CounterEnv(), constant_policy(0.0), i + 1, again, "t");
      EXPECT_EQ(cut.terminals.back(), 1);
      EXPECT_EQ(cut.timeouts.back(), 0);
      return;
    }
  }
  FAIL() << "no terminal step found";
}

TEST(CollectPolicy, ClipsActionsAndRejectsBadInput) {
  Rng rng(5);
  const Dataset d = data::collect_policy(envs::Pendulum(), constant_policy(3.0), 5, rng, "clip");
  EXPECT_EQ(d.actions.maxCoeff(), 1.0);
  EXPECT_THROW(data::collect_policy(envs::Pendulum(), constant_policy(0.0), 0, rng, "x"), InvalidArgument);
  auto wrong_size = [](const Eigen::VectorXd&, Eigen::VectorXd& a) { a.setZero(2); };
  EXPECT_THROW(data::collect_policy(envs::Pendulum(), wrong_size, 5, rng, "x"), InvalidArgument);
  auto nan = [](const Eigen::VectorXd&, Eigen::VectorXd& a) { a.setConstant(1, std::nan("")); };
  EXPECT_THROW(data::collect_policy(envs::Pendulum(), nan, 5, rng, "x"), InvalidArgument);
}

TEST(CollectRandom, ActionsInTheBoxAndSpreadOut) {
  const auto cfg = tiny_config();
  const Dataset d = data::collect_random(envs::Pendulum(), cfg, 11);
  ASSERT_EQ(d.size(), cfg.n_steps);
  EXPECT_LE(d.actions.cwiseAbs().maxCoeff(), 1.0);
  // A stochastic policy, not a constant: the actions cover much of [-1, 1].
  EXPECT_LT(d.actions.minCoeff(), -0.5);
  EXPECT_GT(d.actions.maxCoeff(), 0.5);
  EXPECT_EQ(d.metadata.kind, "random");
  EXPECT_EQ(d.metadata.env, "pendulum");
  EXPECT_EQ(d.metadata.seed, cfg.seed);
  EXPECT_TRUE(std::isfinite(d.metadata.behavior_score));
  EXPECT_LT(d.metadata.behavior_score, 50.0);
  // The same seed gives the same data; another seed does not.
  EXPECT_EQ(data::collect_random(envs::Pendulum(), cfg, 11).actions, d.actions);
  EXPECT_NE(data::collect_random(envs::Pendulum(), cfg, 12).actions, d.actions);
}

TEST(CollectTrained, ReplayHoldsEveryTrainingStepUpToTheCap) {
  auto cfg = tiny_config();
  std::vector<data::CollectEvent> events;
  const auto t = data::collect_trained(envs::Pendulum(), 1e9, "medium", cfg, 21,
                                       [&](const data::CollectEvent& e) { events.push_back(e); });
  EXPECT_FALSE(t.reached_target);
  EXPECT_EQ(t.train_steps, cfg.max_train_steps);
  EXPECT_EQ(t.replay.size(), t.train_steps);
  EXPECT_EQ(t.replay.metadata.kind, "medium-replay");
  EXPECT_EQ(t.data.size(), cfg.n_steps);
  EXPECT_EQ(t.data.metadata.kind, "medium");
  EXPECT_TRUE(std::isfinite(t.data.metadata.behavior_score));
  EXPECT_TRUE(std::isfinite(t.replay.metadata.behavior_score));
  // Pendulum never terminates: timeouts at each 200th step, the last being the cap too.
  EXPECT_EQ(count(t.replay.terminals), 0);
  for (Index i = 0; i < t.replay.size(); ++i)
    EXPECT_EQ(t.replay.timeouts[std::size_t(i)], (i + 1) % 200 == 0 ? 1 : 0) << "transition " << i;
  // The buffer is in insertion order: transitions chain within an episode (float storage).
  for (Index i = 0; i + 1 < t.replay.size(); ++i)
    if (!t.replay.timeouts[std::size_t(i)]) {
      EXPECT_LT((t.replay.next_observations.col(i) - t.replay.observations.col(i + 1)).norm(), 1e-6);
    }
  EXPECT_NO_THROW(data::validate(t.replay, "test"));
  // Events: one per evaluation (200, 400, 600), the last one done; then collection progress.
  int train_events = 0;
  for (const auto& e : events) train_events += e.phase == data::CollectEvent::Phase::Train;
  ASSERT_EQ(train_events, 3);
  EXPECT_TRUE(events[2].done);
  EXPECT_EQ(events[2].step, 600);
  EXPECT_EQ(events.back().phase, data::CollectEvent::Phase::Collect);
  EXPECT_EQ(events.back().step, cfg.n_steps);
  EXPECT_TRUE(events.back().done);
}

TEST(CollectTrained, StopsAtTheFirstEvaluationThatReachesTheTarget) {
  auto cfg = tiny_config();
  const auto t = data::collect_trained(envs::Pendulum(), -1e9, "medium", cfg, 22);
  EXPECT_TRUE(t.reached_target);
  EXPECT_EQ(t.train_steps, cfg.online.eval_every);
  EXPECT_EQ(t.replay.size(), cfg.online.eval_every);
  EXPECT_EQ(t.replay.timeouts.back(), 1);
}

TEST(CollectTrained, WithABandTheStochasticPolicyIsJudgedAndTheDataRecordTheirLevel) {
  auto cfg = tiny_config();
  cfg.target_band = 1e9;  // any stochastic score is in the band: stops at the first evaluation
  cfg.confirm_episodes = 1;
  const auto t = data::collect_trained(envs::Pendulum(), 12.0, "medium", cfg, 24);
  EXPECT_TRUE(t.reached_target);
  EXPECT_EQ(t.train_steps, cfg.online.eval_every);
  EXPECT_TRUE(std::isfinite(t.stochastic_score));
  EXPECT_EQ(t.data.metadata.target_score, 12.0);
  const double level = envs::normalized_score(data::mean_complete_episode_return(t.data),
                                              envs::Pendulum().reference_returns());
  EXPECT_EQ(t.data.metadata.data_score, level);
  EXPECT_TRUE(std::isfinite(t.replay.metadata.data_score));
}

TEST(CollectTrained, JudgingTheStochasticPolicyDoesNotChangeWhatTrainingSees) {
  // A band nothing reaches runs to the cap; its replay must be the one of the plain run.
  auto cfg = tiny_config();
  const auto plain = data::collect_trained(envs::Pendulum(), 1e9, "medium", cfg, 25);
  cfg.target_band = 1e-12;
  const auto banded = data::collect_trained(envs::Pendulum(), 1e9, "medium", cfg, 25);
  EXPECT_FALSE(banded.reached_target);
  EXPECT_EQ(banded.train_steps, cfg.max_train_steps);
  EXPECT_EQ(banded.replay.observations, plain.replay.observations);
  EXPECT_EQ(banded.replay.actions, plain.replay.actions);
  EXPECT_TRUE(std::isfinite(banded.stochastic_score));
  EXPECT_THROW(([&] { auto c = tiny_config(); c.target_band = -1; c.validate(); })(), InvalidArgument);
  EXPECT_THROW(([&] { auto c = tiny_config(); c.confirm_episodes = 0; c.validate(); })(), InvalidArgument);
}

TEST(CollectTrained, FallbackTakesTheNearestPolicyAndTheReplayUpToIt) {
  // A band nothing hits, a tolerance everything meets: every judged evaluation competes to be the
  // nearest; after 2 without a nearer one training stops, and the data come from the nearest.
  auto cfg = tiny_config();
  cfg.target_band = 1e-12;
  cfg.confirm_episodes = 1;
  const auto plain = data::collect_trained(envs::Pendulum(), 1e9, "medium", cfg, 26);
  cfg.fallback_tolerance = 1e12;
  cfg.fallback_patience = 2;
  const double target = 20.0;
  std::vector<data::CollectEvent> events;
  const auto t = data::collect_trained(envs::Pendulum(), target, "medium", cfg, 26,
                                       [&](const data::CollectEvent& e) { events.push_back(e); });
  ASSERT_TRUE(t.reached_target);
  ASSERT_TRUE(t.fallback);
  // The observer hears of it: one fallback event, at the nearest policy's step, confirmed.
  int fallback_events = 0;
  for (const auto& e : events)
    if (e.fallback) {
      ++fallback_events;
      EXPECT_TRUE(e.confirmed);
      EXPECT_EQ(e.step, t.fallback_from);
      EXPECT_EQ(e.score, t.stochastic_score);
    }
  EXPECT_EQ(fallback_events, 1);
  EXPECT_GT(t.fallback_from, 0);
  EXPECT_LE(t.fallback_from, t.train_steps);
  EXPECT_EQ(t.fallback_from % cfg.online.eval_every, 0);
  EXPECT_EQ(t.replay.size(), t.fallback_from);
  EXPECT_EQ(t.replay.timeouts.back(), 1);
  // Training is the plain run's: the replay is its first fallback_from transitions.
  EXPECT_EQ(t.replay.actions, plain.replay.actions.leftCols(t.fallback_from));
  EXPECT_EQ(t.data.size(), cfg.n_steps);
  EXPECT_NO_THROW(data::validate(t.replay, "test"));
  // Off by default: the run goes to the cap as before.
  EXPECT_EQ(data::CollectConfig{}.fallback_patience, 0);
  EXPECT_THROW(([&] { auto c = tiny_config(); c.fallback_patience = -1; c.validate(); })(), InvalidArgument);
}

TEST(DefaultCollectConfig, MujocoMediumTargetsAreD4rlV2DataLevels) {
  EXPECT_EQ(data::default_collect_config("hopper").medium_target, 44.3);
  EXPECT_EQ(data::default_collect_config("walker2d").medium_target, 62.1);
  EXPECT_EQ(data::default_collect_config("halfcheetah").medium_target, 40.7);
  EXPECT_GT(data::default_collect_config("hopper").target_band, 0);
  EXPECT_EQ(data::default_collect_config("pendulum").target_band, 0);  // quickstart data unchanged
}

// The D4RL v2 levels are the normalised mean returns of D4RL's files (Decision Transformer's loader
// prints the raw means; D4RL's infos.py holds the random and expert reference returns): recomputed
// here by hand from those raw figures, so a mistyped constant fails.
TEST(DefaultCollectConfig, D4rlV2LevelsAreTheFilesNormalisedMeanReturns) {
  struct Row { const char* env; double random, expert, medium_return, replay_return; };
  const Row rows[] = {{"hopper", -20.272305, 3234.3, 1422.06, 467.30},
                      {"walker2d", 1.629008, 4592.3, 2852.09, 682.70},
                      {"halfcheetah", -280.178953, 12135.0, 4770.33, 3093.29}};
  for (const Row& r : rows) {
    const envs::ReferenceReturns ref{r.random, r.expert};
    EXPECT_NEAR(data::d4rl_v2_medium_score(r.env), envs::normalized_score(r.medium_return, ref), 0.05) << r.env;
    EXPECT_NEAR(data::d4rl_v2_medium_replay_score(r.env), envs::normalized_score(r.replay_return, ref), 0.05)
        << r.env;
  }
  EXPECT_TRUE(std::isnan(data::d4rl_v2_medium_replay_score("pendulum")));
}

TEST(CollectTrained, ReplayKeepsTerminalsAndTruncations) {
  auto cfg = tiny_config();
  cfg.max_train_steps = 300;
  cfg.n_steps = 50;
  const auto t = data::collect_trained(CounterEnv(), 1e9, "medium", cfg, 23);
  ASSERT_EQ(t.replay.size(), 300);
  int terminals = 0, truncations = 0;
  for (Index i = 0; i < t.replay.size(); ++i) {
    const auto k = std::size_t(i);
    const bool terminal = t.replay.next_observations(0, i) >= 5;
    const bool truncated = !terminal && t.replay.next_observations(1, i) >= 4;
    EXPECT_EQ(t.replay.terminals[k], terminal ? 1 : 0) << "transition " << i;
    EXPECT_EQ(t.replay.timeouts[k], (truncated || (i + 1 == 300 && !terminal)) ? 1 : 0) << "transition " << i;
    terminals += terminal;
    truncations += truncated;
  }
  EXPECT_GT(terminals, 0);
  EXPECT_GT(truncations, 0);
}

TEST(MakeDatasets, EachKindOnceInTheOrderAskedAndMediumTrainedOnce) {
  auto cfg = tiny_config();
  cfg.max_train_steps = 400;
  std::map<std::string, int> trainings;
  const auto ds = data::make_datasets(envs::Pendulum(), {"medium-expert", "random", "medium-replay", "medium", "random"},
                                      cfg, [&](const data::CollectEvent& e) {
                                        if (e.phase == data::CollectEvent::Phase::Train && e.done) ++trainings[e.kind];
                                      });
  ASSERT_EQ(ds.size(), 4u);
  EXPECT_EQ(ds[0].metadata.kind, "medium-expert");
  EXPECT_EQ(ds[1].metadata.kind, "random");
  EXPECT_EQ(ds[2].metadata.kind, "medium-replay");
  EXPECT_EQ(ds[3].metadata.kind, "medium");
  EXPECT_EQ(trainings["medium"], 1);
  EXPECT_EQ(trainings["expert"], 1);
  // medium-expert is medium followed by expert, half and half, with a timeout at the seam.
  EXPECT_EQ(ds[0].size(), 2 * cfg.n_steps);
  EXPECT_EQ(ds[0].observations.leftCols(cfg.n_steps), ds[3].observations);
  EXPECT_EQ(ds[0].timeouts[std::size_t(cfg.n_steps - 1)], 1);
  for (const auto& d : ds) {
    EXPECT_EQ(d.metadata.seed, cfg.seed);
    EXPECT_EQ(d.metadata.env, "pendulum");
    EXPECT_NO_THROW(data::validate(d, d.metadata.kind));
  }
  // The random dataset does not depend on what else was made.
  const auto alone = data::make_datasets(envs::Pendulum(), {"random"}, cfg);
  EXPECT_EQ(alone[0].actions, ds[1].actions);
  // A lone medium-replay skips collecting medium, and is the same buffer.
  int collected = 0;
  const auto replay = data::make_datasets(envs::Pendulum(), {"medium-replay"}, cfg, [&](const data::CollectEvent& e) {
    if (e.phase != data::CollectEvent::Phase::Train) ++collected;
  });
  ASSERT_EQ(replay.size(), 1u);
  EXPECT_EQ(collected, 0);
  EXPECT_EQ(replay[0].observations, ds[2].observations);
  EXPECT_EQ(replay[0].actions, ds[2].actions);
  const double b0 = replay[0].metadata.behavior_score, b1 = ds[2].metadata.behavior_score;
  EXPECT_TRUE(b0 == b1 || (std::isnan(b0) && std::isnan(b1))) << b0 << " vs " << b1;
  EXPECT_THROW(data::make_datasets(envs::Pendulum(), {"mediun"}, cfg), InvalidArgument);
}
