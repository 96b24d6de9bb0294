#pragma once
// Policy evaluation on a real environment: N episodes, undiscounted returns.
#include <sdv/core/rng.hpp>
#include <sdv/envs/environment.hpp>

#include <cmath>
#include <vector>

namespace sdv::rl {

struct EvalResult {
  std::vector<double> returns;
  double mean = 0, stddev = 0;
  double normalized_mean = 0;  // D4RL-style normalised score of the mean return (x100)
};

/// Runs `episodes` episodes with actions from policy(obs, action). The environment is taken by
/// value: evaluation never disturbs a training environment's episode.
template <envs::Environment Env, class Policy>
EvalResult evaluate(Env env, Policy&& policy, int episodes, Rng& rng) {
  require(episodes >= 1, "evaluation needs at least one episode", "evaluate", ">= 1", to_text(episodes));
  EvalResult r;
  Eigen::VectorXd obs, next, action;
  for (int e = 0; e < episodes; ++e) {
    env.reset(rng, obs);
    double ret = 0;
    for (;;) {
      policy(obs, action);
      const auto step = env.step(action, next);
      ret += step.reward;
      obs.swap(next);
      if (step.terminated || step.truncated) break;
    }
    r.returns.push_back(ret);
  }
  double s = 0, s2 = 0;
  for (double x : r.returns) s += x;
  r.mean = s / episodes;
  for (double x : r.returns) s2 += (x - r.mean) * (x - r.mean);
  r.stddev = std::sqrt(s2 / episodes);
  r.normalized_mean = envs::normalized_score(r.mean, env.reference_returns());
  return r;
}

}  // namespace sdv::rl
