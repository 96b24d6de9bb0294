// sdv_fit_info --models FILE --dataset FILE: what a phase-1 fit (fit.bin, or a models.bin) has
// learnt, per state dimension, measured on a dataset: how well T and g predict the data, and the
// double-validation penalty (Eq. 4) on the data's own transitions against the reward it competes
// with. --compare FILE2 puts a second fit of the same data beside it (e.g. alpha = 10 against
// alpha = 0: how far the advantage weighting moved each model). --policy FILE runs a trained
// policy in the environment and measures the fit on the policy's own transitions beside the data's:
// the learned MDP a policy trains in is only as good as the models off the data, where it acts.
// Exit codes: 0 done; 2 bad arguments or files.
#include <sdv/algo/guidance_follower.hpp>
#include <sdv/algo/model_errors.hpp>
#include <sdv/algo/policy.hpp>
#include <sdv/algo/sdv.hpp>
#include <sdv/collect/d4rl_collect.hpp>
#include <sdv/data/d4rl_hdf5.hpp>
#include <sdv/data/minari_hdf5.hpp>
#include <sdv/envs/builtin.hpp>
#include <sdv/io/cli.hpp>
#include <sdv/io/json.hpp>
#include <sdv/io/models_file.hpp>

#include "build_info.hpp"
#include "wait_policy.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>

using namespace sdv;

