// Projected cost of one run of the paper's full protocol on this machine, from measured per-step
// times: 500 000 phase-1 steps (V, Q, Q target, T and g at batch 256), then 1000 epochs of one
// rollout (50 000 start states, k steps, the task's preset), 1000 SAC updates (batch 256, with
// the mixed real/model minibatch sampling) and 10 evaluation episodes of 1000 steps stepping
// together (one batched actor call per step, plus the environment's own steps where MuJoCo is
// built in). Prints the time of each part, the projected wall hours and core-hours (wall hours
// times threads), for the hopper shapes (observation 11, action 3) and the walker2d/halfcheetah
// shapes (17, 6).
//
//   sdv_protocol_projection [--threads 1] [--backend dnnl] [--precision f32] [--reps 3]
#include "bench_common.hpp"
#include "flop_counts.hpp"
#include "fma_peak.hpp"

#include <sdv/algo/model_trainer.hpp>
#include <sdv/algo/rollout.hpp>
#include <sdv/algo/sdv_config.hpp>
#include <sdv/data/mixed_sampler.hpp>
#include <sdv/io/cli.hpp>
#include <sdv/io/compute_flags.hpp>
#include <sdv/rl/sac.hpp>
#if defined(SDV_WITH_MUJOCO)
#include <sdv/envs/mujoco.hpp>
#endif

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#if defined(_OPENMP)
#include <omp.h>
#endif

using namespace sdv;

