// scratch: how far do k-step model rollouts reach, next to the real environment from the same states?
// The walker2d policies that fall at the start lean back beyond the data (pitch below -0.9) and
// fall there; with k = 1 SAC trains only on states one model step from the data's. This asks
// whether longer rollouts (k = 2 or 5, in the paper's grid) would reach those states at all, and
// whether T would end the branches there as the real walker does.
// From STARTS start states (uniform over the dataset, as the rollouts draw them, and separately
// the dataset's states within the first 20 steps of their episode, where the lean-back falls
// begin), H steps with actions sampled from the policy (as the rollouts do), both in the learned
// MDP (T's samples, the preset's penalty) and in the real environment (its state set from the
// observation: qpos[0] = 0, which the dynamics do not depend on). Per step: the branches still
// alive, the share of the starts that terminate at that step and up to it, the share of the live
// branches whose pitch (obs[1]) is at or below LEAN, and the model's mean penalty and shaped reward.
//   rollout_reach ENV PRESET MODELS POLICY DATASET H STARTS LEAN SEED
#include <sdv/algo/learned_mdp.hpp>

#include "fallable_env.hpp"

#include <cstdio>
#include <cstdlib>
#include <vector>

using namespace sdv;

namespace {

struct StepTally {
  long alive = 0, terminated = 0, lean = 0;
  double penalty = 0, shaped = 0;
};

void print(const char* what, const std::vector<StepTally>& model, const std::vector<StepTally>& real, long starts) {
  std::printf("%s (%ld starts)\n", what, starts);
  std::printf("   h | model: alive  ends%%  ends<=h%%  lean%%  penalty  shaped | real: alive  ends%%  ends<=h%%  lean%%\n");
  long cm = 0, cr = 0;
  for (std::size_t h = 0; h < model.size(); ++h) {
    const StepTally &m = model[h], &r = real[h];
    cm += m.terminated, cr += r.terminated;
    std::printf("  %2zu | %12ld %6.2f %9.2f %6.2f %8.3f %7.3f | %11ld %6.2f %9.2f %6.2f\n", h + 1, m.alive,
                100.0 * m.terminated / starts, 100.0 * cm / starts, m.alive ? 100.0 * m.lean / m.alive : 0.0,
                m.alive ? m.penalty / m.alive : 0.0, m.alive ? m.shaped / m.alive : 0.0, r.alive,
                100.0 * r.terminated / starts, 100.0 * cr / starts, r.alive ? 100.0 * r.lean / r.alive : 0.0);
  }
}

template <class Env>
int run(char** argv) {
  Env env;
  const Index O = env.obs_dim(), A = env.act_dim();
  const auto term = env.termination();
  const PresetRun in(O, A, argv);
  const algo::SdvConfig& cfg = in.cfg;
  const algo::SdvModels<float>& m = in.models;
  const algo::Policy& policy = in.policy;
  const data::Dataset& d = in.data;
  const int H = std::atoi(argv[6]);
  const Index starts = std::atol(argv[7]);
  const double lean = std::atof(argv[8]);
  Rng rng(std::strtoull(argv[9], nullptr, 10));
  require(H >= 1 && starts >= 1, "H and STARTS must be positive", "rollout_reach", ">= 1", argv[6]);
  const algo::LearnedMdp<float, decltype(term)> mdp(m, cfg.shaping, term);

  std::vector<Index> all, early;
  for (const auto& [b, e] : data::episodes(d))
    for (Index j = b; j < e; ++j)
      if (j - b < 20) early.push_back(j);
  for (Index i = 0; i < starts; ++i) all.push_back(rng.uniform_index(d.size()));
  if (static_cast<Index>(early.size()) > starts) {
    std::vector<Index> pick;
    for (Index i = 0; i < starts; ++i) pick.push_back(early[rng.uniform_index(early.size())]);
    early.swap(pick);
  }

  const auto measure = [&](const char* what, const std::vector<Index>& rows) {
    const Index n = static_cast<Index>(rows.size());
    std::vector<StepTally> model(H), real(H);
    // The learned MDP, all branches in one batch.
    Matrix<float> obs(O, n), next(O, n);
    Vector<float> reward(n), done(n);
    std::vector<char> alive(n, 1);
    for (Index j = 0; j < n; ++j) obs.col(j) = d.observations.col(rows[j]).template cast<float>();
    typename algo::LearnedMdp<float, decltype(term)>::Workspace ws;
    rl::TanhGaussianActor<float>::Workspace aws;
    for (int h = 0; h < H; ++h) {
      policy.act(aws, obs, &rng);
      const Matrix<float> act = aws.action;
      mdp.step(ws, obs, act, rng, next, reward, done);
      const auto pen = mdp.last_penalty(ws);
      for (Index j = 0; j < n; ++j) {
        if (!alive[j]) continue;
        StepTally& t = model[h];
        ++t.alive;
        t.penalty += pen(j), t.shaped += reward(j);
        if (next(1, j) <= lean) ++t.lean;
        if (done(j) > 0.5f) alive[j] = 0, ++t.terminated;
      }
      obs.swap(next);
    }
    // The real environment, one branch at a time from the same states.
    Eigen::VectorXd o, o1, qpos(O / 2 + 1), qvel(O - O / 2);
    for (Index j = 0; j < n; ++j) {
      o = d.observations.col(rows[j]);
      qpos(0) = 0;
      qpos.tail(O / 2) = o.head(O / 2);
      qvel = o.tail(O - O / 2);
      env.set_state(qpos, qvel);
      for (int h = 0; h < H; ++h) {
        policy.act(aws, o, &rng);
        const Eigen::VectorXd a = aws.action.col(0).template cast<double>();
        const auto r = env.step(a, o1);
        StepTally& t = real[h];
        ++t.alive;
        if (o1(1) <= lean) ++t.lean;
        if (r.terminated) { ++t.terminated; break; }
        o = o1;
      }
    }
    print(what, model, real, n);
  };
  std::printf("policy %s, models %s, preset %s (lambda %.2f), lean: pitch <= %.3f\n", argv[4], argv[3], argv[2],
              cfg.shaping.lambda, lean);
  measure("start states uniform over the dataset", all);
  measure("start states within the first 20 steps of their episode", early);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return with_fallable_env("rollout_reach", "ENV PRESET MODELS POLICY DATASET H STARTS LEAN SEED", argc, argv, 10,
                           [&](auto env) { return run<decltype(env)>(argv); });
}
