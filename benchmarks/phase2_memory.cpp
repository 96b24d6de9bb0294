// Peak resident memory of an SDV phase-2 run at scale: a 1M-transition dataset (observation
// 17, action 6) and a model buffer filled to its 1M capacity by 50 000-state rollouts.
// Prints VmHWM and exits non-zero above the limit (default 1024 MB).
#include <sdv/algo/sdv.hpp>
#include <sdv/io/cli.hpp>

#include <cstdio>
#include <fstream>
#include <string>

using namespace sdv;

namespace {
// A stand-in environment with the MuJoCo shapes: only evaluation touches it.
struct LinearEnv {
  Index obs_dim() const { return 17; }
  Index act_dim() const { return 6; }
  int max_episode_steps() const { return 10; }
  std::string name() const { return "linear17"; }
  envs::ReferenceReturns reference_returns() const { return {-10.0, 0.0}; }
  void reset(Rng& rng, Eigen::VectorXd& obs) {
    obs = Eigen::VectorXd::NullaryExpr(17, [&] { return rng.normal(); });
    s_ = obs;
    t_ = 0;
  }
  envs::StepResult step(const Eigen::VectorXd& a, Eigen::VectorXd& next) {
    s_ = 0.9 * s_;
    s_.head(6) += 0.1 * a;
    next = s_;
    ++t_;
    return {-s_.squaredNorm(), false, t_ >= 10};
  }
  Eigen::VectorXd s_;
  int t_ = 0;
};

double peak_rss_mb() {
  std::ifstream in("/proc/self/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  return -1;
}
}  // namespace

int main(int argc, char** argv) {
  return io::run_main("sdv_phase2_memory", [&] {
    io::Cli cli("sdv_phase2_memory", "Peak memory of a phase-2 run with a 1M dataset and a full 1M model buffer.");
    cli.option("transitions", "1000000", "dataset size").option("limit-mb", "1024", "fail above this peak RSS");
    if (!cli.parse(argc, argv)) return 0;
    const Index n = cli.integer("transitions", 1000, 100000000);
    auto cfg = algo::make_config(17, 6, "hopper-medium");
    cfg.model_steps = 0;  // phase 2 only: untrained models generate just as much data
    cfg.model_buffer_capacity = 1000000;
    cfg.rollout.num_starts = 50000;
    cfg.rollout.horizon = 1;
    cfg.epochs = 1000000 / 50000 + 1;  // the buffer is full and has wrapped
    cfg.steps_per_epoch = 10;
    cfg.eval_every = 1000000;
    cfg.eval_episodes = 1;
    cfg.reward_scaling = algo::RewardScaling::None;
    std::unique_ptr<algo::SdvPipeline<LinearEnv, envs::NeverTerminates>> run;
    {
      data::Dataset d;
      Rng rng(1);
      d.observations = Eigen::MatrixXd::NullaryExpr(17, n, [&] { return rng.normal(); });
      d.next_observations = Eigen::MatrixXd::NullaryExpr(17, n, [&] { return rng.normal(); });
      d.actions = Eigen::MatrixXd::NullaryExpr(6, n, [&] { return rng.uniform(-1, 1); });
      d.rewards = Eigen::VectorXd::NullaryExpr(n, [&] { return rng.normal(); });
      d.terminals.assign(static_cast<std::size_t>(n), 0);
      d.timeouts.assign(static_cast<std::size_t>(n), 0);
      for (Index i = 999; i < n; i += 1000) d.timeouts[static_cast<std::size_t>(i)] = 1;
      run = std::make_unique<algo::SdvPipeline<LinearEnv, envs::NeverTerminates>>(cfg, d, LinearEnv{}, envs::NeverTerminates{});
      std::printf("dataset of %lld transitions loaded; peak so far %.0f MB\n", static_cast<long long>(n), peak_rss_mb());
    }  // the pipeline keeps float copies: the caller's double-precision dataset is freed here
    run->train_models();
    run->train_policy();
    const double peak = peak_rss_mb();
    std::printf("phase 2: %lld epochs, model buffer 1000000; peak resident memory %.0f MB (limit %.0f MB)\n",
                static_cast<long long>(cfg.epochs), peak, cli.num("limit-mb", 1));
    return peak <= cli.num("limit-mb", 1) ? 0 : 1;
  });
}
