// The full SDV command line: a dataset (D4RL HDF5 file, or one generated here), an environment
// to evaluate in, a per-task preset, every hyperparameter overridable, a variant and seeds.
// Writes, per seed: the resolved config, CSV logs of both phases, report.json (final and best
// normalised scores, wall time per phase), the models (models.bin) and the policy (policy.bin).
#include <sdv/algo/policy.hpp>
#include <sdv/algo/sdv.hpp>
#include <sdv/collect/d4rl_collect.hpp>
#include <sdv/data/checksum.hpp>
#include <sdv/data/d4rl_hdf5.hpp>
#include <sdv/data/minari_hdf5.hpp>
#include <sdv/envs/builtin.hpp>
#include <sdv/io/cli.hpp>
#include <sdv/io/compute_flags.hpp>
#include <sdv/io/checkpoint.hpp>
#include <sdv/io/deferred_signals.hpp>
#include <sdv/io/csv_logger.hpp>
#include <sdv/io/json.hpp>
#include <sdv/io/models_file.hpp>
#include <sdv/io/progress.hpp>
#include <sdv/nn/parameter_file.hpp>

#include "build_info.hpp"
#include "threads_flag.hpp"
#include "wait_policy.hpp"

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>

using namespace sdv;
namespace fs = std::filesystem;

