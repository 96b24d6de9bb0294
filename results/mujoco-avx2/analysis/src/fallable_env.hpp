#pragma once
// scratch: what the falls analyses share: one real episode of a policy (deterministic, as the
// evaluations), and main(), which checks the argument count, picks the environment named by
// argv[1] (hopper or walker2d: the tasks whose episodes can end in a fall) and turns errors into
// a message and exit code 2.
#include <sdv/algo/policy.hpp>
#include <sdv/envs/mujoco.hpp>

#include <cstdio>
#include <exception>
#include <string>
#include <vector>

struct RealEpisode {
  std::vector<Eigen::VectorXd> obs, act, next;
  std::vector<double> reward;
  bool fell = false;  // terminated before the time limit
};

template <class Env>
RealEpisode real_episode(Env& env, const sdv::algo::Policy& policy, sdv::rl::TanhGaussianActor<float>::Workspace& ws,
                         sdv::Rng& rng) {
  RealEpisode ep;
  Eigen::VectorXd obs, next;
  env.reset(rng, obs);
  for (int t = 0; t < env.max_episode_steps(); ++t) {
    policy.act(ws, obs, nullptr);
    const Eigen::VectorXd act = ws.action.col(0).template cast<double>();
    const auto r = env.step(act, next);
    ep.obs.push_back(obs), ep.act.push_back(act), ep.next.push_back(next), ep.reward.push_back(r.reward);
    obs = next;
    if (r.terminated) { ep.fell = true; break; }
    if (r.truncated) break;
  }
  return ep;
}

template <class F>
int with_fallable_env(const char* tool, const char* usage, int argc, char** argv, int want, F&& run) {
  if (argc != want) {
    std::fprintf(stderr, "usage: %s %s\n", tool, usage);
    return 2;
  }
  try {
    const std::string env = argv[1];
    if (env == "hopper") return run(sdv::envs::Hopper{});
    if (env == "walker2d") return run(sdv::envs::Walker2d{});
    std::fprintf(stderr, "%s: ENV must be hopper or walker2d (they can fall), not '%s'\n", tool, argv[1]);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", tool, e.what());
  }
  return 2;
}
