// SDV's own hot paths at MuJoCo shapes (observation 17, action 6, batch 256, the spec's widths):
// one phase-1 step (V, Q, Q target, T and g updates) and one rollout step of 50 000 states
// through the actor, T and g with reward shaping.
#include "bench_common.hpp"

#include <sdv/algo/model_trainer.hpp>
#include <sdv/algo/rollout.hpp>
#include <sdv/algo/sdv_config.hpp>

using namespace sdv;

namespace {
constexpr Index kObs = 17, kAct = 6;

data::TransitionBatch<float> random_batch(Index n) {
  data::TransitionBatch<float> b;
  b.resize(kObs, kAct, n);
  b.obs.setRandom();
  b.next_obs.setRandom();
  b.act.setRandom();
  b.reward.setRandom();
  b.done.setZero();
  return b;
}

void BM_SdvModelStep(benchmark::State& state) {
  bench::set_threads(static_cast<int>(state.range(0)));
  auto cfg = algo::make_config(kObs, kAct, "hopper-medium");
  cfg.value.batch_size = cfg.batch_size;
  Rng rng(0);
  algo::SdvModels<float> models(cfg.models, data::Normalizer<float>(kObs), rng);
  algo::ModelTrainer<float> trainer(cfg, models, rng);
  const auto batch = random_batch(cfg.batch_size);
  for (auto _ : state) {
    auto row = trainer.step(batch);
    benchmark::DoNotOptimize(row);
  }
}

void BM_Rollout(benchmark::State& state) {
  bench::set_threads(static_cast<int>(state.range(0)));
  auto cfg = algo::make_config(kObs, kAct, "hopper-medium");
  Rng rng(0);
  algo::SdvModels<float> models(cfg.models, data::Normalizer<float>(kObs), rng);
  rl::TanhGaussianActor<float> actor(kObs, kAct, 256, 2);
  actor.net().init_pytorch_default(rng);
  algo::ShapingConfig shaping;
  shaping.lambda = 1.0;
  algo::LearnedMdp<float, envs::NeverTerminates> mdp(models, shaping, {});
  algo::RolloutConfig rc;
  rc.num_starts = 50000;
  rc.horizon = 1;
  algo::Rollout<float, envs::NeverTerminates> rollout(rc, mdp);
  data::ReplayBuffer<float> starts(kObs, kAct, 100000), model_buffer(kObs, kAct, 1000000);
  const auto b = random_batch(100000);
  starts.add_batch(b.obs, b.act, b.reward, b.next_obs, b.done);
  for (auto _ : state) {
    auto st = rollout.run(actor, starts, model_buffer, rng);
    benchmark::DoNotOptimize(st);
  }
  // Forward FLOPs of actor, T and g over 50 000 states.
  const double per_state = 2.0 * ((17 * 256 + 256 * 256 + 256 * 12) + (23 * 256 + 2 * 256 * 256 + 256 * 18) +
                                  (17 * 256 + 256 * 256 + 256 * 17));
  state.counters["GFLOPs"] = benchmark::Counter(per_state * 50000 * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}
}  // namespace

BENCHMARK(BM_SdvModelStep)->Apply(bench::thread_args);
BENCHMARK(BM_Rollout)->Apply(bench::thread_args);