namespace {

struct LoadedModels {
  algo::SdvModels<float> models;
  io::ModelsFileInfo info;  // the fit's scalars (absent for a models.bin) and the recorded reward scale
};

LoadedModels load_models(const std::string& path, const algo::SdvConfig& cfg, const data::Dataset& ds) {
  Rng unused(0);
  LoadedModels m{algo::SdvModels<float>(cfg.models, data::Normalizer<float>(ds.obs_dim()), unused), {}};
  m.info = io::load_models_file(path, m.models);
  // A fit of other data would give numbers about nothing: its normaliser must be this dataset's;
  // and a fit of another reward scale would compare the penalty with rewards in other units.
  const algo::SdvModels<float> expected(cfg.models, algo::state_normalizer<float>(cfg, ds), unused);
  algo::check_models_match(expected, m.models, path);
  algo::check_reward_scale(algo::reward_scale_for(cfg, ds), m.info.reward_scale, path);
  return m;
}

/// The settings that shape the models and their units, where the run changed its preset's.
void apply_run_settings(const io::Cli& cli, algo::SdvConfig& c) {
  const auto given = [&](const char* f) { return cli.has(f); };
  if (given("lambda")) c.shaping.lambda = cli.num("lambda", 0, 1e6);
  if (given("t-width")) c.models.transition_width = cli.integer("t-width", 1, 1 << 16);
  if (given("t-depth")) c.models.transition_depth = static_cast<int>(cli.integer("t-depth", 1, 64));
  if (given("g-width")) c.models.guidance_width = cli.integer("g-width", 1, 1 << 16);
  if (given("g-depth")) c.models.guidance_depth = static_cast<int>(cli.integer("g-depth", 1, 64));
  if (given("predict-delta")) c.models.predict_delta = cli.integer("predict-delta", 0, 1) == 1;
  if (given("normalize")) c.normalize_states = cli.integer("normalize", 0, 1) == 1;
  if (given("variance")) {
    c.models.variance = models::variance_mode_from_string(cli.str("variance"), "--variance", "sdv_fit_info");
  }
  algo::set_reward_scaling(c, cli.has("reward-scaling") ? std::optional(cli.str("reward-scaling")) : std::nullopt,
                           cli.has("reward-scale") ? std::optional(cli.num("reward-scale")) : std::nullopt, "sdv_fit_info");
}

std::string fmt(double x, const char* f = "%.4f") {
  char b[32];
  std::snprintf(b, sizeof b, f, x);
  return b;
}

/// Fraction of a dataset's action entries at the bounds (|a| >= 0.99): tanh saturated.
double at_bound(const data::Dataset& d) {
  return d.actions.size() ? static_cast<double>((d.actions.array().abs() >= 0.99).count()) /
                                static_cast<double>(d.actions.size())
                          : 0.0;
}

/// RMS over the state dimensions of T's per-dimension errors (the reward, last, left out).
double state_rms(const algo::ModelErrors& e) {
  double s = 0;
  for (std::size_t k = 0; k + 1 < e.t_rms.size(); ++k) s += e.t_rms[k] * e.t_rms[k];
  return e.t_rms.size() > 1 ? std::sqrt(s / static_cast<double>(e.t_rms.size() - 1)) : 0.0;
}

/// The fit on the data's transitions and on a policy's own, side by side (--policy).
struct PolicyCheck {
  std::string path;
  Index steps = 0, episodes = 0, falls = 0;
  double mean_score = 0;  // normalised score of the mean return of its complete episodes
  algo::ModelErrors errors;  // the fit on the policy's transitions
  algo::TerminationAgreement ends_data, ends_policy;
  double bound_data = 0, bound_policy = 0;  // action entries at the bounds
};

template <class Env, class Term>
PolicyCheck check_policy(const std::string& path, Index steps, const LoadedModels& m, Env env, const Term& term,
                         const data::Dataset& ds, const data::RewardScale& rs, const algo::ShapingConfig& shaping,
                         Index samples, std::uint64_t seed) {
  const algo::Policy policy = algo::load_policy(path);
  if (policy.obs_dim() != ds.obs_dim() || policy.act_dim() != ds.act_dim())
    throw InvalidArgument("policy and dataset dimensions disagree", path,
                          "obs " + to_text(ds.obs_dim()) + ", act " + to_text(ds.act_dim()) + " (dataset)",
                          "obs " + to_text(policy.obs_dim()) + ", act " + to_text(policy.act_dim()) + " (policy)");
  if (env.obs_dim() != ds.obs_dim() || env.act_dim() != ds.act_dim())
    throw InvalidArgument("environment and dataset dimensions disagree", "--env " + env.name(),
                          "obs " + to_text(ds.obs_dim()) + ", act " + to_text(ds.act_dim()) + " (dataset)",
                          "obs " + to_text(env.obs_dim()) + ", act " + to_text(env.act_dim()) + " (environment)");
  PolicyCheck c;
  c.path = path;
  rl::TanhGaussianActor<float>::Workspace ws;
  Rng rng(seed);
  // Deterministic actions, tanh(mean), as sdv_train's evaluation takes them.
  const data::Dataset own = data::collect_policy(
      env, [&](const Eigen::VectorXd& obs, Eigen::VectorXd& action) {
        policy.act(ws, obs, nullptr);
        action = ws.action.col(0).cast<double>();
      },
      steps, rng, "policy");
  c.steps = own.size();
  c.episodes = static_cast<Index>(data::episodes(own).size());
  for (auto t : own.terminals) c.falls += t;
  // The score over the complete episodes, as a dataset's level: the step budget cuts the last.
  c.mean_score = envs::normalized_score(data::mean_complete_episode_return(own), env.reference_returns());
  c.errors = algo::measure_model_errors(m.models, own, rs, shaping, own.size(), seed);
  c.ends_data = algo::measure_termination_agreement(m.models, ds, term, samples, seed);
  c.ends_policy = algo::measure_termination_agreement(m.models, own, term, own.size(), seed);
  c.bound_data = at_bound(ds);
  c.bound_policy = at_bound(own);
  return c;
}

/// "k of n (p%)".
std::string share(Index k, Index n) {
  const double pct = n ? 100.0 * static_cast<double>(k) / static_cast<double>(n) : 0.0;
  return to_text(k) + " of " + to_text(n) + (n ? " (" + fmt(pct, "%.1f") + "%)" : "");
}

}  // namespace