namespace {

struct Task {
  const char* name;
  const char* preset;
  Index obs, act;
};

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// Median over `reps` of the mean time of `n` calls of f (after one warm-up call).
template <class F>
double time_per_call(int reps, int n, F&& f) {
  f();
  std::vector<double> t;
  for (int r = 0; r < reps; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < n; ++i) f();
    t.push_back(seconds_since(t0) / n);
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

/// Seconds per environment step of the task's MuJoCo environment under random actions (0 where
/// MuJoCo is not built in).
double env_step_seconds(const std::string& name) {
#if defined(SDV_WITH_MUJOCO)
  auto measure = [](auto env) {
    Rng rng(1);
    Eigen::VectorXd obs, next, a(env.act_dim());
    env.reset(rng, obs);
    return time_per_call(3, 2000, [&] {
      for (Index i = 0; i < a.size(); ++i) a(i) = rng.uniform(-1, 1);
      const auto s = env.step(a, next);
      if (s.terminated || s.truncated) env.reset(rng, next);
    });
  };
  if (name == "hopper") return measure(envs::Hopper());
  return measure(envs::Walker2d());
#else
  (void)name;
  return 0;
#endif
}

}  // namespace

int main(int argc, char** argv) {
  try {
    io::Cli cli("sdv_protocol_projection",
                "Projected core-hours of one full-protocol SDV run (500k phase-1 steps, 1000 epochs) from measured step times.");
    cli.option("threads", "1", "threads for batched maths")
        .option("reps", "3", "timing repetitions (the median is used)")
        .option("tasks", "hopper,walker2d", "task shapes: hopper (11, 3), walker2d (17, 6; also halfcheetah's)");
    io::declare_compute_flags(cli);
    if (!cli.parse(argc, argv)) return 0;
    const int threads = static_cast<int>(cli.integer("threads", 1, 64));
    const int reps = static_cast<int>(cli.integer("reps", 1, 100));
    const nn::Compute compute = io::compute_from_flags(cli);
#if defined(_OPENMP)
    omp_set_num_threads(threads);
#endif
    std::vector<Task> tasks;
    for (const std::string& t : {std::string("hopper"), std::string("walker2d")})
      if (cli.str("tasks").find(t) != std::string::npos)
        tasks.push_back(t == "hopper" ? Task{"hopper", "hopper-medium", 11, 3} : Task{"walker2d", "walker2d-medium", 17, 6});
    if (tasks.empty()) throw InvalidArgument("no known task in --tasks", "--tasks", "hopper and/or walker2d", cli.str("tasks"));
    std::printf("backend %s, precision %s (inference %s), %d thread(s); medians of %d repetitions\n",
                nn::to_string(compute.backend), nn::to_string(compute.training), nn::to_string(compute.inference), threads,
                reps);
    // The per-thread rates the floor is computed from, measured here.
    const int code = compute.backend == nn::Backend::Eigen ? 0 : compute.training == nn::Precision::BF16 ? 2 : 1;
    const double gemm_rate = bench::gemm_peak_gflops(code);
    const double fma_rate = bench::fma_peak_gflops();
    std::printf("256^3 product on 1 thread: %.0f GFLOP/s; FP32 FMA peak (%s): %.0f GFLOP/s\n", gemm_rate,
                bench::fma_peak_isa(), fma_rate);
    for (const Task& task : tasks) {
      auto cfg = algo::make_config(task.obs, task.act, task.preset);
      cfg.value.batch_size = cfg.batch_size;
      cfg.compute = compute;
      Rng rng(0);
      // Phase 1.
      algo::SdvModels<float> models(cfg.models, data::Normalizer<float>(task.obs), rng);
      algo::ModelTrainer<float> trainer(cfg, models, rng);
      models.transition.net().set_compute(compute);
      models.guidance.net().set_compute(compute);
      trainer.values()->set_compute(compute);
      const auto batch = bench::random_transitions(task.obs, task.act, cfg.batch_size);
      const double t_model = time_per_call(reps, 50, [&] { trainer.step(batch); });
      // SAC update with the mixed minibatch drawn from a full 1M dataset and model buffer.
      rl::Sac<float> sac(cfg.sac, rng);
      sac.set_compute(compute);
      data::ReplayBuffer<float> real(task.obs, task.act, 1000000), model(task.obs, task.act, 1000000);
      {
        const auto fill = bench::random_transitions(task.obs, task.act, 100000);
        for (int i = 0; i < 10; ++i) {
          real.add_batch(fill.obs, fill.act, fill.reward, fill.next_obs, fill.done);
          model.add_batch(fill.obs, fill.act, fill.reward, fill.next_obs, fill.done);
        }
      }
      data::MixedSampler<float> sampler(cfg.real_fraction);
      data::TransitionBatch<float> sac_batch;
      sac_batch.resize(task.obs, task.act, cfg.batch_size);
      const double t_sac = time_per_call(reps, 50, [&] {
        sampler.sample(real, model, rng, sac_batch);
        sac.update(sac_batch, rng);
      });
      // One rollout of the preset's horizon (no termination: an upper bound).
      algo::ShapingConfig shaping = cfg.shaping;
      algo::LearnedMdp<float, envs::NeverTerminates> mdp(models, shaping, {});
      algo::Rollout<float, envs::NeverTerminates> rollout(cfg.rollout, mdp);
      data::ReplayBuffer<float> buffer(task.obs, task.act, 1000000);
      const double t_rollout = time_per_call(reps, 1, [&] { rollout.run(sac.actor(), real, buffer, rng); });
      // Evaluation: 10 episodes of 1000 steps, one batched actor call of 10 columns per step.
      typename rl::TanhGaussianActor<float>::Workspace ws;
      const Matrix<float> obs10 = Matrix<float>::Random(task.obs, cfg.eval_episodes);
      const double t_act = time_per_call(reps, 1000, [&] { sac.act(ws, obs10, true, rng); });
      const double t_env = env_step_seconds(task.name);
      const double t_eval = 1000 * (t_act + cfg.eval_episodes * t_env);

      const double phase1 = 500000 * t_model;
      const double per_epoch = 1000 * t_sac + t_rollout + t_eval;
      const double phase2 = 1000 * per_epoch;
      const double hours = (phase1 + phase2) / 3600;
      std::printf("\n%s shapes (observation %lld, action %lld; preset %s, k = %d):\n", task.name,
                  static_cast<long long>(task.obs), static_cast<long long>(task.act), task.preset, cfg.rollout.horizon);
      std::printf("  model step     %9.3f ms  x 500 000           = %6.2f h\n", t_model * 1e3, phase1 / 3600);
      std::printf("  SAC update     %9.3f ms  x 1 000 000         = %6.2f h\n", t_sac * 1e3, 1e6 * t_sac / 3600);
      std::printf("  rollout        %9.1f ms  x 1 000             = %6.2f h\n", t_rollout * 1e3, 1000 * t_rollout / 3600);
      std::printf("  evaluation     %9.1f ms  x 1 000             = %6.2f h   (actor %.3f ms per step of %d episodes; env %s)\n",
                  t_eval * 1e3, 1000 * t_eval / 3600, t_act * 1e3, cfg.eval_episodes,
                  t_env > 0 ? (std::to_string(t_env * 1e6) + " us per step").c_str() : "not measured: no MuJoCo in this build");
      std::printf("  evaluation share of an epoch: %.1f%% (the environment's physics: %.1f%%)\n", 100 * t_eval / per_epoch,
                  100 * 1000 * cfg.eval_episodes * t_env / per_epoch);
      std::printf("  projected run: %.2f h wall, %.2f core-hours (%d thread(s))\n", hours, hours * threads, threads);

      // The machine's floor: every product of the protocol at the peak rate, everything else free
      // (but the environment's own physics in evaluation, measured above).
      const double flops = 500000 * bench::model_step_flops(trainer, models, cfg.batch_size) +
                           1e6 * bench::sac_update_flops(sac, cfg.batch_size) +
                           1000.0 * cfg.rollout.horizon * bench::rollout_step_flops(sac.actor(), models, cfg.rollout.num_starts);
      const double env_hours = 1000.0 * 1000 * cfg.eval_episodes * t_env / 3600;
      const double gemm = gemm_rate * 1e9 * threads, fma = fma_rate * 1e9 * threads;
      std::printf("  products: %.3g FLOP in all (phase 1 %.3g, SAC %.3g, rollouts %.3g)\n", flops,
                  500000 * bench::model_step_flops(trainer, models, cfg.batch_size),
                  1e6 * bench::sac_update_flops(sac, cfg.batch_size),
                  1000.0 * cfg.rollout.horizon * bench::rollout_step_flops(sac.actor(), models, cfg.rollout.num_starts));
      std::printf("  floor at this backend's 256^3 rate (%.0f GFLOP/s per thread): %.2f core-hours\n", gemm_rate,
                  (flops / gemm / 3600 + env_hours) * threads);
      if (std::isfinite(fma_rate) && compute.training == nn::Precision::F32)
        std::printf("  floor at the FP32 FMA peak (%.0f GFLOP/s per thread): %.2f core-hours\n", fma_rate,
                    (flops / fma / 3600 + env_hours) * threads);
      std::printf("  achieved: %.0f%% of the backend-rate floor\n", 100 * (flops / gemm / 3600 + env_hours) / hours);
    }
    return 0;
  } catch (const InvalidArgument& e) {
    std::fprintf(stderr, "sdv_protocol_projection: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sdv_protocol_projection: error: %s\n", e.what());
    return 1;
  }
}
