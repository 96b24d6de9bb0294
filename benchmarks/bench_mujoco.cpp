// MuJoCo locomotion environments: environment steps per second (BM_MujocoEnvStep/<task>) against
// the raw loop on the same model (BM_MujocoRawStep/<task>: write ctrl, frame_skip mj_steps). Both
// replay the same table of actions in [-1, 1] and restart every 1000 steps (the time limit); the
// hopper and walker2d run with terminate_when_unhealthy off so that neither side resets early.
// The wrapper's overhead is 1 - EnvStep rate / RawStep rate.
#include "bench_common.hpp"

#include <sdv/envs/mujoco.hpp>

#include <mujoco/mujoco.h>

#include <string>
#include <vector>

using namespace sdv;

namespace {

constexpr int kActions = 4096;

Eigen::MatrixXd action_table(Index nu) {
  Rng rng(123);
  Eigen::MatrixXd a(nu, kActions);
  for (Index j = 0; j < kActions; ++j)
    for (Index i = 0; i < nu; ++i) a(i, j) = rng.uniform(-1, 1);
  return a;
}

template <class Env>
void env_loop(benchmark::State& state, Env env) {
  const Eigen::MatrixXd table = action_table(env.act_dim());
  Rng rng(0);
  Eigen::VectorXd obs, a(env.act_dim());
  env.reset(rng, obs);
  int j = 0;
  for (auto _ : state) {
    a = table.col(j);
    j = (j + 1) % kActions;
    const auto r = env.step(a, obs);
    if (r.terminated || r.truncated) env.reset(rng, obs);
    benchmark::DoNotOptimize(obs.data());
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_MujocoEnvStep(benchmark::State& state, const std::string& task) {
  if (task == "halfcheetah") return env_loop(state, envs::HalfCheetah());
  if (task == "hopper") {
    envs::HopperConfig c;
    c.terminate_when_unhealthy = false;
    return env_loop(state, envs::Hopper(c));
  }
  envs::Walker2dConfig c;
  c.terminate_when_unhealthy = false;
  env_loop(state, envs::Walker2d(c));
}

void BM_MujocoRawStep(benchmark::State& state, const std::string& file, int frame_skip) {
  const std::string path = envs::mujoco::bundled_model_path(file);
  char err[1000] = "";
  mjModel* m = mj_loadXML(path.c_str(), nullptr, err, sizeof err);
  if (m == nullptr) {
    state.SkipWithError(err);
    return;
  }
  mjData* d = mj_makeData(m);
  const Eigen::MatrixXd table = action_table(m->nu);
  mj_resetData(m, d);
  mj_forward(m, d);
  int j = 0, steps = 0;
  for (auto _ : state) {
    for (int i = 0; i < m->nu; ++i) d->ctrl[i] = table(i, j);
    j = (j + 1) % kActions;
    for (int k = 0; k < frame_skip; ++k) mj_step(m, d);
    if (++steps == 1000) {
      steps = 0;
      mj_resetData(m, d);
      mj_forward(m, d);
    }
    benchmark::DoNotOptimize(d->qpos);
  }
  state.SetItemsProcessed(state.iterations());
  mj_deleteData(d);
  mj_deleteModel(m);
}

}  // namespace

BENCHMARK_CAPTURE(BM_MujocoEnvStep, halfcheetah, std::string("halfcheetah"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_MujocoRawStep, halfcheetah, std::string("half_cheetah.xml"), 5)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_MujocoEnvStep, hopper, std::string("hopper"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_MujocoRawStep, hopper, std::string("hopper.xml"), 4)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_MujocoEnvStep, walker2d, std::string("walker2d"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_MujocoRawStep, walker2d, std::string("walker2d.xml"), 4)->Unit(benchmark::kMicrosecond);
