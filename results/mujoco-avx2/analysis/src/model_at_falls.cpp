// scratch: does the transition model T see the falls the final policy meets in the real hopper
// (or walker2d)?
// Runs the policy (deterministic, as the evaluations) for EPISODES real episodes and scores T on
// the real transitions it met, by group: the falling transition itself (the real episode
// terminates there), the 10 steps before it, the policy's other steps, and the dataset's own
// terminal and non-terminal transitions. Per group: how often the rollouts' termination function
// fires on T's prediction (its mean, and the mean over 32 of its samples, as k = 1 rollouts draw
// them), T's RMS error on s' in normalised units, and the penalty lambda * |T - g| the shaping
// gives (T's sample, L2, the preset's lambda). And how far the group's states lie from the data:
// the mean distance (normalised state space) from each state to its nearest state of the dataset,
// leaving out, for the dataset's own transitions, the states of their own episode.
//   model_at_falls ENV PRESET MODELS POLICY DATASET EPISODES SEED
// (ENV hopper or walker2d; PRESET the run's, e.g. hopper-medium: it gives lambda and the shapes.)
#include <sdv/algo/policy.hpp>
#include <sdv/algo/sdv.hpp>
#include <sdv/data/d4rl_hdf5.hpp>
#include <sdv/envs/mujoco.hpp>

#include "fallable_env.hpp"
#include <sdv/nn/parameter_file.hpp>

#include <cstdio>
#include <limits>
#include <map>

using namespace sdv;

namespace {
constexpr Index kSamples = 32;

struct Group {
  Index O, A;
  std::vector<float> cols;  // per transition: raw s, a, s'
  std::vector<std::pair<Index, Index>> own_episode;  // dataset groups: the rows of each one's episode
  void add(const Eigen::VectorXd& obs, const Eigen::VectorXd& act, const Eigen::VectorXd& next) {
    cols.insert(cols.end(), obs.data(), obs.data() + O);
    cols.insert(cols.end(), act.data(), act.data() + A);
    cols.insert(cols.end(), next.data(), next.data() + O);
  }
  Index size() const { return static_cast<Index>(cols.size()) / (2 * O + A); }
};

/// Mean over the columns of q of the distance to the nearest column of `data` (both normalised),
/// leaving out data columns in own[j] for query j when `own` is given. Products in blocks.
double mean_nearest_distance(const Matrix<float>& q, const Matrix<float>& data,
                             const std::vector<std::pair<Index, Index>>& own) {
  const Index nq = q.cols(), nd = data.cols(), bq = 2048, bd = 16384;  // blocks of 128 MB
  Vector<float> best = Vector<float>::Constant(nq, std::numeric_limits<float>::infinity());
  const Vector<float> qq = q.colwise().squaredNorm().transpose(), dd = data.colwise().squaredNorm().transpose();
  Matrix<float> d2;
  for (Index q0 = 0; q0 < nq; q0 += bq) {
    const Index mq = std::min(bq, nq - q0);
    for (Index c0 = 0; c0 < nd; c0 += bd) {
      const Index nc = std::min(bd, nd - c0);
      d2.noalias() = -2.0f * q.middleCols(q0, mq).transpose() * data.middleCols(c0, nc);  // mq x nc
      for (Index c = 0; c < nc; ++c)
        for (Index i = 0; i < mq; ++i) {
          const Index j = q0 + i, row = c0 + c;
          if (!own.empty() && row >= own[j].first && row < own[j].second) continue;
          best(j) = std::min(best(j), d2(i, c) + qq(j) + dd(row));
        }
    }
  }
  return best.cwiseMax(0.0f).cwiseSqrt().cast<double>().mean();
}

template <class Term>
void score(const char* name, const Group& g, const algo::SdvModels<float>& m, const algo::ShapingConfig& shaping,
           const Term& term, const Matrix<float>& data_norm, Rng& rng) {
  const Index n = g.size(), O = g.O, A = g.A;
  if (n == 0) { std::printf("%-34s      0 transitions\n", name); return; }
  Matrix<float> in(O + A, n), s1n(O, n), s1(O, n);
  for (Index j = 0; j < n; ++j) {
    const float* c = g.cols.data() + j * (2 * O + A);
    for (Index i = 0; i < O + A; ++i) in(i, j) = c[i];
    for (Index i = 0; i < O; ++i) s1(i, j) = c[O + A + i];
  }
  s1n = s1;
  m.state_norm.normalize(s1n);
  m.state_norm.normalize(in.topRows(O));
  typename models::GaussianMlp<float>::Workspace tw, gw;
  m.transition.forward(tw, in);
  m.guidance.forward(gw, in.topRows(O));
  Matrix<float> pred = tw.mean.topRows(O), dummy_a(A, n);
  m.state_norm.denormalize(pred);
  Vector<float> done(n);
  term(s1, dummy_a, pred, done);
  const double mean_done = done.cast<double>().mean();
  const double rms = std::sqrt((tw.mean.topRows(O) - s1n).array().square().cast<double>().mean());
  // Samples as the rollouts draw them.
  Matrix<float> sample(O + 1, n);
  double sample_done = 0, penalty = 0;
  for (Index k = 0; k < kSamples; ++k) {
    m.transition.sample(tw, rng, sample);
    Matrix<float> raw = sample.topRows(O);
    for (Index j = 0; j < n; ++j) {
      float r = sample(O, j);
      penalty += algo::shape_reward<float>(shaping, sample.col(j).head(O), gw.mean.col(j), r);
    }
    m.state_norm.denormalize(raw);
    term(s1, dummy_a, raw, done);
    sample_done += done.cast<double>().sum();
  }
  const double near = mean_nearest_distance(in.topRows(O), data_norm, g.own_episode);
  std::printf("%-34s %6lld transitions  T's mean terminates %5.1f%%  T's samples %5.1f%%  RMS error %.3f  penalty %.2f"
              "  to the data %.3f\n",
              name, static_cast<long long>(n), 100 * mean_done, 100 * sample_done / (kSamples * n), rms,
              penalty / (kSamples * n), near);
}
}  // namespace

