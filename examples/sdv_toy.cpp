// The SDV paper's one-step toy tasks (appendix B): make the fixed dataset, train SDV and SDV-n
// (or all four variants) on it, and show where each deterministic policy acts at s = 0.78, what
// the real task pays there, what the learned model predicted, and the learned transition and
// guidance means across actions. The point to look for: SDV-n follows the transition model's
// extrapolation, SDV stays at the best action in the data.
#include <sdv/algo/sdv.hpp>
#include <sdv/data/toy_datasets.hpp>
#include <sdv/envs/toy.hpp>
#include <sdv/io/cli.hpp>

#include "build_info.hpp"
#include "threads_flag.hpp"
#include "wait_policy.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

using namespace sdv;

namespace {

/// What the trained models say about one action at state s, in raw units.
struct ModelView {
  double t_next = 0, t_reward = 0, g_next = 0, shaped = 0, q = 0;
};

/// `r_lo`, `r_hi`: the dataset's (scaled) reward range, which rollouts clip model rewards to.
template <class Env, class Term>
ModelView model_at(algo::SdvPipeline<Env, Term>& run, double s, double a, double r_lo, double r_hi) {
  auto& m = run.models();
  const double lambda = run.config().shaping.lambda;
  Matrix<float> x(2, 1);
  x << static_cast<float>(s), static_cast<float>(a);
  m.state_norm.normalize(x.topRows(1));
  models::GaussianMlp<float>::Workspace tws, gws;
  m.transition.forward(tws, x);
  m.guidance.forward(gws, x.topRows(1));
  Matrix<float> t_next = tws.mean.topRows(1), g_next = gws.mean;
  if (m.cfg.predict_delta) {
    t_next += x.topRows(1);
    g_next += x.topRows(1);
  }
  ModelView v;
  // Eq. 4 on T's mean (rollouts use its sample unless --penalty-on-mean), in normalised units.
  v.shaped = run.reward_scale().invert(std::clamp(static_cast<double>(tws.mean(1, 0)), r_lo, r_hi) -
                                       lambda * std::abs(static_cast<double>(t_next(0, 0) - g_next(0, 0))));
  m.state_norm.denormalize(t_next);
  m.state_norm.denormalize(g_next);
  v.t_next = t_next(0, 0);
  v.g_next = g_next(0, 0);
  v.t_reward = run.reward_scale().invert(static_cast<double>(tws.mean(1, 0)));
  // The critic sees raw states and actions.
  nn::Mlp<float>::Workspace qws;
  Matrix<float> qa(2, 1);
  qa << static_cast<float>(s), static_cast<float>(a);
  v.q = run.reward_scale().invert(static_cast<double>(run.sac().critic(0).forward(qws, qa)(0, 0)));
  return v;
}

struct Outcome {
  algo::Variant variant;
  std::uint64_t seed;
  double action, true_reward, model_reward, shaped, seconds;
  double t_peak, shaped_peak;  // argmax over a 0.005 grid of T's (unclipped) reward mean and of `shaped`
};

/// One character per column of `width` over [lo, hi]; later marks overwrite earlier ones.
std::string strip(double lo, double hi, int width, const std::vector<std::pair<double, char>>& marks) {
  std::string line(static_cast<std::size_t>(width), ' ');
  for (const auto& [v, c] : marks) {
    const int i = static_cast<int>(std::lround((v - lo) / (hi - lo) * (width - 1)));
    line[static_cast<std::size_t>(std::clamp(i, 0, width - 1))] = c;
  }
  return line;
}

/// The data action closest to `a` (the data's action range, for B.1, is an interval).
using NearestDataAction = double (*)(double);

template <class Env>
void print_models(algo::SdvPipeline<Env, typename Env::Termination>& run, const Env& env, double policy_a,
                  NearestDataAction nearest, double r_lo, double r_hi) {
  constexpr double lo = -0.6, hi = 1.2;
  constexpr int width = 46;
  std::printf("     a   true  T s'   T r    g s'  shaped  Q     %-*s\n", width,
              "o true mean, T transition mean, g guidance mean");
  for (int i = 0; i <= 40; ++i) {
    const double a = -1.0 + 0.05 * i;
    const ModelView v = model_at(run, envs::kToyState, a, r_lo, r_hi);
    const double t = env.mean_next_state(a);
    const bool in_data = std::abs(nearest(a) - a) < 1e-9;
    const bool near_policy = std::abs(a - policy_a) <= 0.025;
    std::printf("%6.2f%s %6.3f %6.3f %6.3f %6.3f %6.3f %6.3f |%s|%s\n", a, in_data ? "*" : " ", t, v.t_next,
                v.t_reward, v.g_next, v.shaped, v.q,
                strip(lo, hi, width, {{v.g_next, 'g'}, {t, 'o'}, {v.t_next, 'T'}}).c_str(),
                near_policy ? " <- policy" : "");
  }
  std::printf("       (* data action; plot spans s' in [%.1f, %.1f]; shaped: T's reward clipped to the data's\n"
              "        range minus lambda |T s' - g s'|; Q: SAC's first critic)\n", lo, hi);
}

template <class Env>
int run_task(const io::Cli& cli, const Env& env, const data::Dataset& ds, NearestDataAction nearest) {
  using Term = typename Env::Termination;
  std::vector<algo::Variant> variants = {algo::Variant::Sdv, algo::Variant::SdvN};
  if (cli.has("variants")) variants = {algo::Variant::Sdv, algo::Variant::SdvB, algo::Variant::SdvP, algo::Variant::SdvN};
  const auto first_seed = static_cast<std::uint64_t>(cli.integer("seed", 0));
  const int seeds = static_cast<int>(cli.integer("seeds", 1, 1000));
  const bool quiet = cli.has("quiet");
  std::vector<Outcome> outcomes;
  for (int si = 0; si < seeds; ++si) {
    const std::uint64_t seed = first_seed + static_cast<std::uint64_t>(si);
    for (const auto variant : variants) {
      algo::SdvConfig cfg = algo::make_config(1, 1, env.name());
      if (cli.has("model-steps")) cfg.model_steps = cli.integer("model-steps", 0);
      if (cli.has("epochs")) cfg.epochs = cli.integer("epochs", 1);
      if (cli.has("steps-per-epoch")) cfg.steps_per_epoch = cli.integer("steps-per-epoch", 1);
      if (cli.has("rollout-batch")) cfg.rollout.num_starts = cli.integer("rollout-batch", 1);
      if (cli.has("lambda")) cfg.shaping.lambda = cli.num("lambda", 0, 1e6);
      if (cli.has("alpha")) cfg.alpha = cli.num("alpha", -1e6, 1e6);
      if (cli.has("f")) cfg.real_fraction = cli.num("f", 0, 1);
      if (cli.has("width"))
        cfg.models.transition_width = cfg.models.guidance_width = cfg.value.width = cfg.sac.actor_width =
            cfg.sac.critic_width = cli.integer("width", 1, 1 << 16);
      if (cli.has("model-lr")) cfg.model_lr = cli.num("model-lr", 1e-12, 1);
      if (cli.has("penalty-on-mean")) cfg.shaping.use_mean_next_state = true;
      cfg.apply_variant(variant);  // after the overrides: SDV-n keeps alpha = lambda = 0
      cfg.seed = seed;
      const auto t0 = std::chrono::steady_clock::now();
      algo::SdvPipeline<Env, Term> run(cfg, ds, env, Env::termination());
      run.train_models();
      run.train_policy();
      const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      Eigen::VectorXd obs(1), act;
      obs(0) = envs::kToyState;
      Rng unused(0);  // deterministic actions draw nothing
      run.sac().act(obs, act, true, unused);
      const double r_lo = run.reward_scale().apply(ds.rewards.minCoeff());
      const double r_hi = run.reward_scale().apply(ds.rewards.maxCoeff());
      const ModelView v = model_at(run, envs::kToyState, act(0), r_lo, r_hi);
      double t_peak = -1, shaped_peak = -1, t_best = -1e300, shaped_best = -1e300;
      for (int i = 0; i <= 400; ++i) {
        const double a = -1.0 + 0.005 * i;
        const ModelView w = model_at(run, envs::kToyState, a, r_lo, r_hi);
        if (w.t_reward > t_best) t_best = w.t_reward, t_peak = a;
        if (w.shaped > shaped_best) shaped_best = w.shaped, shaped_peak = a;
      }
      outcomes.push_back({variant, seed, act(0), env.mean_next_state(act(0)), v.t_reward, v.shaped, secs, t_peak,
                          shaped_peak});
      std::printf("\n%s seed %llu (alpha %g, lambda %g): action %.4f  true E[r] %.4f  model r %.4f  shaped %.4f  "
                  "(%.1fs)\n",
                  algo::to_string(variant), static_cast<unsigned long long>(seed), run.config().alpha,
                  run.config().shaping.lambda, act(0), env.mean_next_state(act(0)), v.t_reward, v.shaped, secs);
      if (!quiet) print_models(run, env, act(0), nearest, r_lo, r_hi);
      std::fflush(stdout);
    }
  }
  std::printf("\n%-6s %5s %9s %9s %9s %9s %7s %7s %s\n", "variant", "seed", "action", "true E[r]", "model r",
              "shaped", "T peak", "sh peak", "nearest data action");
  for (const auto& o : outcomes) {
    const double d = nearest(o.action);
    std::printf("%-7s %5llu %9.4f %9.4f %9.4f %9.4f %7.3f %7.3f %.3f (%+.3f)\n", algo::to_string(o.variant),
                static_cast<unsigned long long>(o.seed), o.action, o.true_reward, o.model_reward, o.shaped, o.t_peak,
                o.shaped_peak, d, o.action - d);
  }
  const auto ref = env.reference_returns();
  std::printf("reference: uniform action %.4f, best in data %.4f\n", ref.random, ref.expert);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  sdv::programs::wait_passively_unless_chosen(argv);  // first: it may start the program again
  return io::run_main("sdv_toy", [&] {
    io::Cli cli("sdv_toy",
                "The SDV paper's one-step toy tasks (appendix B): train SDV and SDV-n on the fixed\n"
                "dataset and print each policy's action at s = 0.78, its true and model-predicted\n"
                "reward, and the learned transition and guidance means across actions.");
    cli.option("task", "discrete", "discrete (B.2) or continuous (B.1)")
        .option("seed", "0", "first training seed")
        .option("seeds", "1", "number of seeds, from --seed on")
        .option("dataset-seed", "0", "seed of the dataset's noise")
        .option("discrete-std", "0.1", "B.2's next-state noise std (authors' code 0.1, appendix 0.2)")
        .option("model-steps", "", "phase-1 steps (default: the toy preset's)")
        .option("epochs", "", "phase-2 epochs (default: the toy preset's)")
        .option("steps-per-epoch", "", "SAC updates per epoch (default: the toy preset's)")
        .option("rollout-batch", "", "model rollouts per epoch (default: the toy preset's)")
        .option("width", "", "width of every network (default: the toy preset's 64)")
        .option("model-lr", "", "learning rate of T and g (default: the toy preset's)")
        .option("lambda", "", "penalty coefficient for the variants that use one (default: preset)")
        .option("alpha", "", "advantage weight for the variants that use one (default: 10)")
        .option("f", "", "fraction of real data in SAC batches (default: preset)")
        .option("threads", "1", "Eigen threads")
        .flag("penalty-on-mean", "penalise T's mean next state instead of its sample")
        .flag("variants", "run all four variants (sdv, sdv-b, sdv-p, sdv-n), not only sdv and sdv-n")
        .flag("quiet", "print only the results, not the model tables");
    {  // --help shows the values that run (both toy presets share these)
      const algo::SdvConfig p = algo::make_config(1, 1, "toy-discrete");
      cli.show_default("model-steps", to_text(p.model_steps)).show_default("epochs", to_text(p.epochs))
          .show_default("steps-per-epoch", to_text(p.steps_per_epoch))
          .show_default("rollout-batch", to_text(p.rollout.num_starts))
          .show_default("width", to_text(p.models.transition_width)).show_default("model-lr", to_text(p.model_lr))
          .show_default("lambda", to_text(p.shaping.lambda)).show_default("alpha", to_text(p.alpha))
          .show_default("f", to_text(p.real_fraction));
    }
    cli.version(programs::build_info());
    if (!cli.parse(argc, argv)) return 0;
    programs::use_threads_flag(cli);
    const envs::ToyTask task = envs::toy_task_from_string(cli.str("task"));
    Rng data_rng(static_cast<std::uint64_t>(cli.integer("dataset-seed", 0)));
    const double std_b2 = cli.num("discrete-std", 1e-6, 10);
    const data::Dataset ds = data::make_toy_dataset(task, data_rng, std_b2);
    std::printf("%s: %lld transitions, all from s = %.2f, all terminal; mean reward %.4f\n", envs::to_string(task),
                static_cast<long long>(ds.size()), envs::kToyState, ds.rewards.mean());
    if (task == envs::ToyTask::Discrete)
      return run_task(cli, envs::ToyDiscrete(std_b2), ds, [](double a) {
        double best = envs::ToyDiscrete::kDataActions.front();
        for (double d : envs::ToyDiscrete::kDataActions)
          if (std::abs(d - a) < std::abs(best - a)) best = d;
        return best;
      });
    return run_task(cli, envs::ToyContinuous(), ds, [](double a) {
      return std::clamp(a, envs::ToyContinuous::kDataActionMin, envs::ToyContinuous::kDataActionMax);
    });
  });
}