int main(int argc, char** argv) {
  sdv::programs::wait_passively_unless_chosen(argv);  // first: it may start the program again
  return io::run_main("sdv_fit_info", [&] {
    io::Cli cli("sdv_fit_info",
                "Per state dimension, how well a phase-1 fit's transition model T and guidance model g predict a\n"
                "dataset (RMS of each model's mean minus the data, in the models' normalised units, and in raw\n"
                "units through the normaliser's std), and the penalty lambda * ||mu_g(s) - s'|| of Eq. 4 on the\n"
                "data's own transitions (s' the data's next state, a sample of T, T's mean) against the reward\n"
                "in the same units. The guidance model does not see the action: its error on the data is the\n"
                "spread of s' that the behaviour's action noise causes, a floor under the penalty of a policy\n"
                "that acts as the data does. --policy runs a policy trained on the fit in the environment and\n"
                "measures the same on its own transitions, where the learned MDP is off the data: T's error,\n"
                "the penalty, actions at the bounds, and whether the rollouts' termination function on T's\n"
                "next state ends the episodes the environment ended. The model flags must be the run's (its\n"
                "config.json), else the file is refused naming what differs.");
    cli.option("models", "", "a fit.bin or models.bin written by sdv_train")
        .option("dataset", "", "the D4RL-layout HDF5 file (or Minari dataset) the fit was trained on")
        .option("preset", "", "the run's preset (architectures, normalisation, reward scaling, lambda); default: "
                              "<env>-<kind> from the dataset's metadata")
        .option("lambda", "", "penalty coefficient (default: the preset's)")
        .option("t-width", "", "transition model width, as the run's (default: the preset's)")
        .option("t-depth", "", "transition model hidden layers (default: the preset's)")
        .option("g-width", "", "guidance model width (default: the preset's)")
        .option("g-depth", "", "guidance model hidden layers (default: the preset's)")
        .option("variance", "", "independent | dependent (default: the preset's)")
        .option("predict-delta", "", "1: the models predict s' - s (default: the preset's)")
        .option("normalize", "", "1: the run standardised states (default: the preset's)")
        .option("reward-scaling", "", "none | iql | maxabs | fixed (default: the preset's)")
        .option("reward-scale", "", "the factor of --reward-scaling fixed, as the run had it (given alone, it implies fixed)")
        .option("penalty-norm", "l2", "l2 | l1, as sdv_train's --penalty-norm")
        .option("samples", "20000", "transitions measured, evenly spaced over the dataset")
        .option("compare", "", "a second fit.bin or models.bin of the same data, shown beside the first")
        .option("follow", "0", "episodes of g's follower in the environment: each step the action whose T-predicted next "
                               "state is nearest g's mean (0: off)")
        .option("env", "", "environment for --follow and --policy (default: the dataset's, from its metadata)")
        .option("candidates", "512", "candidate actions per search round of the follower (3 rounds)")
        .option("policy", "", "a policy.bin trained on this fit: measure the fit on the policy's own transitions in the "
                              "environment (deterministic actions, as evaluation), beside the data's")
        .option("policy-steps", "10000", "environment steps of --policy (episodes restart as they end)")
        .option("seed", "0", "seed of T's samples and of the follower's and the policy's episodes")
        .option("json", "", "also write the figures to this JSON file");
    cli.version(programs::build_info());
    if (!cli.parse(argc, argv)) return 0;
    // Every flag's value is checked before any file is read.
    algo::SdvConfig probe = algo::make_config(1, 1, "");
    apply_run_settings(cli, probe);
    const std::string norm_name = cli.str("penalty-norm");
    if (norm_name != "l2" && norm_name != "l1")
      throw InvalidArgument("unknown --penalty-norm '" + norm_name + "'", "sdv_fit_info", "l2 or l1", norm_name);
    const Index samples = cli.integer("samples", 1, 100000000);
    const int follow = static_cast<int>(cli.integer("follow", 0, 1000000));
    const Index policy_steps = cli.integer("policy-steps", 1, 100000000);
    const Index candidates = cli.integer("candidates", 1, 1 << 20);
    const auto seed = static_cast<std::uint64_t>(cli.integer("seed", 0, INT64_MAX));
    const std::string out_json = cli.str("json");
    if (cli.has("json")) io::check_output_file(out_json, "--json", "sdv_fit_info");
    for (const char* required : {"models", "dataset"})
      if (cli.str(required).empty())
        throw InvalidArgument(std::string("--") + required + " is required", "sdv_fit_info",
                              std::string("--") + required + " FILE", "nothing");

    const std::string source = cli.str("dataset");
    const data::Dataset ds = data::is_minari_hdf5(source) ? data::load_minari_hdf5(source) : data::load_d4rl_hdf5(source);
    std::string preset = cli.str("preset");
    if (preset.empty()) {
      std::string env = ds.metadata.env.substr(0, ds.metadata.env.find('-'));
      preset = env + "-" + ds.metadata.kind;
      if (!algo::task_presets().count(preset))
        throw InvalidArgument("no preset for the dataset's metadata; give --preset", source, algo::preset_names(),
                              "env '" + ds.metadata.env + "', kind '" + ds.metadata.kind + "'");
    } else if (!algo::task_presets().count(preset)) {
      throw InvalidArgument("unknown --preset '" + preset + "'", "sdv_fit_info", algo::preset_names(), preset);
    }
    algo::SdvConfig cfg = algo::make_config(ds.obs_dim(), ds.act_dim(), preset);
    apply_run_settings(cli, cfg);
    cfg.shaping.norm = algo::penalty_norm_from_string(norm_name);

    const LoadedModels a = load_models(cli.str("models"), cfg, ds);
    const data::RewardScale rs = algo::reward_scale_for(cfg, ds);
    const algo::ModelErrors e = algo::measure_model_errors(a.models, ds, rs, cfg.shaping, samples, seed);
    std::optional<LoadedModels> b;
    std::optional<algo::ModelDistance> dist;
    if (!cli.str("compare").empty()) {
      b = load_models(cli.str("compare"), cfg, ds);
      dist = algo::measure_model_distance(a.models, b->models, ds, samples);
    }
    // g's follower, for each fit, in the environment the data came from.
    std::vector<algo::FollowerResult> followed;
    std::string env_name = cli.str("env");
    if (env_name.empty() && (follow > 0 || cli.has("policy")))
      env_name = ds.metadata.env.substr(0, ds.metadata.env.find('-'));
    std::optional<PolicyCheck> pc;
    if (cli.has("policy")) {
      pc = envs::with_builtin_environment(env_name, [&](auto env, auto term) {
        return check_policy(cli.str("policy"), policy_steps, a, std::move(env), term, ds, rs, cfg.shaping, samples, seed);
      });
    }
    if (follow > 0) {
      algo::FollowerConfig fc;
      fc.candidates = candidates;
      fc.norm = cfg.shaping.norm;
      for (const LoadedModels* m : {&a, b ? static_cast<const LoadedModels*>(&*b) : nullptr}) {
        if (!m) continue;
        Rng rng(seed);
        followed.push_back(envs::with_builtin_environment(env_name, [&](auto env, auto) {
          return algo::evaluate_follower(m->models, env, follow, fc, rng);
        }));
      }
    }

    const Index O = ds.obs_dim();
    std::cout << "models:      " << cli.str("models") << "\n";
    std::cout << "reward:      scaled by " << rs.scale << (rs.shift != 0 ? " + shift " + fmt(rs.shift) : std::string())
              << " (" << algo::to_string(cfg.reward_scaling) << "; "
              << (a.info.reward_scale ? "the file records the same" : "the file, written before fit format 2, records none")
              << ")\n";
    if (a.info.fit) {
      const auto& f = *a.info.fit;
      const auto& d = f.diagnostics;
      std::cout << "phase 1:     " << algo::to_string(static_cast<algo::Variant>(f.variant)) << ", alpha " << f.alpha
                << ", " << f.steps_done << " of " << f.model_steps << " steps"
                << (f.converged ? " (ended by the convergence criteria)" : "") << ", " << fmt(f.phase1_seconds, "%.0f")
                << " s\n";
      if (std::isfinite(d.v_mean))
        std::cout << "             mean V " << fmt(d.v_mean, "%.2f") << ", mean Q " << fmt(d.q_mean, "%.2f")
                  << ", weights at w_max: T " << fmt(d.t_at_cap, "%.3f") << ", g " << fmt(d.g_at_cap, "%.3f") << "\n";
      else
        std::cout << "             no value functions (alpha 0: unweighted likelihood)\n";
    }
    std::cout << "dataset:     " << source << " (" << ds.size() << " transitions, " << e.transitions
              << " measured), preset " << preset << "\n\n"
              << "dim   data std   T rms (norm.)   g rms (norm.)   g rms (raw)   share of g's sq. error"
              << (dist ? "   |mu_T - mu_T'|   |mu_g - mu_g'|" : "") << (pc ? "   T rms on the policy's" : "") << "\n";
    double g_total = 0;
    for (double x : e.g_rms) g_total += x * x;
    for (Index k = 0; k < O; ++k) {
      const auto i = static_cast<std::size_t>(k);
      char line[200];
      std::snprintf(line, sizeof line, "%3ld   %8.4f   %13.4f   %13.4f   %11.4f   %22.3f", static_cast<long>(k),
                    e.state_std[i], e.t_rms[i], e.g_rms[i], e.g_rms[i] * e.state_std[i],
                    g_total > 0 ? e.g_rms[i] * e.g_rms[i] / g_total : 0.0);
      std::cout << line;
      if (dist) {
        std::snprintf(line, sizeof line, "   %14.4f   %14.4f", dist->t_rms[i], dist->g_rms[i]);
        std::cout << line;
      }
      if (pc) {
        std::snprintf(line, sizeof line, "   %22.4f", pc->errors.t_rms[i]);
        std::cout << line;
      }
      std::cout << "\n";
    }
    std::cout << "reward (model units): data mean " << fmt(e.reward_mean) << ", T's mean " << fmt(e.t_reward_mean)
              << ", T's rms error " << fmt(e.t_rms[static_cast<std::size_t>(O)])
              << (dist ? ", |mu_T - mu_T'| " + fmt(dist->t_rms[static_cast<std::size_t>(O)]) : "") << "\n\n";
    const double lam = cfg.shaping.lambda;
    std::cout << "distance ||mu_g(s) - s'|| (" << cli.str("penalty-norm") << ", normalised), mean over the data, and the "
              << "penalty at lambda " << lam << ":\n"
              << "  s' the data's next state: " << fmt(e.dist_data) << "  -> penalty " << fmt(lam * e.dist_data) << "\n"
              << "  s' sampled from T(s, a):  " << fmt(e.dist_sample) << "  -> penalty " << fmt(lam * e.dist_sample)
              << "  (what a rollout with the data's own action pays)\n"
              << "  s' T's mean:              " << fmt(e.dist_t_mean) << "  -> penalty " << fmt(lam * e.dist_t_mean) << "\n"
              << "  against the data's mean reward " << fmt(e.reward_mean) << ": shaped reward "
              << fmt(e.reward_mean - lam * e.dist_sample) << "\n";

    if (pc) {
      const auto& p = *pc;
      const auto& pe = p.errors;
      const auto O_ = static_cast<std::size_t>(O);
      std::cout << "\nthe policy's own transitions (" << p.path << ", deterministic, in " << env_name << "): " << p.steps
                << " steps, " << p.episodes << " episodes, " << p.falls << " ended by a fall, mean length "
                << fmt(static_cast<double>(p.steps) / static_cast<double>(p.episodes), "%.1f") << ", score "
                << fmt(p.mean_score, "%.1f") << "\n"
                << "                                        the data      the policy's\n"
                << "  T's rms error, states (norm., rms)  " << fmt(state_rms(e), "%10.4f") << "    "
                << fmt(state_rms(pe), "%10.4f") << "\n"
                << "  T's rms error, reward               " << fmt(e.t_rms[O_], "%10.4f") << "    " << fmt(pe.t_rms[O_], "%10.4f")
                << "\n"
                << "  reward (model units), T's mean      " << fmt(e.reward_mean, "%10.4f") << "    "
                << fmt(pe.reward_mean, "%10.4f") << "   (T: " << fmt(e.t_reward_mean) << ", " << fmt(pe.t_reward_mean) << ")\n"
                << "  penalty, s' sampled from T          " << fmt(lam * e.dist_sample, "%10.4f") << "    "
                << fmt(lam * pe.dist_sample, "%10.4f") << "\n"
                << "  penalty, s' the real next state     " << fmt(lam * e.dist_data, "%10.4f") << "    "
                << fmt(lam * pe.dist_data, "%10.4f") << "\n"
                << "  action entries at the bounds        " << fmt(100 * p.bound_data, "%9.1f%%") << "    "
                << fmt(100 * p.bound_policy, "%9.1f%%") << "\n"
                << "terminations (the rollouts' termination function on T's next state, against the environment's):\n";
      for (int i = 0; i < 2; ++i) {
        const algo::TerminationAgreement& t = i == 0 ? p.ends_data : p.ends_policy;
        std::cout << "  " << (i == 0 ? "the data:     " : "the policy's: ") << t.terminal << " of " << t.transitions
                  << " transitions end the episode; T's sample ends " << share(t.sample_ends_terminal, t.terminal)
                  << " of them and " << share(t.sample_ends_other, t.transitions - t.terminal) << " of the others; T's mean "
                  << share(t.mean_ends_terminal, t.terminal) << " and " << share(t.mean_ends_other, t.transitions - t.terminal)
                  << "; the function on the real s' agrees with the flags on " << share(t.function_agrees, t.transitions)
                  << "\n";
      }
    }

    for (std::size_t i = 0; i < followed.size(); ++i) {
      const auto& f = followed[i];
      std::cout << "\ng's follower in " << env_name << (i == 0 ? "" : " (--compare fit)") << ", " << follow
                << " episodes: score " << fmt(f.mean_score, "%.1f") << " (episodes";
      for (double x : f.scores) std::cout << " " << fmt(x, "%.1f");
      std::cout << "), mean length " << fmt(f.mean_length, "%.0f") << ", mean distance reached " << fmt(f.mean_distance)
                << " (penalty " << fmt(lam * f.mean_distance) << ")\n";
    }

    if (!out_json.empty()) {
      using io::Json;
      std::vector<std::pair<std::string, std::string>> kv = {
          {"models", Json::str(cli.str("models"))},
          {"dataset", Json::str(source)},
          {"preset", Json::str(preset)},
          {"transitions", Json::num(static_cast<double>(e.transitions))},
          {"lambda", Json::num(lam)},
          {"penalty_norm", Json::str(cli.str("penalty-norm"))},
          {"state_std", Json::array(e.state_std)},
          {"t_rms", Json::array(e.t_rms)},
          {"g_rms", Json::array(e.g_rms)},
          {"reward_mean", Json::num(e.reward_mean)},
          {"t_reward_mean", Json::num(e.t_reward_mean)},
          {"dist_data", Json::num(e.dist_data)},
          {"dist_sample", Json::num(e.dist_sample)},
          {"dist_t_mean", Json::num(e.dist_t_mean)}};
      if (dist) {
        kv.push_back({"compare", Json::str(cli.str("compare"))});
        kv.push_back({"compare_t_rms", Json::array(dist->t_rms)});
        kv.push_back({"compare_g_rms", Json::array(dist->g_rms)});
      }
      if (pc) {
        const auto ends = [](const algo::TerminationAgreement& t) {
          return Json::object({{"transitions", Json::num(static_cast<double>(t.transitions))},
                               {"terminal", Json::num(static_cast<double>(t.terminal))},
                               {"function_agrees", Json::num(static_cast<double>(t.function_agrees))},
                               {"sample_ends_terminal", Json::num(static_cast<double>(t.sample_ends_terminal))},
                               {"sample_ends_other", Json::num(static_cast<double>(t.sample_ends_other))},
                               {"mean_ends_terminal", Json::num(static_cast<double>(t.mean_ends_terminal))},
                               {"mean_ends_other", Json::num(static_cast<double>(t.mean_ends_other))}},
                              4);
        };
        const auto& p = *pc;
        kv.push_back({"policy", Json::object({{"path", Json::str(p.path)},
                                              {"env", Json::str(env_name)},
                                              {"steps", Json::num(static_cast<double>(p.steps))},
                                              {"episodes", Json::num(static_cast<double>(p.episodes))},
                                              {"falls", Json::num(static_cast<double>(p.falls))},
                                              {"score", Json::num(p.mean_score)},
                                              {"t_rms", Json::array(p.errors.t_rms)},
                                              {"g_rms", Json::array(p.errors.g_rms)},
                                              {"reward_mean", Json::num(p.errors.reward_mean)},
                                              {"t_reward_mean", Json::num(p.errors.t_reward_mean)},
                                              {"dist_data", Json::num(p.errors.dist_data)},
                                              {"dist_sample", Json::num(p.errors.dist_sample)},
                                              {"dist_t_mean", Json::num(p.errors.dist_t_mean)},
                                              {"actions_at_bound", Json::num(p.bound_policy)},
                                              {"data_actions_at_bound", Json::num(p.bound_data)},
                                              {"terminations", ends(p.ends_policy)},
                                              {"data_terminations", ends(p.ends_data)}},
                                             2)});
      }
      for (std::size_t i = 0; i < followed.size(); ++i) {
        const std::string k = i == 0 ? "follower" : "compare_follower";
        kv.push_back({k, Json::object({{"env", Json::str(env_name)},
                                       {"scores", Json::array(followed[i].scores)},
                                       {"mean_score", Json::num(followed[i].mean_score)},
                                       {"mean_length", Json::num(followed[i].mean_length)},
                                       {"mean_distance", Json::num(followed[i].mean_distance)}},
                                      2)});
      }
      write_file_atomically(out_json, Json::object(kv) + "\n");
    }
    return 0;
  });
}
