#pragma once
// scratch: what the falls analyses share: one real episode of a policy (deterministic, as the
// evaluations), and main(), which checks the argument count, picks the environment named by
// argv[1] (hopper or walker2d: the tasks whose episodes can end in a fall) and turns errors into
// a message and exit code 2.
#include <sdv/io/models_file.hpp>
#include <sdv/algo/policy.hpp>
#include <sdv/algo/sdv.hpp>
#include <sdv/data/d4rl_hdf5.hpp>
#include <sdv/envs/mujoco.hpp>
#include <sdv/nn/parameter_file.hpp>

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

/// What model_at_falls and rollout_reach read from argv[2..5] = PRESET MODELS POLICY DATASET: the
/// preset's config (lambda, the models' shapes), the phase-1 models file, the policy, the dataset.
struct PresetRun {
  sdv::algo::SdvConfig cfg;
  sdv::algo::SdvModels<float> models;
  sdv::algo::Policy policy;
  sdv::data::Dataset data;

  PresetRun(sdv::Index obs_dim, sdv::Index act_dim, char** argv)
      : cfg(sdv::algo::make_config(obs_dim, act_dim, argv[2])),
        models(load_models(cfg, obs_dim, argv[3])),
        policy(sdv::algo::load_policy(argv[4])),
        data(sdv::data::load_d4rl_hdf5(argv[5])) {}

 private:
  static sdv::algo::SdvModels<float> load_models(const sdv::algo::SdvConfig& cfg, sdv::Index obs_dim, const char* path) {
    sdv::Rng init(0);
    sdv::algo::SdvModels<float> m(cfg.models, sdv::data::Normalizer<float>(obs_dim), init);
    sdv::io::load_models_file(path, m);  // models.bin (either format) or fit.bin
    return m;
  }
};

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
