// Online SAC on a built-in environment, with periodic deterministic evaluation, a progress line
// and a CSV log. The proof that sdv's SAC is right before it is used offline.
#include <sdv/envs/builtin.hpp>
#include <sdv/io/cli.hpp>
#include <sdv/io/compute_flags.hpp>
#include <sdv/nn/parameter_file.hpp>
#include <sdv/rl/online_trainer.hpp>

#include "build_info.hpp"
#include "threads_flag.hpp"
#include "wait_policy.hpp"

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>

using namespace sdv;

namespace {
template <envs::Environment Env>
int run(Env env, const io::Cli& cli) {
  rl::SacConfig sc;
  sc.obs_dim = env.obs_dim();
  sc.act_dim = env.act_dim();
  sc.batch_size = cli.integer("batch-size", 1, 1 << 20);
  sc.actor_lr = sc.critic_lr = sc.alpha_lr = cli.num("lr", 1e-8, 1);
  sc.gamma = cli.num("gamma", 0, 1);
  sc.tau = cli.num("tau", 0, 1);
  sc.actor_width = sc.critic_width = cli.integer("hidden", 1, 1 << 16);
  rl::OnlineConfig oc;
  oc.total_steps = cli.integer("steps", 1);
  oc.start_steps = cli.integer("start-steps", 0);
  oc.eval_every = cli.integer("eval-every", 1);
  oc.eval_episodes = static_cast<int>(cli.integer("eval-episodes", 1, 100000));
  // Capped: the buffer is allocated up front, and 1e8 transitions of Pendulum are already 3.6 GB.
  oc.buffer_capacity = std::min<std::int64_t>(oc.total_steps, cli.integer("buffer", 1, 100000000));
  const auto seed = static_cast<std::uint64_t>(cli.integer("seed", 0));
  // Output files must be writable before training, not found unwritable after it.
  if (!cli.str("save-policy").empty()) io::check_output_file(cli.str("save-policy"), "--save-policy", "sdv_online_sac");
  if (!cli.str("csv").empty()) io::check_output_file(cli.str("csv"), "--csv", "sdv_online_sac");

  Rng init(seed);
  rl::Sac<float> sac(sc, init);
  sac.set_compute(io::compute_from_flags(cli));
  data::ReplayBuffer<float> buffer(sc.obs_dim, sc.act_dim, oc.buffer_capacity);
  rl::OnlineRngs rngs(seed);
  const std::string csv_path = cli.str("csv");
  std::ofstream csv;
  if (!csv_path.empty()) {
    csv.open(csv_path);
    if (!csv) throw IoError("cannot open CSV log for writing", csv_path);
    csv << "step,episodes,eval_return_mean,eval_return_std,normalised_score,critic_loss,actor_loss,alpha_loss,alpha,entropy,q_mean,elapsed_s\n";
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::printf("sdv_online_sac: %s, %lld steps, seed %llu\n", env.name().c_str(),
              static_cast<long long>(oc.total_steps), static_cast<unsigned long long>(seed));
  const auto last = rl::train_online(env, sac, buffer, oc, rngs, [&](const rl::OnlineProgress& p) {
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double eta = el / static_cast<double>(p.step) * static_cast<double>(oc.total_steps - p.step);
    std::printf("step %7lld  eval %9.2f +- %7.2f  (score %6.1f)  critic %8.4f  actor %9.4f  alpha %.4f  %6.1fs  eta %5.0fs\n",
                static_cast<long long>(p.step), p.eval.mean, p.eval.stddev, p.eval.normalized_mean,
                p.losses.critic_loss, p.losses.actor_loss, p.losses.alpha, el, eta);
    std::fflush(stdout);
    if (csv) {
      csv << p.step << ',' << p.episodes << ',' << p.eval.mean << ',' << p.eval.stddev << ','
          << p.eval.normalized_mean << ',' << p.losses.critic_loss << ',' << p.losses.actor_loss << ','
          << p.losses.alpha_loss << ',' << p.losses.alpha << ',' << p.losses.entropy << ','
          << p.losses.q_mean << ',' << el << '\n';
      csv.flush();
    }
    return true;
  });
  const std::string policy = cli.str("save-policy");
  if (!policy.empty()) {
    nn::save_parameters(policy, sac.actor(), "tanh_gaussian_actor");
    std::printf("policy saved to %s\n", policy.c_str());
  }
  if (!csv_path.empty()) std::printf("log written to %s\n", csv_path.c_str());
  std::printf("final evaluation return %.2f +- %.2f over %d episodes\n", last.eval.mean, last.eval.stddev,
              oc.eval_episodes);
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  sdv::programs::wait_passively_unless_chosen(argv);  // first: it may start the program again
  return io::run_main("sdv_online_sac", [&] {
    io::Cli cli("sdv_online_sac", "Train SAC online on a built-in environment and log evaluations.");
    cli.option("env", "pendulum", "environment: " + envs::builtin_environment_names())
        .option("steps", "20000", "environment steps")
        .option("start-steps", "1000", "uniform random actions before learning starts")
        .option("eval-every", "1000", "steps between evaluations")
        .option("eval-episodes", "10", "episodes per evaluation (deterministic policy)")
        .option("seed", "0", "random seed")
        .option("batch-size", "256", "SAC minibatch size")
        .option("lr", "3e-4", "learning rate (actor, critics, alpha)")
        .option("gamma", "0.99", "discount")
        .option("tau", "0.005", "Polyak coefficient for target critics")
        .option("hidden", "256", "hidden width of actor and critics (2 layers each)")
        .option("buffer", "1000000", "replay buffer capacity (at most 1e8)")
        .option("threads", "1", "threads for batched maths")
        .option("csv", "", "write a CSV log of evaluations and losses to this file")
        .option("save-policy", "", "write the trained actor to this parameter file");
    io::declare_compute_flags(cli);
    cli.version(programs::build_info());
    if (!cli.parse(argc, argv)) return 0;
    programs::use_threads_flag(cli);
    const std::string env = cli.str("env");
    return envs::with_builtin_environment(env, [&](auto e, auto /*termination*/) { return run(std::move(e), cli); });
  });
}
