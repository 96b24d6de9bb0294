// Dataset validation, episodes, normaliser, reward scale, and the D4RL HDF5 loader and writer.
// The no-allocation checks need Eigen's runtime guard, which is an eigen_assert: keep asserts on.
#undef NDEBUG
#define EIGEN_RUNTIME_NO_MALLOC
#include <sdv/data/checksum.hpp>
#include <sdv/data/d4rl_hdf5.hpp>
#include <sdv/data/dataset.hpp>
#include <sdv/data/normalizer.hpp>

#include "temp_dir.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <string>
#include <vector>

using namespace sdv;
using namespace sdv::data;

namespace {

struct NoMalloc {
  NoMalloc() { Eigen::internal::set_is_malloc_allowed(false); }
  ~NoMalloc() { Eigen::internal::set_is_malloc_allowed(true); }
};

/// n transitions of one continuing episode: obs_t = (t, -t / 2), next_obs_t = obs_{t+1}.
Dataset chain(Index n) {
  Dataset d;
  d.observations.resize(2, n);
  d.next_observations.resize(2, n);
  d.actions.resize(1, n);
  d.rewards.resize(n);
  for (Index t = 0; t < n; ++t) {
    d.observations.col(t) << double(t), -0.5 * double(t);
    d.next_observations.col(t) << double(t + 1), -0.5 * double(t + 1);
    d.actions(0, t) = 0.25 * double(t % 5) - 0.5;
    d.rewards(t) = 1.0;
  }
  d.terminals.assign(static_cast<std::size_t>(n), 0);
  d.timeouts.assign(static_cast<std::size_t>(n), 0);
  return d;
}

/// Runs f, expects an exception of type E, and returns its message.
template <class E>
std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type: " << e.what();
    return {};
  }
  ADD_FAILURE() << "no exception thrown";
  return {};
}

#define EXPECT_HAS(msg, part) EXPECT_NE((msg).find(part), std::string::npos) << "message: " << (msg)

}  // namespace

// --- validation --------------------------------------------------------------------------------

TEST(DatasetValidate, AcceptsGoodData) {
  const Dataset d = chain(6);
  EXPECT_NO_THROW(validate(d, "test"));
  EXPECT_EQ(d.size(), 6);
  EXPECT_EQ(d.obs_dim(), 2);
  EXPECT_EQ(d.act_dim(), 1);
}

TEST(DatasetValidate, Empty) {
  const std::string m = message_of<InvalidArgument>([] { validate(Dataset{}, "here"); });
  EXPECT_HAS(m, "here");
  EXPECT_HAS(m, "empty");
}

TEST(DatasetValidate, MismatchedLengthsNameFieldsAndLengths) {
  struct Case {
    const char* field;
    std::function<void(Dataset&)> breaks;
  };
  const std::vector<Case> cases = {
      {"actions", [](Dataset& d) { d.actions.conservativeResize(Eigen::NoChange, 4); }},
      {"next_observations", [](Dataset& d) { d.next_observations.conservativeResize(Eigen::NoChange, 4); }},
      {"rewards", [](Dataset& d) { d.rewards.conservativeResize(4); }},
      {"terminals", [](Dataset& d) { d.terminals.resize(4); }},
      {"timeouts", [](Dataset& d) { d.timeouts.resize(7); }},
  };
  for (const auto& c : cases) {
    Dataset d = chain(6);
    c.breaks(d);
    const std::string m = message_of<InvalidArgument>([&] { validate(d, "here"); });
    EXPECT_HAS(m, "mismatched lengths");
    EXPECT_HAS(m, "observations has 6");
    EXPECT_HAS(m, std::string(c.field) + " has " + (std::string(c.field) == "timeouts" ? "7" : "4"));
  }
}

TEST(DatasetValidate, NextObservationDimension) {
  Dataset d = chain(6);
  d.next_observations.conservativeResize(3, Eigen::NoChange);
  const std::string m = message_of<InvalidArgument>([&] { validate(d, "here"); });
  EXPECT_HAS(m, "next_observations");
  EXPECT_HAS(m, "2 rows");
  EXPECT_HAS(m, "got 3 rows");
}

