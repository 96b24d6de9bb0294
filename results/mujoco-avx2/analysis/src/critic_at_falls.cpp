// scratch: what SAC's critics think of the states from which the final policy falls. Loads a
// finished hopper or walker2d SDV run's last checkpoint (with the run's settings, from its
// config.json), runs its policy (deterministic, as the evaluations) for EPISODES real episodes and
// compares, by group of steps, the critics' min(Q1, Q2)(s, pi(s)) with the discounted return the
// real hopper paid from there (scaled rewards as SAC sees them, gamma 0.99, no penalty, no entropy
// term), and gives the shaping's penalty lambda |T - g| on those steps (T's sample, as the
// rollouts draw it) and the shaped reward a one-step rollout would give there (T's clipped reward
// minus the penalty).
//   critic_at_falls ENV PRESET DATASET RUN_SEED_DIR SEED EPISODES EVAL_SEED
// (ENV hopper or walker2d; PRESET the run's, e.g. hopper-medium; RUN_SEED_DIR e.g.
// /work/runs/mujoco-avx2/runs/hopper-medium/sdv/s2/seed2, with checkpoint.bin and policy.bin;
// SEED the run's seed, checked against its config.json.)
#include <sdv/algo/policy.hpp>
#include <sdv/algo/sdv.hpp>
#include <sdv/data/d4rl_hdf5.hpp>
#include <sdv/envs/mujoco.hpp>
#include <sdv/io/checkpoint.hpp>

#include "fallable_env.hpp"
#include "run_config.hpp"

#include <cstdio>

using namespace sdv;

namespace {
constexpr double kGamma = 0.99;

struct Stat {
  double q = 0, g = 0, pen = 0, shaped = 0;
  long n = 0;
  void add(double q_, double g_, double p_, double r_) { q += q_, g += g_, pen += p_, shaped += r_, ++n; }
  void print(const char* name) const {
    if (!n) { std::printf("%-44s     0 steps\n", name); return; }
    std::printf("%-44s %6ld steps  critic Q %7.2f  real return %7.2f  Q - return %+7.2f  penalty %.2f  shaped reward %+.2f\n",
                name, n, q / n, g / n, (q - g) / n, pen / n, shaped / n);
  }
};
}  // namespace

template <class Env>
int run(char** argv) {
  {
    const std::string dir = argv[4];
    Env env;
    const Index O = env.obs_dim(), A = env.act_dim();
    // The run's own settings (its config.json), which the checkpoint's sizes must match.
    algo::SdvConfig cfg = run_config(dir, O, A, argv[2], std::strtoull(argv[5], nullptr, 10));
    const data::Dataset ds = data::load_d4rl_hdf5(argv[3]);
    algo::SdvPipeline<Env, typename Env::Termination> run(cfg, ds, Env{}, env.termination());
    const std::string used = io::load_checkpoint_or_previous(dir + "/checkpoint.bin", run);
    std::printf("%s: model step %lld, epoch %lld\n", used.c_str(), static_cast<long long>(run.model_steps_done()),
                static_cast<long long>(run.epochs_done()));
    const algo::Policy policy = algo::load_policy(dir + "/policy.bin");
    // The rollouts clip T's reward to the data's range of scaled rewards (SdvPipeline does so).
    cfg.shaping.r_min = run.reward_scale().apply(ds.rewards.minCoeff());
    cfg.shaping.r_max = run.reward_scale().apply(ds.rewards.maxCoeff());
    const auto* norm = run.policy_normalizer();
    const auto& models = run.models();
    const auto& sac = run.sac();
    const int episodes = std::atoi(argv[6]);
    Rng rng(std::strtoull(argv[7], nullptr, 10));

    Stat last10, before50_100, fell_early, full_early, all;
    rl::TanhGaussianActor<float>::Workspace aws;
    nn::Mlp<float>::Workspace qw[2];
    typename models::GaussianMlp<float>::Workspace tw, gw;
    int falls = 0;
    for (int e = 0; e < episodes; ++e) {
      const RealEpisode ep = real_episode(env, policy, aws, rng);
      const auto &S = ep.obs, &Ac = ep.act;
      const bool fell = ep.fell;
      std::vector<double> R;
      for (double r : ep.reward) R.push_back(run.reward_scale().apply(r));
      falls += fell;
      const Index n = static_cast<Index>(S.size());
      std::vector<double> G(n);
      double acc = 0;  // truncated episodes: the return is cut at the time limit
      for (Index t = n - 1; t >= 0; --t) G[t] = acc = R[t] + kGamma * acc;
      Matrix<float> qin(O + A, n), tin(O + A, n);
      for (Index t = 0; t < n; ++t) {
        qin.col(t).head(O) = S[t].cast<float>();
        qin.col(t).tail(A) = Ac[t].cast<float>();
      }
      tin = qin;
      if (norm) norm->normalize(qin.topRows(O));
      models.state_norm.normalize(tin.topRows(O));
      const Matrix<float> q1 = sac.critic(0).forward(qw[0], qin), q2 = sac.critic(1).forward(qw[1], qin);
      models.transition.forward(tw, tin);
      models.guidance.forward(gw, tin.topRows(O));
      Matrix<float> sample(O + 1, n);
      models.transition.sample(tw, rng, sample);
      for (Index t = 0; t < n; ++t) {
        float r = sample(O, t);
        const double pen = algo::shape_reward<float>(cfg.shaping, sample.col(t).head(O), gw.mean.col(t), r);
        const double q = std::min(q1(0, t), q2(0, t));
        const bool cut = !fell && t >= n - 300;  // too near the time limit for the return to mean much
        if (!cut) all.add(q, G[t], pen, r);
        if (fell && t >= n - 10) last10.add(q, G[t], pen, r);
        else if (fell && t >= n - 100 && t < n - 50) before50_100.add(q, G[t], pen, r);
        else if (fell && t < n - 100) fell_early.add(q, G[t], pen, r);
        else if (!fell && !cut) full_early.add(q, G[t], pen, r);
      }
    }
    std::printf("%d episodes, %d fell (%.0f%%); reward scale %.4f x + %.4f; alpha %.4f\n", episodes, falls,
                100.0 * falls / episodes, run.reward_scale().scale, run.reward_scale().shift, sac.alpha());
    last10.print("falling episodes: the last 10 steps");
    before50_100.print("falling episodes: 100 to 50 steps before");
    fell_early.print("falling episodes: earlier steps");
    full_early.print("full-length episodes: steps before 700");
    all.print("all (full-length ones before step 700)");
  }
  return 0;
}

int main(int argc, char** argv) {
  return with_fallable_env("critic_at_falls", "ENV PRESET DATASET RUN_SEED_DIR SEED EPISODES EVAL_SEED", argc, argv, 8,
                           [&](auto env) { return run<decltype(env)>(argv); });
}
