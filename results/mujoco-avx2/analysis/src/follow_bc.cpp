// scratch: validates the follower. Target = T's mean next state under the BC policy's action;
// the follower should then act about as BC does (and score about as BC).
#include <sdv/algo/policy.hpp>
#include <sdv/algo/sdv.hpp>
#include <sdv/envs/mujoco.hpp>
#include <sdv/io/models_file.hpp>
#include <cstdio>
using namespace sdv;
int main(int argc, char** argv) {
  algo::SdvConfig cfg = algo::make_config(11, 3, "hopper-medium");
  Rng init(0);
  algo::SdvModels<float> m(cfg.models, data::Normalizer<float>(11), init);
  io::load_models_file(argv[1], m);  // models.bin (either format) or fit.bin
  const algo::Policy bc = algo::load_policy(argv[2]);
  const int episodes = std::atoi(argv[3]);
  envs::Hopper env;
  Rng rng(0);
  const Index O = 11, A = 3, C = 512;
  rl::TanhGaussianActor<float>::Workspace aws;
  typename models::GaussianMlp<float>::Workspace tw, t1;
  Matrix<float> in(O + A, C), one(O + A, 1);
  for (int mode = 0; mode < 2; ++mode) {
    double score = 0, len = 0, dist = 0, n = 0;
    for (int e = 0; e < episodes; ++e) {
      Eigen::VectorXd obs, next;
      env.reset(rng, obs);
      double ret = 0;
      for (int t = 0; t < 1000; ++t) {
        bc.act(aws, obs, nullptr);
        Eigen::VectorXd a = aws.action.col(0).cast<double>();
        if (mode == 1) {  // follow T(s, pi_bc(s))
          Vector<float> sn = obs.cast<float>();
          m.state_norm.normalize(sn);
          one.col(0).head(O) = sn;
          one.col(0).tail(A) = a.cast<float>();
          m.transition.forward(t1, one);
          const Vector<float> target = t1.mean.col(0).head(O);
          double best = 1e30;
          Eigen::VectorXd ba(A);
          for (int round = 0; round < 3; ++round) {
            const double sp = round == 1 ? 0.1 : 0.02;
            for (Index j = 0; j < C; ++j) {
              in.col(j).head(O) = sn;
              for (Index i = 0; i < A; ++i) {
                double x = round == 0 ? rng.uniform(-1, 1) : ba(i) + sp * rng.normal();
                in(O + i, j) = static_cast<float>(std::clamp(x, -1.0, 1.0));
              }
            }
            m.transition.forward(tw, in);
            for (Index j = 0; j < C; ++j) {
              const double d = (tw.mean.col(j).head(O) - target).norm();
              if (d < best) { best = d; for (Index i = 0; i < A; ++i) ba(i) = in(O + i, j); }
            }
          }
          a = ba;
          dist += best; n += 1;
        }
        const auto s = env.step(a, next);
        ret += s.reward; len += 1; obs = next;
        if (s.terminated || s.truncated) break;
      }
      score += envs::normalized_score(ret, env.reference_returns()) / episodes;
    }
    std::printf("%s: score %.1f, mean length %.0f, mean distance %.4f\n", mode == 0 ? "BC itself" : "follower of T(s, pi_bc(s))",
                score, len / episodes, n > 0 ? dist / n : 0.0);
    std::fflush(stdout);
  }
}