TEST(DatasetValidate, NonFiniteNamesFieldRowTransitionValue) {
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  {
    Dataset d = chain(6);
    d.observations(1, 3) = nan;
    d.observations(0, 5) = nan;  // only the first is reported
    const std::string m = message_of<InvalidArgument>([&] { validate(d, "here"); });
    EXPECT_HAS(m, "non-finite value in observations at row 1 of transition 3");
    EXPECT_HAS(m, "nan");
  }
  {
    Dataset d = chain(6);
    d.actions(0, 2) = inf;
    EXPECT_HAS(message_of<InvalidArgument>([&] { validate(d, "here"); }),
               "non-finite value in actions at row 0 of transition 2");
  }
  {
    Dataset d = chain(6);
    d.next_observations(0, 4) = -inf;
    const std::string m = message_of<InvalidArgument>([&] { validate(d, "here"); });
    EXPECT_HAS(m, "next_observations at row 0 of transition 4");
    EXPECT_HAS(m, "-inf");
  }
  {
    Dataset d = chain(6);
    d.rewards(5) = nan;
    EXPECT_HAS(message_of<InvalidArgument>([&] { validate(d, "here"); }), "rewards at row 0 of transition 5");
  }
}

TEST(DatasetValidate, ActionBound) {
  Dataset d = chain(6);
  d.actions(0, 4) = 1.0 + 1e-7;  // float32 rounding of a saturated action: allowed
  EXPECT_NO_THROW(validate(d, "here"));
  d.actions(0, 4) = -1.5;
  const std::string m = message_of<InvalidArgument>([&] { validate(d, "here"); });
  EXPECT_HAS(m, "action outside [-1, 1] at row 0 of transition 4");
  EXPECT_HAS(m, "-1.5");
  EXPECT_NO_THROW(validate(d, "here", 2.0));
  EXPECT_NO_THROW(validate(d, "here", std::numeric_limits<double>::infinity()));
  EXPECT_THROW(validate(d, "here", 0.0), InvalidArgument);
}

TEST(DatasetValidate, FlagsAreZeroOrOne) {
  Dataset d = chain(6);
  d.terminals[2] = 3;
  const std::string m = message_of<InvalidArgument>([&] { validate(d, "here"); });
  EXPECT_HAS(m, "terminals flag of transition 2");
}

TEST(Dataset, TimeoutIsNeverDone) {
  Dataset d = chain(4);
  d.terminals[1] = 1;
  d.timeouts[2] = 1;
  EXPECT_FALSE(d.done(0));
  EXPECT_TRUE(d.done(1));
  EXPECT_FALSE(d.done(2));
}

// --- episodes ----------------------------------------------------------------------------------

TEST(Episodes, SplitAtTerminalTimeoutSeamAndEnd) {
  Dataset d = chain(10);
  d.terminals[2] = 1;  // [0, 3)
  d.timeouts[4] = 1;   // [3, 5)
  // A seam without flags: transition 7 does not start where transition 6 ended.
  d.next_observations(1, 6) += 1e-3;  // [5, 7)
  // Within 1e-6: float32 noise, not a seam.
  d.next_observations(0, 8) += 1e-8;
  const auto eps = episodes(d);
  const std::vector<std::pair<Index, Index>> want = {{0, 3}, {3, 5}, {5, 7}, {7, 10}};
  EXPECT_EQ(eps, want);
  for (Index t = 0; t < 10; ++t) d.rewards(t) = double(t);
  const auto ret = episode_returns(d);
  ASSERT_EQ(ret.size(), 4u);
  EXPECT_DOUBLE_EQ(ret[0], 0 + 1 + 2);
  EXPECT_DOUBLE_EQ(ret[1], 3 + 4);
  EXPECT_DOUBLE_EQ(ret[2], 5 + 6);
  EXPECT_DOUBLE_EQ(ret[3], 7 + 8 + 9);
}