namespace {

/// Exit code of a run interrupted by a signal (after its checkpoint was written).
constexpr int kInterrupted = 130;
/// Exit code of a run stopped by the divergence guard (seedK/diverged.json says why).
constexpr int kDiverged = 3;

void declare(io::Cli& cli) {
  io::declare_compute_flags(cli);
  cli.option("env", "pendulum", "environment to evaluate in: " + envs::builtin_environment_names())
      .option("dataset", "", "D4RL-layout HDF5 file, or a Minari dataset (its directory or data/main_data.hdf5); "
                             "default: generate one, see --generate")
      .option("generate", "medium-replay", "kind of dataset to generate when no --dataset is given")
      .option("preset", "", "per-task settings (f, lambda, k, budget): " + algo::preset_names() +
                                " (default: <env>-<kind>)")
      .option("variant", "sdv", "sdv | sdv-b (alpha=0) | sdv-p (lambda=0) | sdv-n (both 0) | bc (behaviour cloning) | "
                            "td3bc (TD3+BC, model-free, the data's own rewards)")
      .option("seeds", "0", "comma-separated seeds, e.g. 0,1,2")
      .option("out", "sdv_run", "output directory (one sub-directory per seed)")
      .option("threads", "1", "threads for batched maths")
      .option("checkpoint-every", "10000", "gradient steps between checkpoints (each phase also saves at its end)")
      .option("resume", "", "continue the run in this output directory (other flags come from its args.txt)")
      .option("models", "", "skip phase 1: start from this models.bin (or fit.bin) of an earlier run on the same dataset with the "
                            "same model settings (e.g. to sweep --f, --lambda, --k)")
      // phase 1
      .option("model-steps", "", "phase-1 gradient steps (spec: 500000)")
      .option("batch-size", "", "minibatch size, both phases (256)")
      .option("alpha", "", "advantage weighting factor (10; 0 = plain MLE)")
      .option("w-max", "", "weight clip (100)")
      .option("model-lr", "", "transition/guidance learning rate (1e-4)")
      .option("value-lr", "", "V/Q learning rate (1e-4)")
      .option("expectile", "", "expectile tau (0.7)")
      .option("gamma", "", "discount, values and SAC (0.99)")
      .option("beta", "", "Q target Polyak coefficient (0.005)")
      .option("value-width", "", "V/Q width (256)")
      .option("value-depth", "", "V/Q hidden layers (3)")
      .option("v-loss-on-min", "", "1: expectile loss on min(V1,V2), as the authors' code; 0: on each V head (1)")
      .option("values-before-update", "", "1: Q's target and the advantages from the values before each step, as the "
                                          "authors' code; 0: from the updated V (1)")
      .option("t-width", "", "transition model width (256)")
      .option("t-depth", "", "transition model hidden layers (3)")
      .option("g-width", "", "guidance model width (256)")
      .option("g-depth", "", "guidance model hidden layers (2)")
      .option("variance", "", "independent (learned log-std vector) | dependent (MBPO soft bounds)")
      .option("predict-delta", "", "1: models predict s' - s (0)")
      .option("normalize", "", "1: standardise states (1)")
      .option("reward-scaling", "", "none | iql | maxabs | fixed (preset)")
      .option("reward-scale", "", "the factor of --reward-scaling fixed (given alone, it implies fixed); e.g. 0.3441, IQL's scale on D4RL's hopper-medium-v2 (1000 / 2906.49), to run another file at its scale")
      .option("holdout", "", "fraction of data held out for model NLL/MSE reports (0)")
      .option("log-every", "", "phase-1 steps between log rows (1000)")
      .option("value-tol", "", "end phase 1 once mean V changed by at most this fraction over --value-window steps "
                               "(and T, g stalled if --model-patience); 0: off, run --model-steps (0)")
      .option("value-window", "", "steps over which --value-tol is judged, a multiple of --log-every (10000)")
      .option("model-patience", "", "log rows without a 1% better holdout MSE after which T and g count as stopped; "
                                    "restores each to its best; needs --holdout; 0: off (0)")
      // phase 2
      .option("epochs", "", "phase-2 epochs (1000)")
      .option("steps-per-epoch", "", "SAC steps per epoch (1000)")
      .option("rollout-batch", "", "start states per rollout (50000)")
      .option("k", "", "rollout length (preset)")
      .option("f", "", "fraction of real data in each SAC minibatch (preset)")
      .option("lambda", "", "double-validation penalty coefficient (preset)")
      .option("penalty-on-mean", "", "1: penalise T's mean next state instead of its sample (0)")
      .option("penalty-norm", "", "l2 | l1 (l2)")
      .option("model-buffer", "", "model replay buffer capacity (1000000)")
      .option("sac-lr", "", "SAC learning rate, actor, critics and alpha (3e-4)")
      .option("sac-width", "", "SAC actor and critic width (256)")
      .option("tau", "", "SAC target Polyak coefficient (0.005)")
      .option("sac-normalize", "", "1: SAC's actor and critics see normalised states, as the authors' code; 0: raw (1)")
      .option("sac-order", "", "SAC update order: critic-actor-alpha (authors, OfflineRL-Kit) | actor-alpha-critic "
                               "(critic-actor-alpha)")
      .option("q-margin", "", "stop when SAC's mean Q passes its bound (r_max + alpha A ln2)/(1-gamma) by this margin "
                              "factor; 0: off (2)")
      .option("alpha-growth-epochs", "", "stop when SAC's alpha rose in each of this many epochs, 10-fold in all; "
                                         "0: off (10)")
      .option("eval-every", "", "epochs between evaluations (1)")
      .option("eval-episodes", "", "evaluation episodes (10)");
}

// --preset, or the environment's preset for the kind of data generated (--generate); the toy
// tasks have one preset each, named after the environment.
std::string preset_of(const io::Cli& cli, const std::string& env, const std::string& kind) {
  if (!cli.str("preset").empty()) return cli.str("preset");
  const auto& presets = algo::task_presets();
  return presets.count(env + "-" + kind) == 0 && presets.count(env) == 1 ? env : env + "-" + kind;
}

algo::SdvConfig resolve(const io::Cli& cli, Index obs_dim, Index act_dim, const std::string& preset) {
  algo::SdvConfig c = algo::make_config(obs_dim, act_dim, preset);
  auto set_i = [&](const char* name, auto& field, std::int64_t lo, std::int64_t hi = INT64_MAX) {
    if (cli.has(name)) field = static_cast<std::remove_reference_t<decltype(field)>>(cli.integer(name, lo, hi));
  };
  auto set_d = [&](const char* name, double& field, double lo, double hi) {
    if (cli.has(name)) field = cli.num(name, lo, hi);
  };
  auto set_b = [&](const char* name, bool& field) {
    if (cli.has(name)) field = cli.integer(name, 0, 1) != 0;
  };
  set_i("model-steps", c.model_steps, 0);
  set_i("batch-size", c.batch_size, 1, 1 << 20);
  set_d("alpha", c.alpha, -1e6, 1e6);
  set_d("w-max", c.w_max, 1e-12, 1e30);
  set_d("model-lr", c.model_lr, 1e-12, 1);
  set_d("value-lr", c.value.lr, 1e-12, 1);
  set_d("expectile", c.value.expectile, 1e-6, 1 - 1e-6);
  if (cli.has("gamma")) c.value.gamma = c.sac.gamma = cli.num("gamma", 0, 1);
  set_d("beta", c.value.beta, 0, 1);
  set_i("value-width", c.value.width, 1, 1 << 16);
  set_i("value-depth", c.value.depth, 1, 64);
  set_b("v-loss-on-min", c.value.v_loss_on_min);
  set_b("values-before-update", c.value.values_before_update);
  set_i("t-width", c.models.transition_width, 1, 1 << 16);
  set_i("t-depth", c.models.transition_depth, 1, 64);
  set_i("g-width", c.models.guidance_width, 1, 1 << 16);
  set_i("g-depth", c.models.guidance_depth, 1, 64);
  if (cli.has("variance")) {
    c.models.variance = models::variance_mode_from_string(cli.str("variance"), "--variance", "sdv_train");
  }
  set_b("predict-delta", c.models.predict_delta);
  set_b("normalize", c.normalize_states);
  set_d("holdout", c.holdout_fraction, 0, 0.99);
  set_i("log-every", c.log_every, 1);
  set_d("value-tol", c.phase1_stop.value_tol, 0, 1e6);
  set_i("value-window", c.phase1_stop.value_window, 1);
  set_i("model-patience", c.phase1_stop.model_patience, 0, 1 << 30);
  set_i("epochs", c.epochs, 1);
  set_i("steps-per-epoch", c.steps_per_epoch, 1);
  set_i("rollout-batch", c.rollout.num_starts, 1, 100000000);
  set_i("k", c.rollout.horizon, 1, 10000);
  set_d("f", c.real_fraction, 0, 1);
  set_d("lambda", c.shaping.lambda, 0, 1e6);
  set_b("penalty-on-mean", c.shaping.use_mean_next_state);
  if (cli.has("penalty-norm")) {
    const auto v = cli.str("penalty-norm");
    if (v != "l1" && v != "l2") throw InvalidArgument("unknown --penalty-norm '" + v + "'", "sdv_train", "l2 or l1", v);
    c.shaping.norm = algo::penalty_norm_from_string(v);
  }
  set_i("model-buffer", c.model_buffer_capacity, 1, 1000000000);
  if (cli.has("sac-lr")) c.sac.actor_lr = c.sac.critic_lr = c.sac.alpha_lr = cli.num("sac-lr", 1e-12, 1);
  if (cli.has("sac-width")) c.sac.actor_width = c.sac.critic_width = cli.integer("sac-width", 1, 1 << 16);
  set_d("tau", c.sac.tau, 0, 1);
  set_b("sac-normalize", c.sac_normalized_states);
  if (cli.has("sac-order")) c.sac.order = rl::sac_update_order_from_string(cli.str("sac-order"));
  if (cli.has("q-margin")) {
    c.guard.q_margin = cli.num("q-margin", 0, 1e12);
    if (c.guard.q_margin != 0 && c.guard.q_margin < 1)
      throw InvalidArgument("--q-margin must be 0 (off) or >= 1", "sdv_train", "0 or >= 1", cli.str("q-margin"));
  }
  set_i("alpha-growth-epochs", c.guard.alpha_growth_epochs, 0, 1 << 30);
  set_i("eval-every", c.eval_every, 1, 1 << 30);
  set_i("eval-episodes", c.eval_episodes, 1, 1 << 20);
  c.compute = io::compute_from_flags(cli);
  // The variant is applied last: it overrides alpha and lambda exactly as the paper's ablation.
  c.apply_variant(algo::variant_from_string(cli.str("variant")));
  // After the variant: td3bc sets TD3+BC's raw rewards, which an explicit scaling overrides.
  algo::set_reward_scaling(c, cli.has("reward-scaling") ? std::optional(cli.str("reward-scaling")) : std::nullopt,
                           cli.has("reward-scale") ? std::optional(cli.num("reward-scale")) : std::nullopt, "sdv_train");
  c.validate();
  return c;
}

/// --help shows, for each hyperparameter, the value that runs with the other flags given (the
/// preset's, e.g. --model-lr 1e-3 under the Pendulum presets, not the spec's 1e-4).
void show_resolved_defaults(io::Cli& cli, int argc, char** argv) {
  cli.parse(argc, argv, false);
  const std::string kind = cli.str("generate");
  envs::with_builtin_environment(cli.str("env"), [&](auto env, auto) {
    const std::string preset = preset_of(cli, env.name(), kind);
    const algo::SdvConfig c = resolve(cli, env.obs_dim(), env.act_dim(), preset);
    auto t = [](auto v) { return to_text(v); };
    auto b = [](bool v) { return std::string(v ? "1" : "0"); };
    const std::vector<std::pair<const char*, std::string>> shown = {
        {"preset", preset}, {"model-steps", t(c.model_steps)}, {"batch-size", t(c.batch_size)},
        {"alpha", t(c.alpha)}, {"w-max", t(c.w_max)}, {"model-lr", t(c.model_lr)}, {"value-lr", t(c.value.lr)},
        {"expectile", t(c.value.expectile)}, {"gamma", t(c.value.gamma)}, {"beta", t(c.value.beta)},
        {"value-width", t(c.value.width)}, {"value-depth", t(c.value.depth)},
        {"v-loss-on-min", b(c.value.v_loss_on_min)}, {"t-width", t(c.models.transition_width)},
        {"t-depth", t(c.models.transition_depth)}, {"g-width", t(c.models.guidance_width)},
        {"g-depth", t(c.models.guidance_depth)},
        {"variance", c.models.variance == models::VarianceMode::StateIndependent ? "independent" : "dependent"},
        {"predict-delta", b(c.models.predict_delta)}, {"normalize", b(c.normalize_states)},
        {"reward-scaling", algo::to_string(c.reward_scaling)},
        {"reward-scale", c.reward_scaling == algo::RewardScaling::Fixed
                             ? t(c.reward_scale)
                             : std::string("none; rewards scaled by --reward-scaling ") + algo::to_string(c.reward_scaling)},
        {"holdout", t(c.holdout_fraction)}, {"log-every", t(c.log_every)}, {"epochs", t(c.epochs)},
        {"steps-per-epoch", t(c.steps_per_epoch)}, {"rollout-batch", t(c.rollout.num_starts)},
        {"k", t(c.rollout.horizon)}, {"f", t(c.real_fraction)}, {"lambda", t(c.shaping.lambda)},
        {"penalty-on-mean", b(c.shaping.use_mean_next_state)},
        {"penalty-norm", c.shaping.norm == algo::PenaltyNorm::L2 ? "l2" : "l1"},
        {"model-buffer", t(c.model_buffer_capacity)}, {"sac-lr", t(c.sac.actor_lr)},
        {"sac-width", t(c.sac.actor_width)}, {"tau", t(c.sac.tau)}, {"eval-every", t(c.eval_every)},
        {"eval-episodes", t(c.eval_episodes)}, {"values-before-update", b(c.value.values_before_update)},
        {"value-tol", t(c.phase1_stop.value_tol)}, {"value-window", t(c.phase1_stop.value_window)},
        {"model-patience", t(c.phase1_stop.model_patience)}, {"sac-normalize", b(c.sac_normalized_states)},
        {"sac-order", rl::to_string(c.sac.order)}, {"q-margin", t(c.guard.q_margin)},
        {"alpha-growth-epochs", t(c.guard.alpha_growth_epochs)}};
    for (const auto& [name, value] : shown) cli.show_default(name, value);
    return 0;
  });
}

std::vector<std::uint64_t> parse_seeds(const std::string& s) {
  std::vector<std::uint64_t> out;
  std::size_t pos = 0;
  while (pos <= s.size()) {
    const auto comma = s.find(',', pos);
    const std::string item = s.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    std::size_t used = 0;
    unsigned long long v = 0;
    try {
      v = std::stoull(item, &used);
    } catch (...) {
      used = 0;
    }
    // Digits only: stoull alone would take "-1" (as 2^64 - 1), "+1" and " 1".
    if (item.empty() || used != item.size() || item.find_first_not_of("0123456789") != std::string::npos)
      throw InvalidArgument("--seeds must be comma-separated non-negative integers", "sdv_train", "e.g. 0,1,2", s);
    out.push_back(v);
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  return out;
}

std::string config_json(const algo::SdvConfig& c, const std::string& preset, const std::string& dataset,
                        const std::string& checksum) {
  using io::Json;
  return Json::object({{"preset", Json::str(preset)}, {"dataset", Json::str(dataset)},
                       {"dataset_checksum", Json::str(checksum)},
                       {"variant", Json::str(algo::to_string(c.variant))}, {"seed", Json::num(static_cast<double>(c.seed))},
                       {"model_steps", Json::num(static_cast<double>(c.model_steps))}, {"batch_size", Json::num(static_cast<double>(c.batch_size))},
                       {"alpha", Json::num(c.alpha)}, {"w_max", Json::num(c.w_max)}, {"model_lr", Json::num(c.model_lr)},
                       {"value_lr", Json::num(c.value.lr)}, {"expectile", Json::num(c.value.expectile)},
                       {"gamma", Json::num(c.value.gamma)}, {"beta", Json::num(c.value.beta)},
                       {"value_width", Json::num(static_cast<double>(c.value.width))}, {"value_depth", Json::num(c.value.depth)},
                       {"v_loss_on_min", c.value.v_loss_on_min ? "true" : "false"},
                       {"values_before_update", c.value.values_before_update ? "true" : "false"},
                       {"t_width", Json::num(static_cast<double>(c.models.transition_width))}, {"t_depth", Json::num(c.models.transition_depth)},
                       {"g_width", Json::num(static_cast<double>(c.models.guidance_width))}, {"g_depth", Json::num(c.models.guidance_depth)},
                       {"variance", Json::str(c.models.variance == models::VarianceMode::StateIndependent ? "independent" : "dependent")},
                       {"predict_delta", c.models.predict_delta ? "true" : "false"},
                       {"normalize_states", c.normalize_states ? "true" : "false"},
                       {"reward_scaling", Json::str(algo::to_string(c.reward_scaling))},
                       // the fixed factor (--reward-scaling fixed); a fitted one is in report.json
                       {"reward_scale", c.reward_scaling == algo::RewardScaling::Fixed ? Json::num(c.reward_scale) : std::string("null")},
                       {"holdout", Json::num(c.holdout_fraction)},
                       {"value_tol", Json::num(c.phase1_stop.value_tol)},
                       {"value_window", Json::num(static_cast<double>(c.phase1_stop.value_window))},
                       {"model_patience", Json::num(c.phase1_stop.model_patience)},
                       {"epochs", Json::num(static_cast<double>(c.epochs))}, {"steps_per_epoch", Json::num(static_cast<double>(c.steps_per_epoch))},
                       {"rollout_batch", Json::num(static_cast<double>(c.rollout.num_starts))}, {"k", Json::num(c.rollout.horizon)},
                       {"f", Json::num(c.real_fraction)}, {"lambda", Json::num(c.shaping.lambda)},
                       {"penalty_on_mean", c.shaping.use_mean_next_state ? "true" : "false"},
                       {"penalty_norm", Json::str(c.shaping.norm == algo::PenaltyNorm::L2 ? "l2" : "l1")},
                       {"model_buffer", Json::num(static_cast<double>(c.model_buffer_capacity))},
                       {"sac_actor_lr", Json::num(c.sac.actor_lr)}, {"sac_width", Json::num(static_cast<double>(c.sac.actor_width))},
                       {"tau", Json::num(c.sac.tau)},
                       {"sac_normalized_states", c.sac_normalized_states ? "true" : "false"},
                       {"sac_order", Json::str(rl::to_string(c.sac.order))},
                       {"q_margin", Json::num(c.guard.q_margin)},
                       {"alpha_growth_epochs", Json::num(c.guard.alpha_growth_epochs)},
                       {"eval_every", Json::num(c.eval_every)},
                       {"eval_episodes", Json::num(c.eval_episodes)},
                       {"backend", Json::str(nn::to_string(c.compute.backend))},
                       {"precision", Json::str(nn::to_string(c.compute.training))},
                       {"inference_precision", Json::str(nn::to_string(c.compute.inference))}}) + "\n";
}

template <envs::Environment Env, class Term>
int train(const io::Cli& cli, Env env, Term term, bool resuming, const std::vector<std::string>& args,
          io::DeferredSignals& signals) {
  // SIGINT or SIGTERM asks for a stop: training polls for it, saves a checkpoint and exits cleanly.
  // The signals are blocked and taken here, never handled (io/deferred_signals.hpp says why).
  bool stop_requested = false;
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  // Everything that can be wrong with the input is checked before any training starts.
  const auto seeds = parse_seeds(cli.str("seeds"));
  const std::string kind = cli.str("generate");
  if (cli.str("dataset").empty()) {
    const auto& known = data::dataset_kinds();
    if (std::find(known.begin(), known.end(), kind) == known.end())
      throw InvalidArgument("unknown --generate kind '" + kind + "'", "sdv_train",
                            "random, medium, medium-replay, expert or medium-expert", kind);
  }
  const std::string preset = preset_of(cli, env.name(), kind);
  algo::SdvConfig base = resolve(cli, env.obs_dim(), env.act_dim(), preset);
  const auto ckpt_every = cli.integer("checkpoint-every", 1);
  const fs::path out = cli.str("out");
  // An unusable --out fails here, not after the dataset is loaded or generated (minutes); until
  // training starts the guard removes the directories it created, so a rejected run leaves none.
  io::OutputDir out_guard(cli.str("out"), "--out", "sdv_train");
  // Phase-1 models from an earlier run: read now (a bad file fails in milliseconds, not after the
  // dataset is loaded or generated), matched against the dataset once it is there.
  std::optional<algo::SdvModels<float>> pretrained;
  std::optional<data::RewardScale> pretrained_scale;  // the reward scale the file records, if it does
  if (const std::string path = cli.str("models"); !path.empty()) {
    if (!algo::uses_models(base.variant))
      throw InvalidArgument(std::string("--models makes no sense for --variant ") + algo::to_string(base.variant) +
                                (base.variant == algo::Variant::Bc ? " (behaviour cloning)" : " (TD3+BC)") +
                                ", which fits no models", "--models",
                            std::string("no --models with --variant ") + algo::to_string(base.variant), path);
    Rng unused(0);
    pretrained.emplace(base.models, data::Normalizer<float>(env.obs_dim()), unused);
    try {
      // A models.bin, or another run's phase-1 fit (fit.bin), which holds its models too.
      pretrained_scale = io::load_models_file(path, *pretrained).reward_scale;
    } catch (const IoError& e) {
      // A shape that differs is most often models of another task, or the default --env
      // (pendulum) left in place: say which shapes this command expected them to have.
      if (e.problem().rfind("wrong shape of ", 0) != 0) throw;
      std::string what = e.what();  // "where: problem (expected ..., got ...)"
      if (!e.where().empty() && what.rfind(e.where() + ": ", 0) == 0) what.erase(0, e.where().size() + 2);
      throw IoError(what + "; this command expects models for --env " + env.name() + " (" +
                        std::to_string(env.obs_dim()) + " state and " + std::to_string(env.act_dim()) +
                        " action dimensions) of the --t-width/--t-depth/--g-width/--g-depth given or preset: "
                        "are --env and --preset those of the run that made them?",
                    e.where());
    }
  }
  data::Dataset ds;
  std::string source;
  if (!cli.str("dataset").empty()) {
    source = cli.str("dataset");
#if defined(SDV_WITH_HDF5)
    ds = data::is_minari_hdf5(source) ? data::load_minari_hdf5(source) : data::load_d4rl_hdf5(source);
#else
    throw InvalidArgument("reading a dataset file needs HDF5, and this build has none (install libhdf5-dev, or "
                          "run scripts/install_deps.sh, and rebuild)", "--dataset", "a build with HDF5", source);
#endif
  } else {
    source = "generated " + env.name() + "-" + kind;
    data::CollectConfig cc = data::default_collect_config(env.name());
    std::printf("[%7.1fs] generating the %s-%s dataset\n", elapsed(), env.name().c_str(), kind.c_str());
    std::fflush(stdout);
    io::Progress gen(stdout, -1, 5.0, t0);
    const int task = gen.add("dataset");
    std::string phase;
    ds = data::make_datasets(env, {kind}, cc, [&](const data::CollectEvent& e) {
      const bool train = e.phase == data::CollectEvent::Phase::Train;
      const std::string p = (train ? "train " : "collect ") + e.kind;
      if (p != phase) gen.start(task, p, static_cast<double>(e.total), 0, train ? "env steps (at most)" : "steps");
      phase = p;
      char note[64] = "";
      if (train) std::snprintf(note, sizeof note, "score %.1f", e.score);
      if (e.done) gen.finish(task, note, static_cast<double>(e.step));
      else gen.update(task, static_cast<double>(e.step), note);
    }).front();
  }
  data::validate(ds, source);
  if (ds.obs_dim() != env.obs_dim() || ds.act_dim() != env.act_dim())
    throw InvalidArgument("dataset and environment dimensions disagree", source,
                          "obs " + to_text(env.obs_dim()) + ", act " + to_text(env.act_dim()) + " (" + env.name() + ")",
                          "obs " + to_text(ds.obs_dim()) + ", act " + to_text(ds.act_dim()));
  std::printf("[%7.1fs] dataset %s: %lld transitions, %zu episodes\n", elapsed(), source.c_str(),
              static_cast<long long>(ds.size()), data::episodes(ds).size());
  if (pretrained) {
    Rng unused(0);
    const algo::SdvModels<float> expected(base.models, algo::state_normalizer<float>(base, ds), unused);
    const std::string where = "--models " + cli.str("models");
    algo::check_models_match(expected, *pretrained, where);
    // T predicts the reward: models fitted to another reward scale would feed phase 2 rewards in
    // other units. Files from before the scale was recorded cannot be checked: say so.
    algo::check_reward_scale(algo::reward_scale_for(base, ds), pretrained_scale, where);
    if (!pretrained_scale)
      std::printf("[%7.1fs] note: %s records no reward scale (written by an sdv_train before fit format 2): "
                  "make sure it was fitted with this run's reward scaling (%s)\n",
                  elapsed(), cli.str("models").c_str(), algo::to_string(base.reward_scaling));
  }
  out_guard.keep();  // everything is checked: the run starts
  fs::create_directories(out);
  if (!resuming) {
    // Atomic (temporary file + rename), as every file a resume or a sweep tool reads back: a kill
    // mid-write leaves the old file or none, never a truncated one.
    std::string text;
    for (const auto& x : args) text += x + '\n';
    write_file_atomically((out / "args.txt").string(), text);
  }
  // Which data the run saw, by content: the same file name can hold other data (sdv_make_dataset's
  // SAC is bitwise reproducible per CPU and backend, not across them), and the sweep tool's table
  // must not mix runs of different data.
  const std::string checksum = ds.metadata.checksum.empty() ? data::content_checksum(ds) : ds.metadata.checksum;
  std::vector<std::string> seed_reports;
  for (std::uint64_t seed : seeds) {
    algo::SdvConfig cfg = base;
    cfg.seed = seed;
    const fs::path dir = out / ("seed" + std::to_string(seed));
    if (resuming && fs::exists(dir / "report.json")) {
      std::ifstream in(dir / "report.json");
      seed_reports.emplace_back((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      while (!seed_reports.back().empty() && seed_reports.back().back() == '\n') seed_reports.back().pop_back();
      std::printf("[%7.1fs] seed %llu already finished\n", elapsed(), static_cast<unsigned long long>(seed));
      continue;
    }
    fs::create_directories(dir);
    std::ofstream(dir / "config.json") << config_json(cfg, preset, source, checksum);
    algo::SdvPipeline<Env, Term> run(cfg, ds, env, term);
    const std::string ckpt = (dir / "checkpoint.bin").string();
    std::string last_good = "none";
    run.set_checkpointing(ckpt_every, [&] {
      io::save_checkpoint(ckpt, run);
      last_good = ckpt;
    }, [&] { return stop_requested = stop_requested || signals.take() != 0; });
    bool resumed = false;
    if (resuming && (fs::exists(ckpt) || fs::exists(ckpt + ".prev"))) {
      last_good = io::load_checkpoint_or_previous(ckpt, run);
      resumed = true;
      std::printf("[%7.1fs] seed %llu resumed from %s (model step %lld, epoch %lld)\n", elapsed(),
                  static_cast<unsigned long long>(seed), last_good.c_str(), static_cast<long long>(run.model_steps_done()),
                  static_cast<long long>(run.epochs_done()));
    }
    // A phase-1 fit without a checkpoint: the sweep tool restores these from a results folder
    // (sdv_sweep archive keeps them, about 1 MB each), so that a run whose machine and run
    // directory were lost starts phase 2 at once, as the uninterrupted run would have.
    const std::string fit = (dir / "fit.bin").string();
    if (resuming && !resumed && fs::exists(fit)) {
      try {
        io::load_fit(fit, run);
        resumed = true;
        std::printf("[%7.1fs] seed %llu starts phase 2 from the phase-1 fit %s (phase 1 ended at model step %lld)\n",
                    elapsed(), static_cast<unsigned long long>(seed), fit.c_str(),
                    static_cast<long long>(run.model_steps_done()));
      } catch (const IoError& e) {
        if (run.model_steps_done() != 0) throw;  // read in part: this pipeline cannot start afresh
        std::printf("[%7.1fs] seed %llu: the phase-1 fit %s cannot be used (%s); it is kept as %s.unusable and "
                    "phase 1 runs again\n", elapsed(), static_cast<unsigned long long>(seed), fit.c_str(), e.what(),
                    fit.c_str());
        fs::rename(fit, fit + ".unusable");
      }
    }
    if (pretrained && !resumed) {
      run.use_models(*pretrained, pretrained_scale);
      std::printf("[%7.1fs] seed %llu starts from the models in %s (phase 1 skipped)\n", elapsed(),
                  static_cast<unsigned long long>(seed), cli.str("models").c_str());
    }
    // report.json of a finished run; with `extra` fields, diverged.json of a run the divergence
    // guard stopped (its evaluations so far, and why).
    auto report_json = [&](const std::vector<std::pair<std::string, std::string>>& extra) {
      const auto& rep = run.report();
      using io::Json;
      std::string phase1 = "null";
      if (algo::uses_models(cfg.variant)) {
        const algo::Phase1Diagnostics d = run.phase1_diagnostics();  // the models and values phase 2 used
        // With --models the values were never trained here (models.bin holds T and g only): what
        // depends on them (mean V and Q, the weights at w_max) would describe untrained networks.
        const bool values = cli.str("models").empty();
        const auto value_num = [&](double v) { return values ? Json::num(v) : std::string("null"); };
        std::string on = cfg.holdout_fraction > 0 ? "T: holdout; values: training sample" : "training sample";
        if (!values) on += "; models from --models, values not trained in this run (null)";
        phase1 = Json::object({{"v_mean", value_num(d.v_mean)}, {"q_mean", value_num(d.q_mean)},
                               {"t_weight_at_cap", value_num(d.t_at_cap)}, {"g_weight_at_cap", value_num(d.g_at_cap)},
                               {"t_rms_error", Json::num(d.t_rms_error)}, {"t_mean_std", Json::num(d.t_mean_std)},
                               {"tg_rms", Json::num(d.tg_rms)}, {"t_rms_std", Json::num(d.t_rms_std)},
                               {"on", Json::str(on)}}, 2);
      }
      const std::string phase2 = Json::object({{"alpha", Json::array(rep.epoch_alpha)},
                                               {"q_mean", Json::array(rep.epoch_q_mean)},
                                               {"rollout_reward", Json::array(rep.epoch_rollout_reward)},
                                               {"rollout_penalty", Json::array(rep.epoch_rollout_penalty)},
                                               {"rollout_termination_rate", Json::array(rep.epoch_termination_rate)}}, 2);
      std::vector<std::pair<std::string, std::string>> fields = {{"variant", Json::str(algo::to_string(cfg.variant))},
                                               {"build", Json::str(programs::build_info())},
                                               // how OpenMP threads waited (speed only; examples/wait_policy.hpp)
                                               {"omp_wait_policy", Json::str(std::getenv("OMP_WAIT_POLICY") != nullptr
                                                                                 ? std::getenv("OMP_WAIT_POLICY")
                                                                                 : "libgomp default")},
                                               {"seed", Json::num(static_cast<double>(seed))},
                                               {"final_score", Json::num(rep.final_score)},
                                               {"best_score", Json::num(rep.best_score)},
                                               {"final_return", Json::num(rep.final_return)},
                                               // the factor the rewards were multiplied by (--reward-scaling's, fitted or fixed)
                                               {"reward_scale", Json::num(run.reward_scale().scale)},
                                               {"phase1_seconds", Json::num(rep.phase1_seconds)},
                                               {"phase1_steps", Json::num(static_cast<double>(rep.phase1_steps))},
                                               {"phase1_stopped_early", run.phase1_stopped_early() ? "true" : "false"},
                                               {"phase2_seconds", Json::num(rep.phase2_seconds)},
                                               {"eval_steps", Json::array(std::vector<double>(rep.eval_steps.begin(), rep.eval_steps.end()))},
                                               {"eval_scores", Json::array(rep.eval_scores)},
                                               {"phase1_diagnostics", phase1},
                                               {"phase2_per_epoch", phase2}};
        fields.insert(fields.end(), extra.begin(), extra.end());
        return Json::object(fields);
    };
    auto interrupted = [&] {
      std::printf("[%7.1fs] interrupted: checkpoint %s; continue with: sdv_train --resume %s\n", elapsed(),
                  ckpt.c_str(), out.c_str());
      return kInterrupted;
    };
    try {
    // Time left in phase 1 from its own rate in this process: model steps done before it (a
    // --resume checkpoint) are not work it did. An upper bound, since the criteria of phase 1 may
    // end it before its budget; phase 2's own rows and progress line then give its time left.
    const auto models_t0 = std::chrono::steady_clock::now();
    const std::int64_t models_at_start = run.model_steps_done(), epochs_at_start = run.epochs_done();
    auto models_eta = [&](std::int64_t step) {
      const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - models_t0).count();
      const double ran = static_cast<double>(step - models_at_start);
      return ran > 0 ? el / ran * static_cast<double>(cfg.model_steps - step) : 0.0;
    };
    io::Progress bar(stdout, -1, 5.0, t0);
    // The log rows go above the progress line (printed straight, they would break its redraw).
    auto line = [&](const char* fmt, auto... args) {
      char b[512];
      std::snprintf(b, sizeof b, fmt, args...);
      std::string text = b;
      if (!text.empty() && text.back() == '\n') text.pop_back();
      bar.message(text);
    };
    // A progress line between the log rows (every 100 gradient steps), with its own rate.
    const int task = bar.add("seed " + std::to_string(seed));
    int shown_phase = 0;
    run.set_progress_observer([&](int phase, std::int64_t done, std::int64_t total) {
      if (phase != shown_phase) {
        const double skipped = phase == 1 ? static_cast<double>(models_at_start)
                                          : static_cast<double>(epochs_at_start * cfg.steps_per_epoch);
        bar.start(task, phase == 1 ? "models" : "policy", static_cast<double>(total), skipped,
                  phase == 1 ? "steps" : "SAC steps");
        shown_phase = phase;
      }
      bar.update(task, static_cast<double>(done));
    });
    {
      // v_mean .. g_mean_weight: on the step's minibatch; diag_*: on a fixed sample (phase1_diagnostics.hpp).
      const std::vector<std::string> cols = {"step", "v_loss", "q_loss", "v_mean", "q_mean", "t_loss", "t_mean_weight", "g_loss",
                         "g_mean_weight", "holdout_t_nll", "holdout_t_mse", "holdout_g_nll", "holdout_g_mse",
                         "diag_v_mean", "diag_q_mean", "diag_t_at_cap", "diag_g_at_cap", "diag_t_rms_error",
                         "diag_t_mean_std", "diag_tg_rms", "diag_t_rms_std"};
      const std::string path = (dir / "models.csv").string();
      auto log = resumed ? io::CsvLogger::resume(path, cols, static_cast<double>(run.model_steps_done()))
                         : io::CsvLogger(path, cols);
      run.train_models([&](const algo::ModelLogRow& r) {
        log.row({static_cast<double>(r.step), r.value.v_loss, r.value.q_loss, r.value.v_mean, r.value.q_mean,
                 r.transition.loss, r.transition.mean_weight, r.guidance.loss, r.guidance.mean_weight,
                 r.holdout_t_nll, r.holdout_t_mse, r.holdout_g_nll, r.holdout_g_mse, r.diag.v_mean, r.diag.q_mean,
                 r.diag.t_at_cap, r.diag.g_at_cap, r.diag.t_rms_error, r.diag.t_mean_std, r.diag.tg_rms,
                 r.diag.t_rms_std});
        line("[%7.1fs] seed %llu models %7lld/%lld  T %8.4f  g %8.4f  V %8.4f  Q %8.4f  w %6.2f  phase 1 left <= %.0fs\n",
                    elapsed(), static_cast<unsigned long long>(seed), static_cast<long long>(r.step),
                    static_cast<long long>(cfg.model_steps), r.transition.loss, r.guidance.loss, r.value.v_loss,
                    r.value.q_loss, r.transition.mean_weight, models_eta(r.step));
      });
    }
    if (run.stopped()) return interrupted();
    if (algo::uses_models(cfg.variant)) {  // the model-free baselines fit none
      io::save_models_file((dir / "models.bin").string(), run.models(), run.reward_scale());
      // Not for --models runs: their value diagnostics would describe untrained networks.
      if (!pretrained) io::save_fit(fit, run);
    }
    {
      const std::vector<std::string> cols = {"epoch", "step", "return", "return_std", "normalised_score", "critic_loss", "actor_loss",
                         "alpha", "entropy", "q_mean", "rollout_transitions", "rollout_terminated", "rollout_reward",
                         "rollout_penalty", "rollout_raw_reward", "rollout_termination_rate", "eval_mean_length",
                         "eval_terminated"};
      const std::string path = (dir / "policy.csv").string();
      auto log = resumed ? io::CsvLogger::resume(path, cols, static_cast<double>(run.epochs_done()))
                         : io::CsvLogger(path, cols);
      // Time left in phase 2 from its own rate in this process: phase 1 may have ended before its
      // budget, so the whole run's cost units would count model steps never taken.
      const auto policy_t0 = std::chrono::steady_clock::now();
      const std::int64_t policy_steps_at_start = run.epochs_done() * cfg.steps_per_epoch;
      const double policy_steps_total = static_cast<double>(cfg.epochs * cfg.steps_per_epoch);
      auto policy_eta = [&](std::int64_t step) {
        const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - policy_t0).count();
        const double ran = static_cast<double>(step - policy_steps_at_start);
        return ran > 0 ? el / ran * (policy_steps_total - static_cast<double>(step)) : 0.0;
      };
      run.train_policy([&](const algo::PolicyLogRow& r) {
        log.row({static_cast<double>(r.epoch), static_cast<double>(r.step), r.evaluated ? r.eval.mean : NAN,
                 r.evaluated ? r.eval.stddev : NAN, r.evaluated ? r.eval.normalized_mean : NAN, r.sac.critic_loss,
                 r.sac.actor_loss, r.sac.alpha, r.sac.entropy, r.sac.q_mean, static_cast<double>(r.rollout.transitions),
                 static_cast<double>(r.rollout.terminated), r.rollout.mean_reward, r.rollout.mean_penalty,
                 r.rollout.mean_raw_reward,
                 !algo::uses_models(cfg.variant) ? NAN
                     : static_cast<double>(r.rollout.terminated) / static_cast<double>(cfg.rollout.num_starts),
                 r.evaluated ? r.eval.mean_length : NAN, r.evaluated ? r.eval.terminated_fraction : NAN});
        if (!r.evaluated) return;
        if (cfg.variant == algo::Variant::Td3Bc)
          line("[%7.1fs] seed %llu epoch %5lld/%lld  return %9.2f  score %7.2f  critic %8.4f  Q %8.2f  eta %.0fs\n",
                      elapsed(), static_cast<unsigned long long>(seed), static_cast<long long>(r.epoch),
                      static_cast<long long>(cfg.epochs), r.eval.mean, r.eval.normalized_mean, r.sac.critic_loss,
                      r.sac.q_mean, policy_eta(r.step));
        else if (cfg.variant == algo::Variant::Bc)
          line("[%7.1fs] seed %llu epoch %5lld/%lld  return %9.2f  score %7.2f  bc loss %8.4f  eta %.0fs\n",
                      elapsed(), static_cast<unsigned long long>(seed), static_cast<long long>(r.epoch),
                      static_cast<long long>(cfg.epochs), r.eval.mean, r.eval.normalized_mean, r.sac.actor_loss, policy_eta(r.step));
        else
          line("[%7.1fs] seed %llu epoch %5lld/%lld  return %9.2f  score %7.2f  critic %8.4f  penalty %.3f  eta %.0fs\n",
                      elapsed(), static_cast<unsigned long long>(seed), static_cast<long long>(r.epoch),
                      static_cast<long long>(cfg.epochs), r.eval.mean, r.eval.normalized_mean, r.sac.critic_loss,
                      r.rollout.mean_penalty, policy_eta(r.step));
      });
    }
    if (run.stopped()) return interrupted();
    } catch (const DivergenceError& e) {
      // The run ran away (issue 14's guard): an outcome to report, not a crash. diverged.json keeps
      // what it did until then, and the exit code (3) tells a sweep that rerunning would repeat it.
      const DivergenceError full(e.problem() + "; last good checkpoint: " + last_good, e.where(), e.expected(), e.got());
      write_file_atomically((dir / "diverged.json").string(),
                            report_json({{"diverged", io::Json::str(full.what())},
                                         {"epochs_done", io::Json::num(static_cast<double>(run.epochs_done()))}}) + "\n");
      std::fprintf(stderr, "sdv_train: error: %s\n", full.what());
      std::printf("[%7.1fs] seed %llu diverged after %lld epochs: %s\n", elapsed(),
                  static_cast<unsigned long long>(seed), static_cast<long long>(run.epochs_done()),
                  (dir / "diverged.json").c_str());
      return kDiverged;
    }
    // The actor with the normaliser of the states it was trained on: policy.bin acts on raw
    // observations by itself (algo::load_policy, Python's sdv.Policy.load).
    algo::save_policy((dir / "policy.bin").string(), algo::Policy(run.sac().actor(), run.policy_normalizer()));
    const std::string report = report_json({});
    write_file_atomically((dir / "report.json").string(), report + "\n");
    seed_reports.push_back(report);
    std::printf("[%7.1fs] seed %llu done: final score %.2f, best %.2f -> %s\n", elapsed(),
                static_cast<unsigned long long>(seed), run.report().final_score, run.report().best_score, dir.c_str());
  }
  write_file_atomically((out / "report.json").string(),
                        io::Json::object({{"preset", io::Json::str(preset)},
                                          {"dataset", io::Json::str(source)},
                                          {"runs", io::Json::list(seed_reports)}}) + "\n");
  std::printf("report: %s\n", (out / "report.json").c_str());
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  sdv::programs::wait_passively_unless_chosen(argv);  // first: it may start the program again
  return io::run_main("sdv_train", [&] {
    io::Cli cli("sdv_train", "Train SDV (or an ablation variant) on an offline dataset and evaluate it.");
    declare(cli);
    cli.version(programs::build_info());
    if (io::Cli::asks_for_help(argc, argv)) {
      // Defaults as they resolve for the flags given with --help (by default: pendulum-medium-replay).
      try {
        show_resolved_defaults(cli, argc, argv);
      } catch (const Error&) {  // bad other flags: show the help anyway, with the declared notes
      }
      cli.print_help(std::cout);
      std::cout << "Defaults shown are those of the preset that runs with the flags given (here: "
                << preset_of(cli, cli.str("env"), cli.str("generate"))
                << "); try --preset NAME --help.\n";
      return 0;
    }
    if (!cli.parse(argc, argv)) return 0;
    std::vector<std::string> args(argv + 1, argv + argc);
    bool resuming = false;
    if (cli.has("resume")) {
      // A resumed run takes its flags from the original command line (args.txt), so it cannot
      // silently continue with different settings.
      const fs::path dir = cli.str("resume");
      const fs::path saved = dir / "args.txt";
      if (!fs::exists(saved))
        throw InvalidArgument("nothing to resume", saved.string(), "a directory written by sdv_train", "no args.txt");
      if (args.size() != 2)
        throw InvalidArgument("--resume takes no other flags", "sdv_train", "--resume DIR", "more arguments");
      args.clear();
      std::ifstream in(saved);
      for (std::string line; std::getline(in, line);) args.push_back(line);
      std::vector<char*> av{argv[0]};
      for (auto& a : args) av.push_back(a.data());
      cli = io::Cli("sdv_train", "");
      declare(cli);
      cli.parse(static_cast<int>(av.size()), av.data());
      if (fs::path(cli.str("out")) != dir && fs::absolute(cli.str("out")) != fs::absolute(dir))
        throw InvalidArgument("args.txt names another output directory", saved.string(), dir.string(), cli.str("out"));
      resuming = true;
    }
    // Before any thread starts (OpenMP's pool, the progress ticker), so that all inherit the mask.
    io::DeferredSignals signals({SIGINT, SIGTERM});
    programs::use_threads_flag(cli);
    const int rc = envs::with_builtin_environment(cli.str("env"), [&](auto env, auto term) { return train(cli, env, term, resuming, args, signals); });
    // A stop asked for after training's last poll finds the work done: taken here, it does not end
    // the process by its default action when the mask is restored on the way out.
    while (signals.take() != 0) {
    }
    return rc;
  });
}
