#pragma once
// Policy evaluation on a real environment: N episodes, undiscounted returns.
#include <sdv/core/parallel.hpp>
#include <sdv/core/rng.hpp>
#include <sdv/envs/environment.hpp>

#include <cmath>
#include <vector>

#include <Eigen/Core>

namespace sdv::rl {

struct EvalResult {
  std::vector<double> returns;
  std::vector<int> lengths;        // steps of each episode
  std::vector<char> terminated;    // 1: the episode ended in a terminal state (a fall), not at the time limit
  double mean = 0, stddev = 0;
  double normalized_mean = 0;  // D4RL-style normalised score of the mean return (x100)
  double mean_length = 0, terminated_fraction = 0;
};

/// Mean, standard deviation and normalised score of the returns in `r`, and the episodes' mean
/// length and fraction terminated.
inline void summarize(EvalResult& r, const envs::ReferenceReturns& ref) {
  const auto n = static_cast<double>(r.returns.size());
  double s = 0, s2 = 0;
  for (double x : r.returns) s += x;
  r.mean = s / n;
  for (double x : r.returns) s2 += (x - r.mean) * (x - r.mean);
  r.stddev = std::sqrt(s2 / n);
  r.normalized_mean = envs::normalized_score(r.mean, ref);
  double len = 0, term = 0;
  for (int l : r.lengths) len += l;
  for (char t : r.terminated) term += t;
  r.mean_length = len / n;
  r.terminated_fraction = term / n;
}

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
    int len = 0;
    for (;;) {
      policy(obs, action);
      const auto step = env.step(action, next);
      ret += step.reward;
      ++len;
      obs.swap(next);
      if (step.terminated || step.truncated) {
        r.terminated.push_back(step.terminated ? 1 : 0);
        break;
      }
    }
    r.returns.push_back(ret);
    r.lengths.push_back(len);
  }
  summarize(r, env.reference_returns());
  return r;
}

/// The same evaluation with every episode stepping together: one copy of `env` per episode, and
/// one call policy(obs, actions) per time step on the observations of the episodes still running
/// (obs_dim x n, one per column, in episode order; `actions` is to be act_dim x n). The episodes
/// are reset in order before any step, so with an environment whose steps draw no random numbers
/// and a deterministic policy they start where evaluate() would start them.
template <envs::Environment Env, class BatchPolicy>
EvalResult evaluate_batched(const Env& env, BatchPolicy&& policy, int episodes, Rng& rng) {
  require(episodes >= 1, "evaluation needs at least one episode", "evaluate_batched", ">= 1", to_text(episodes));
  const Index O = env.obs_dim(), A = env.act_dim();
  std::vector<Env> envs(static_cast<std::size_t>(episodes), env);
  std::vector<Eigen::VectorXd> obs(envs.size());
  std::vector<int> running;
  EvalResult r;
  r.returns.assign(envs.size(), 0.0);
  r.lengths.assign(envs.size(), 0);
  r.terminated.assign(envs.size(), 0);
  for (int e = 0; e < episodes; ++e) {
    envs[e].reset(rng, obs[e]);
    running.push_back(e);
  }
  Eigen::MatrixXd batch_obs, batch_act;
  std::vector<char> finished(envs.size(), 0);
  while (!running.empty()) {
    const auto n = static_cast<Index>(running.size());
    batch_obs.resize(O, n);
    for (Index i = 0; i < n; ++i) batch_obs.col(i) = obs[running[i]];
    policy(static_cast<const Eigen::MatrixXd&>(batch_obs), batch_act);
    if (batch_act.rows() != A || batch_act.cols() != n)
      throw InvalidArgument("the policy returned actions of the wrong shape", "evaluate_batched",
                            to_text(A) + "x" + to_text(n), to_text(batch_act.rows()) + "x" + to_text(batch_act.cols()));
    // The environments are independent: with several threads they step in parallel (each on its
    // own episode's state, so the result does not depend on the threads).
    run_tasks(static_cast<int>(n), [&](int i) {
      const int e = running[i];
      Eigen::VectorXd action = batch_act.col(i), next;
      const auto step = envs[e].step(action, next);
      r.returns[e] += step.reward;
      r.lengths[e] += 1;
      r.terminated[e] = step.terminated ? 1 : 0;
      obs[e].swap(next);
      finished[e] = step.terminated || step.truncated;
    });
    std::vector<int> still;
    for (int e : running)
      if (!finished[e]) still.push_back(e);
    running.swap(still);
  }
  summarize(r, env.reference_returns());
  return r;
}

}  // namespace sdv::rl