TEST(Episodes, MeanCompleteEpisodeReturnLeavesOutTheCutLastEpisode) {
  Dataset d = chain(7);  // rewards 1 each
  d.rewards << 1, 2, 3, 4, 5, 6, 7;
  d.terminals[1] = 1;  // episodes [0,2) return 3, [2,5) return 12, [5,7) return 13 (cut)
  d.timeouts[4] = 1;
  EXPECT_DOUBLE_EQ(mean_complete_episode_return(d), 7.5);
  Dataset one = chain(3);  // one episode: it is all there is
  EXPECT_DOUBLE_EQ(mean_complete_episode_return(one), 3.0);
  EXPECT_TRUE(std::isnan(mean_complete_episode_return(Dataset{})));
}

TEST(Episodes, ReturnStatsCoverTheEpisodesTheMeanAverages) {
  Dataset d = chain(9);
  d.rewards << 1, 2, 3, 4, 5, 6, 7, 8, 9;
  d.terminals[1] = 1;  // episodes [0,2) return 3, [2,5) return 12, [5,6) return 6, [6,9) 24 (cut)
  d.timeouts[4] = 1;
  d.terminals[5] = 1;
  const EpisodeReturnStats st = complete_episode_return_stats(d);
  EXPECT_EQ(st.count, 3u);
  EXPECT_DOUBLE_EQ(st.mean, 7.0);  // (3 + 12 + 6) / 3
  EXPECT_DOUBLE_EQ(st.stddev, std::sqrt((16.0 + 25.0 + 1.0) / 3.0));
  EXPECT_DOUBLE_EQ(st.min, 3.0);
  EXPECT_DOUBLE_EQ(st.max, 12.0);
  EXPECT_DOUBLE_EQ(mean_complete_episode_return(d), st.mean);
  const EpisodeReturnStats one = complete_episode_return_stats(chain(3));  // one episode: it is all there is
  EXPECT_EQ(one.count, 1u);
  EXPECT_DOUBLE_EQ(one.stddev, 0.0);
  EXPECT_DOUBLE_EQ(one.min, 3.0);
  const EpisodeReturnStats none = complete_episode_return_stats(Dataset{});
  EXPECT_EQ(none.count, 0u);
  EXPECT_TRUE(std::isnan(none.mean) && std::isnan(none.stddev) && std::isnan(none.min) && std::isnan(none.max));
}

TEST(Episodes, MismatchedLengthsThrow) {
  Dataset d = chain(5);
  d.timeouts.resize(3);
  EXPECT_THROW(episodes(d), InvalidArgument);
}

// --- normaliser --------------------------------------------------------------------------------

TEST(Normalizer, HandExample) {
  Eigen::MatrixXd x(2, 4);
  x << 1, 2, 3, 4,   // mean 2.5, population variance 1.25
      5, 5, 5, 5;    // constant: std 0 + 1e-3
  const auto n = Normalizer<double>::fit(x);
  EXPECT_DOUBLE_EQ(n.mean()(0), 2.5);
  EXPECT_DOUBLE_EQ(n.mean()(1), 5.0);
  EXPECT_DOUBLE_EQ(n.stddev()(0), std::sqrt(1.25) + 1e-3);
  EXPECT_DOUBLE_EQ(n.stddev()(1), 1e-3);
  Eigen::MatrixXd y(2, 2);
  y << 4, 1,
      5, 6;
  const Eigen::MatrixXd y0 = y;
  n.normalize(y);
  EXPECT_NEAR(y(0, 0), 1.5 / (std::sqrt(1.25) + 1e-3), 1e-12);
  EXPECT_NEAR(y(0, 1), -1.5 / (std::sqrt(1.25) + 1e-3), 1e-12);
  EXPECT_NEAR(y(1, 0), 0.0, 1e-12);
  EXPECT_NEAR(y(1, 1), 1000.0, 1e-9);
  n.denormalize(y);
  EXPECT_LT((y - y0).cwiseAbs().maxCoeff(), 1e-12);
  // Blocks (temporaries) work too.
  n.normalize(y.rightCols(1));
  EXPECT_NEAR(y(1, 1), 1000.0, 1e-9);
  EXPECT_NEAR(y(1, 0), 5.0, 0.0);
}