template <class Env>
int run(char** argv) {
  {
    Env env;
    const Index O = env.obs_dim(), A = env.act_dim();
    const auto term = env.termination();
    const PresetRun in(O, A, argv);
    const algo::SdvConfig& cfg = in.cfg;
    const algo::SdvModels<float>& m = in.models;
    require(!m.cfg.predict_delta, "this scratch analysis reads T as predicting s' itself", "model_at_falls",
            "predict_delta false", "true");
    const algo::Policy& policy = in.policy;
    const data::Dataset& d = in.data;
    const int episodes = std::atoi(argv[6]);
    Rng rng(std::strtoull(argv[7], nullptr, 10));

    Group fall{O, A}, before{O, A}, rest{O, A}, d_term{O, A}, d_rest{O, A};
    rl::TanhGaussianActor<float>::Workspace aws;
    int falls = 0;
    long steps = 0;
    for (int e = 0; e < episodes; ++e) {
      const RealEpisode ep = real_episode(env, policy, aws, rng);
      const auto &S = ep.obs, &Aa = ep.act, &S1 = ep.next;
      const bool fell = ep.fell;
      const Index len = static_cast<Index>(S.size());
      steps += len;
      falls += fell;
      for (Index t = 0; t < len; ++t) {
        if (fell && t == len - 1) fall.add(S[t], Aa[t], S1[t]);
        else if (fell && t >= len - 11) before.add(S[t], Aa[t], S1[t]);
        else if (t % 10 == 0) rest.add(S[t], Aa[t], S1[t]);  // every 10th: enough, and less correlated
      }
    }
    for (const auto& [b, e] : data::episodes(d))
      for (Index j = b; j < e; ++j) {
        Group* to = d.terminals[j] ? &d_term : (j % 50 == 0 ? &d_rest : nullptr);
        if (!to) continue;
        to->add(d.observations.col(j), d.actions.col(j), d.next_observations.col(j));
        to->own_episode.emplace_back(b, e);
      }
    Matrix<float> data_norm = d.observations.cast<float>();
    m.state_norm.normalize(data_norm);
    std::printf("policy %s: %d episodes, %d fell (%.1f%%), %ld steps, %.3f%% of steps fall\n", argv[4], episodes, falls,
                100.0 * falls / episodes, steps, 100.0 * falls / steps);
    score("policy: the falling transition", fall, m, cfg.shaping, term, data_norm, rng);
    score("policy: the 10 steps before it", before, m, cfg.shaping, term, data_norm, rng);
    score("policy: other steps (every 10th)", rest, m, cfg.shaping, term, data_norm, rng);
    score("dataset: terminal transitions", d_term, m, cfg.shaping, term, data_norm, rng);
    score("dataset: others (every 50th)", d_rest, m, cfg.shaping, term, data_norm, rng);
  }
  return 0;
}

int main(int argc, char** argv) {
  return with_fallable_env("model_at_falls", "ENV PRESET MODELS POLICY DATASET EPISODES SEED", argc, argv, 8,
                           [&](auto env) { return run<decltype(env)>(argv); });
}