TEST(Normalizer, FitsOnDatasetObservationsInFloat) {
  const Dataset d = chain(5);  // obs row 0: 0..4, row 1: 0..-2
  const auto n = Normalizer<float>::fit(d);
  EXPECT_FLOAT_EQ(n.mean()(0), 2.0f);
  EXPECT_FLOAT_EQ(n.mean()(1), -1.0f);
  EXPECT_FLOAT_EQ(n.stddev()(0), float(std::sqrt(2.0) + 1e-3));
  EXPECT_FLOAT_EQ(n.stddev()(1), float(std::sqrt(0.5) + 1e-3));
}

TEST(Normalizer, ErrorsAndSerialisation) {
  Eigen::MatrixXd x = Eigen::MatrixXd::Random(3, 10);
  const auto n = Normalizer<double>::fit(x);
  Eigen::MatrixXd wrong(2, 4);
  EXPECT_THROW(n.normalize(wrong), InvalidArgument);
  EXPECT_THROW(n.denormalize(wrong), InvalidArgument);
  EXPECT_THROW(Normalizer<double>::fit(Eigen::MatrixXd(3, 0)), InvalidArgument);
  x(1, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(Normalizer<double>::fit(x), InvalidArgument);

  BinaryWriter w;
  n.write(w);
  w.finish();
  {
    BinaryReader r(w.bytes(), "norm.bin");
    r.verify_checksum();
    Normalizer<double> m;
    m.read(r);
    r.expect_end();
    EXPECT_TRUE(m == n);
  }
  {  // a normaliser of another dimension in the file
    BinaryReader r(w.bytes(), "norm.bin");
    r.verify_checksum();
    Normalizer<double> m(5);
    const std::string msg = message_of<IoError>([&] { m.read(r); });
    EXPECT_HAS(msg, "norm.bin");
    EXPECT_HAS(msg, "normalizer.mean");
  }
  {  // another scalar type
    BinaryReader r(w.bytes(), "norm.bin");
    r.verify_checksum();
    Normalizer<float> m;
    EXPECT_THROW(m.read(r), IoError);
  }
  {  // truncated
    BinaryReader r(w.bytes().substr(0, 30), "norm.bin");
    Normalizer<double> m;
    EXPECT_THROW(m.read(r), IoError);
  }
}

TEST(Normalizer, ApplyAllocatesNothing) {
  const auto n = Normalizer<float>::fit(Eigen::MatrixXf::Random(11, 50));
  Eigen::MatrixXf batch = Eigen::MatrixXf::Random(11, 256);
  const Eigen::MatrixXf orig = batch;
  Eigen::VectorXf r = Eigen::VectorXf::Random(256);
  const RewardScale rs{250.0, 0.5};
  {
    NoMalloc guard;
    n.normalize(batch);
    n.denormalize(batch);
    n.normalize(batch.middleCols(3, 10));
    n.denormalize(batch.middleCols(3, 10));
    rs.apply(r);
    rs.invert(r);
  }
  EXPECT_LT((batch - orig).cwiseAbs().maxCoeff(), 1e-4f);
}

TEST(NoMallocGuard, IsActive) {
  NoMalloc guard;
  EXPECT_DEATH({ Eigen::MatrixXf m(100, 100); m.setZero(); }, "");
}

// --- reward scale ------------------------------------------------------------------------------

TEST(RewardScale, IqlHandExample) {
  Dataset d = chain(5);
  d.rewards << 1, 2, 3, 3, 4;
  d.terminals[2] = 1;  // episodes [0, 3): return 6, [3, 5): return 7
  d.timeouts[3] = 1;   // [3, 4): 3, [4, 5): 4  -> returns {6, 3, 4}, range 3
  const RewardScale s = fit_iql_reward_scale(d);
  EXPECT_DOUBLE_EQ(s.scale, 1000.0 / 3.0);
  EXPECT_DOUBLE_EQ(s.shift, 0.0);
  EXPECT_DOUBLE_EQ(s.apply(3.0), 1000.0);
  EXPECT_DOUBLE_EQ(s.invert(1000.0), 3.0);
  s.apply(d);
  EXPECT_NEAR(d.rewards(4), 4000.0 / 3.0, 1e-9);
  const auto ret = episode_returns(d);
  EXPECT_NEAR(*std::max_element(ret.begin(), ret.end()) - *std::min_element(ret.begin(), ret.end()), 1000.0, 1e-9);
  s.invert(d);
  EXPECT_NEAR(d.rewards(4), 4.0, 1e-12);

  BinaryWriter w;
  s.write(w);
  BinaryReader r(w.bytes(), "rs.bin");
  RewardScale back;
  back.read(r);
  EXPECT_TRUE(back == s);
  BinaryWriter bad;
  RewardScale{0.0, 0.0}.write(bad);
  BinaryReader rb(bad.bytes(), "rs.bin");
  EXPECT_THROW(back.read(rb), IoError);
}

TEST(RewardScale, EqualReturnsThrow) {
  Dataset d = chain(4);  // one episode
  EXPECT_HAS(message_of<InvalidArgument>([&] { fit_iql_reward_scale(d); }), "all episode returns are equal");
  d.terminals[1] = 1;  // two episodes, both return 2
  EXPECT_THROW(fit_iql_reward_scale(d), InvalidArgument);
  EXPECT_THROW(fit_iql_reward_scale(Dataset{}), InvalidArgument);
}

// --- HDF5 --------------------------------------------------------------------------------------
#if defined(SDV_WITH_HDF5)

namespace {

namespace fs = std::filesystem;

using sdv::tests::TempDir;

/// How a raw D4RL-style test file deviates from a good one.
enum class Flaw { None, MissingActions, ObservationsRank1, RewardsShort, NanObservation, StringObservations,
                  TerminalIsTwo };

constexpr int kRows = 10, kObs = 3, kAct = 2;

/// Writes a file the way D4RL's are laid out, with the raw HDF5 C API: float64 arrays, uint8
/// flags, a terminal at row 3, a timeout at row 6, no next_observations, infos/qpos and metadata.
void write_raw_d4rl(const std::string& path, Flaw flaw = Flaw::None) {
  using h5::Handle;
  Handle f(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
  ASSERT_TRUE(f);
  auto put = [&](hid_t loc, const char* key, hid_t type, std::vector<hsize_t> dims, const void* data) {
    Handle s(H5Screate_simple(int(dims.size()), dims.data(), nullptr), H5Sclose);
    Handle d(H5Dcreate2(loc, key, type, s.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
    ASSERT_TRUE(d);
    ASSERT_GE(H5Dwrite(d.get(), type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), 0);
  };
  // Row-major N x obs: observation of row i is (i, 10 i, -i).
  std::vector<double> obs(kRows * kObs), act(kRows * kAct), rew(kRows), qpos(kRows * 4, 0.5);
  for (int i = 0; i < kRows; ++i) {
    obs[i * kObs + 0] = i;
    obs[i * kObs + 1] = 10.0 * i;
    obs[i * kObs + 2] = -i;
    act[i * kAct + 0] = 0.125 * i - 0.5;  // exact in binary: no FMA-contraction noise
    act[i * kAct + 1] = -0.05 * i;
    rew[i] = 0.5 * i;
  }
  std::vector<std::uint8_t> term(kRows, 0), tout(kRows, 0);
  term[3] = flaw == Flaw::TerminalIsTwo ? 2 : 1;
  tout[6] = 1;
  if (flaw == Flaw::NanObservation) obs[4 * kObs + 2] = std::numeric_limits<double>::quiet_NaN();
  if (flaw == Flaw::ObservationsRank1) {
    put(f.get(), "observations", H5T_NATIVE_DOUBLE, {kRows * kObs}, obs.data());
  } else if (flaw == Flaw::StringObservations) {
    Handle t(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(t.get(), 4);
    std::vector<char> s(kRows * 4, 'x');
    put(f.get(), "observations", t.get(), {kRows}, s.data());
  } else {
    put(f.get(), "observations", H5T_NATIVE_DOUBLE, {kRows, kObs}, obs.data());
  }
  if (flaw != Flaw::MissingActions) put(f.get(), "actions", H5T_NATIVE_DOUBLE, {kRows, kAct}, act.data());
  put(f.get(), "rewards", H5T_NATIVE_DOUBLE, {flaw == Flaw::RewardsShort ? kRows - 1u : hsize_t(kRows)}, rew.data());
  put(f.get(), "terminals", H5T_NATIVE_UINT8, {kRows}, term.data());
  put(f.get(), "timeouts", H5T_NATIVE_UINT8, {kRows}, tout.data());
  Handle infos(H5Gcreate2(f.get(), "infos", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  put(infos.get(), "qpos", H5T_NATIVE_DOUBLE, {kRows, 4}, qpos.data());
  Handle meta(H5Gcreate2(f.get(), "metadata", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  // env as a fixed-length string attribute of the group, seed as an int64 dataset, and a
  // D4RL-style dataset sdv does not know about.
  {
    Handle t(H5Tcopy(H5T_C_S1), H5Tclose);
    const std::string env = "hopper-medium-v2";
    H5Tset_size(t.get(), env.size());
    Handle s(H5Screate(H5S_SCALAR), H5Sclose);
    Handle a(H5Acreate2(meta.get(), "env", t.get(), s.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    ASSERT_GE(H5Awrite(a.get(), t.get(), env.data()), 0);
    const std::int64_t seed = 42;
    Handle d(H5Dcreate2(meta.get(), "seed", H5T_STD_I64LE, s.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
    ASSERT_GE(H5Dwrite(d.get(), H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, &seed), 0);
    const double it = 3;
    Handle d2(H5Dcreate2(meta.get(), "iteration", H5T_IEEE_F64LE, s.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
    ASSERT_GE(H5Dwrite(d2.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, &it), 0);
  }
}

/// HDF5 objects (files, datasets, types, ...) still open anywhere in the process.
ssize_t open_hdf5_objects() { return H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL); }

/// Expects load_d4rl_hdf5(path) to throw an IoError naming the file and `key`, leaving no
/// HDF5 handle open.
std::string expect_load_error(const std::string& path, const std::string& key) {
  const std::string m = message_of<IoError>([&] { load_d4rl_hdf5(path); });
  EXPECT_HAS(m, path);
  EXPECT_HAS(m, key);
  EXPECT_EQ(open_hdf5_objects(), 0) << "after loading " << path;
  return m;
}

}  // namespace

TEST(D4rlHdf5, RawD4rlFileWithoutNextObservations) {
  const TempDir dir("dataset");
  const std::string path = dir.file("raw.hdf5");
  write_raw_d4rl(path);
  const Dataset d = load_d4rl_hdf5(path);
  // Rows 0..9: row 6 (timeout) and row 9 (last) have no recorded next state and are dropped;
  // row 3 (terminal) is kept.
  const std::vector<int> rows = {0, 1, 2, 3, 4, 5, 7, 8};
  ASSERT_EQ(d.size(), Index(rows.size()));
  EXPECT_EQ(d.obs_dim(), kObs);
  EXPECT_EQ(d.act_dim(), kAct);
  EXPECT_NO_THROW(validate(d, "loaded"));
  for (Index j = 0; j < d.size(); ++j) {
    const double i = rows[static_cast<std::size_t>(j)];
    EXPECT_EQ(d.observations.col(j), Eigen::Vector3d(i, 10 * i, -i)) << "transition " << j;
    EXPECT_EQ(d.next_observations.col(j), Eigen::Vector3d(i + 1, 10 * (i + 1), -(i + 1))) << "transition " << j;
    EXPECT_EQ(d.actions(0, j), 0.125 * i - 0.5);
    EXPECT_DOUBLE_EQ(d.rewards(j), 0.5 * i);
    EXPECT_EQ(d.done(j), i == 3) << "transition " << j;  // the timeout never became done
  }
  // The kept steps before dropped ones mark the truncation seams.
  const std::vector<std::uint8_t> tout = {0, 0, 0, 0, 0, 1, 0, 1};
  EXPECT_EQ(d.timeouts, tout);
  const std::vector<std::pair<Index, Index>> eps = {{0, 4}, {4, 6}, {6, 8}};
  EXPECT_EQ(episodes(d), eps);
  EXPECT_EQ(d.metadata.env, "hopper-medium-v2");
  EXPECT_EQ(d.metadata.seed, 42u);
  EXPECT_TRUE(std::isnan(d.metadata.behavior_score));
  EXPECT_TRUE(d.metadata.kind.empty());
  EXPECT_EQ(open_hdf5_objects(), 0);
}

TEST(D4rlHdf5, SaveLoadRoundTrip) {
  const TempDir dir("dataset");
  const std::string path = dir.file("round.hdf5");
  Dataset d = chain(7);
  d.observations(1, 2) = 0.125;  // values exact in float32
  d.rewards(3) = -2.75;
  d.terminals[2] = 1;
  d.timeouts[5] = 1;
  d.metadata = {.env = "walker2d-medium-v2", .kind = "medium \"quoted\"", .behavior_score = 1234.5, .seed = 0xFFFFFFFFFFFFull};
  save_d4rl_hdf5(path, d);
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  const Dataset b = load_d4rl_hdf5(path);
  EXPECT_EQ(b.observations, d.observations);
  EXPECT_EQ(b.actions, d.actions);
  EXPECT_EQ(b.next_observations, d.next_observations);
  EXPECT_EQ(b.rewards, d.rewards);
  EXPECT_EQ(b.terminals, d.terminals);
  EXPECT_EQ(b.timeouts, d.timeouts);
  EXPECT_EQ(b.metadata.env, d.metadata.env);
  EXPECT_EQ(b.metadata.kind, d.metadata.kind);
  EXPECT_EQ(b.metadata.behavior_score, d.metadata.behavior_score);
  EXPECT_EQ(b.metadata.seed, d.metadata.seed);
  EXPECT_EQ(open_hdf5_objects(), 0);

  // Unknown behaviour score stays unknown; saving over an existing file replaces it.
  d.metadata.behavior_score = std::numeric_limits<double>::quiet_NaN();
  save_d4rl_hdf5(path, d);
  EXPECT_TRUE(std::isnan(load_d4rl_hdf5(path).metadata.behavior_score));

  // Invalid data is refused before anything is written.
  d.rewards(1) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(save_d4rl_hdf5(dir.file("bad.hdf5"), d), InvalidArgument);
  EXPECT_FALSE(fs::exists(dir.file("bad.hdf5")));
  EXPECT_THROW(save_d4rl_hdf5(dir.file("no/such/dir/x.hdf5"), chain(3)), IoError);
}

TEST(D4rlHdf5, CollectionMetadataAndChecksumRoundTripAndCatchAChangedFile) {
  const TempDir dir("dataset");
  const std::string path = dir.file("sum.hdf5");
  Dataset d = chain(6);
  d.metadata.data_score = 44.1;
  d.metadata.target_score = 44.3;
  const std::string sum = content_checksum(d);
  EXPECT_EQ(sum.rfind("fnv1a64:", 0), 0u);
  EXPECT_EQ(sum.size(), 8u + 16u);
  save_d4rl_hdf5(path, d);
  const Dataset b = load_d4rl_hdf5(path);
  EXPECT_EQ(b.metadata.data_score, 44.1);
  EXPECT_EQ(b.metadata.target_score, 44.3);
  EXPECT_EQ(b.metadata.checksum, sum);
  EXPECT_EQ(content_checksum(b), sum);
  // Any value or flag changes it.
  Dataset c = d;
  c.rewards(4) += 0.5;
  EXPECT_NE(content_checksum(c), sum);
  c = d;
  c.timeouts[1] = 1;
  EXPECT_NE(content_checksum(c), sum);
  // A file whose data changed after it was written is refused, naming file, key and both sums.
  {
    h5::Handle f(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose);
    ASSERT_TRUE(f);
    h5::Handle r(H5Dopen2(f.get(), "rewards", H5P_DEFAULT), H5Dclose);
    ASSERT_TRUE(r);
    std::vector<double> rew(6, 9.0);
    ASSERT_GE(H5Dwrite(r.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, rew.data()), 0);
  }
  const std::string m = expect_load_error(path, "checksum");
  EXPECT_HAS(m, sum);
}

TEST(D4rlHdf5, MalformedFilesNameFileAndKey) {
  const TempDir dir("dataset");
  const std::string p1 = dir.file("missing_actions.hdf5");
  write_raw_d4rl(p1, Flaw::MissingActions);
  EXPECT_HAS(expect_load_error(p1, "'actions'"), "missing required dataset");

  const std::string p2 = dir.file("rank1.hdf5");
  write_raw_d4rl(p2, Flaw::ObservationsRank1);
  EXPECT_HAS(expect_load_error(p2, "'observations'"), "wrong rank");

  const std::string p3 = dir.file("short_rewards.hdf5");
  write_raw_d4rl(p3, Flaw::RewardsShort);
  const std::string m3 = expect_load_error(p3, "'rewards'");
  EXPECT_HAS(m3, "9 rows");
  EXPECT_HAS(m3, "10");

  const std::string p4 = dir.file("nan.hdf5");
  write_raw_d4rl(p4, Flaw::NanObservation);
  EXPECT_HAS(expect_load_error(p4, "'observations'"), "at row 4, column 2");

  const std::string p5 = dir.file("string.hdf5");
  write_raw_d4rl(p5, Flaw::StringObservations);
  EXPECT_HAS(expect_load_error(p5, "'observations'"), "string");

  const std::string p6 = dir.file("terminal2.hdf5");
  write_raw_d4rl(p6, Flaw::TerminalIsTwo);
  EXPECT_HAS(expect_load_error(p6, "'terminals'"), "row 3");
}

TEST(D4rlHdf5, TruncatedNonHdf5AndMissingFiles) {
  const TempDir dir("dataset");
  // Big enough that the data dominates the file, as in real datasets.
  Dataset d = chain(2000);
  const std::string good = dir.file("good.hdf5");
  save_d4rl_hdf5(good, d);
  const std::string cut = dir.file("truncated.hdf5");
  fs::copy_file(good, cut);
  fs::resize_file(cut, fs::file_size(good) / 2);
  const std::string m = message_of<IoError>([&] { load_d4rl_hdf5(cut); });
  EXPECT_HAS(m, cut);
  EXPECT_HAS(m, "truncated");
  EXPECT_EQ(open_hdf5_objects(), 0);

  const std::string text = dir.file("notes.hdf5");
  { std::ofstream(text) << "observations,actions\n1,2\n"; }
  const std::string m2 = message_of<IoError>([&] { load_d4rl_hdf5(text); });
  EXPECT_HAS(m2, text);
  EXPECT_HAS(m2, "not an HDF5 file");

  const std::string none = dir.file("absent.hdf5");
  const std::string m3 = message_of<IoError>([&] { load_d4rl_hdf5(none); });
  EXPECT_HAS(m3, none);
  EXPECT_HAS(m3, "not found");
}

#endif  // SDV_WITH_HDF5
