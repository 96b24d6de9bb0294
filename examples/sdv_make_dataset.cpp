// D4RL-style datasets (random, medium, medium-replay, expert, medium-expert) on a built-in
// environment, written as DIR/<env>-<kind>.hdf5 in the layout sdv_dataset_info and D4RL read.
#include <sdv/collect/d4rl_collect.hpp>
#include <sdv/data/checksum.hpp>
#include <sdv/data/dataset.hpp>
#include <sdv/envs/pendulum.hpp>
#if defined(SDV_WITH_MUJOCO)
#include <sdv/envs/mujoco.hpp>
#endif
#include <sdv/io/cli.hpp>

#if defined(SDV_WITH_HDF5)
#include <sdv/data/d4rl_hdf5.hpp>
#endif

#include "build_info.hpp"
#include "threads_flag.hpp"
#include "wait_policy.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

using namespace sdv;

namespace {

constexpr const char* kProgram = "sdv_make_dataset";

std::vector<std::string> parse_kinds(const std::string& text) {
  std::vector<std::string> kinds;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t comma = text.find(',', pos);
    const std::string k = text.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    if (k == "all") kinds.insert(kinds.end(), {"random", "medium", "medium-replay"});
    else kinds.push_back(k);
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  const auto& known = data::dataset_kinds();
  for (const auto& k : kinds)
    if (std::find(known.begin(), known.end(), k) == known.end())
      throw InvalidArgument("unknown dataset kind '" + k + "'", kProgram,
                            "random, medium, medium-replay, expert, medium-expert or all (comma-separated)", k);
  return kinds;
}

template <envs::Environment Env>
int run(Env env, const io::Cli& cli) {
  // The environment's defaults (data::default_collect_config), then the flags that were given.
  data::CollectConfig cfg = data::default_collect_config(env.name());
  if (cli.has("steps")) cfg.n_steps = cli.integer("steps", 1, 100000000);
  if (cli.has("target-score")) cfg.medium_target = cli.num("target-score");
  if (cli.has("expert-target-score")) cfg.expert_target = cli.num("expert-target-score");
  if (cli.has("target-band")) cfg.target_band = cli.num("target-band", 0.0, 1e9);
  cfg.confirm_episodes = static_cast<int>(cli.integer("confirm-episodes", 1, 100000));
  const double tolerance = cli.num("data-tolerance", 0.0, 1e9);
  cfg.fallback_tolerance = tolerance;
  cfg.fallback_patience = static_cast<int>(cli.integer("fallback-patience", 0, 1000000));
  if (cli.has("max-train-steps")) cfg.max_train_steps = cli.integer("max-train-steps", 1, 100000000);
  cfg.sac.actor_width = cfg.sac.critic_width = cli.integer("hidden", 1, 1 << 16);
  if (cli.has("start-steps")) cfg.online.start_steps = cli.integer("start-steps", 0);
  if (cli.has("eval-every")) cfg.online.eval_every = cli.integer("eval-every", 1);
  if (cli.has("eval-episodes")) cfg.online.eval_episodes = static_cast<int>(cli.integer("eval-episodes", 1, 100000));
  cfg.target_episodes = static_cast<int>(cli.integer("target-episodes", 1, 100000));
  cfg.behavior_episodes = static_cast<int>(cli.integer("behavior-episodes", 1, 100000));
  cfg.progress_every = std::max<Index>(1, cfg.n_steps / 5);
  cfg.seed = static_cast<std::uint64_t>(cli.integer("seed", 0));
  const std::vector<std::string> kinds = parse_kinds(cli.str("kind"));
  cfg.validate();

  // Fail on an unwritable --out before minutes of training, not after.
  const std::string out_dir = cli.str("out");
#if defined(SDV_WITH_HDF5)
  const bool write = !out_dir.empty();
  // Made and checked for writability (an existing read-only directory too) before training.
  std::optional<io::OutputDir> out_guard;
  if (write) {
    out_guard.emplace(out_dir, "--out", kProgram);
    out_guard->keep();
  }
#else
  std::printf("%s: HDF5 is not available (built without SDV_WITH_HDF5): the datasets are made in "
              "memory and summarised, not written%s\n",
              kProgram, out_dir.empty() ? "" : (" to " + out_dir).c_str());
#endif

  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  std::printf("%s: %s, kinds", kProgram, env.name().c_str());
  for (const auto& k : kinds) std::printf(" %s", k.c_str());
  std::printf("; %lld transitions each, medium target %.1f%s, expert target %.1f, training cap %lld steps, seed %llu\n",
              static_cast<long long>(cfg.n_steps), cfg.medium_target,
              cfg.target_band > 0 ? (" +- " + to_text(cfg.target_band) + " (stochastic policy)").c_str()
                                  : " (deterministic evaluation)",
              cfg.expert_target, static_cast<long long>(cfg.max_train_steps),
              static_cast<unsigned long long>(cfg.seed));
  std::fflush(stdout);

  double last_print = -1e9;
  const auto observer = [&](const data::CollectEvent& e) {
    const double now = elapsed();
    // A line every couple of seconds is enough to see that it moves.
    if (!e.done && now - last_print < 2.0) return;
    last_print = now;
    if (e.phase == data::CollectEvent::Phase::Train && e.fallback) {
      std::printf("[%7.1fs] %-7s back to the nearest policy, of training step %lld: %.1f on %d fresh episodes, %s "
                  "%.1f of the target%s\n", now, e.kind.c_str(), static_cast<long long>(e.step), e.score,
                  cfg.confirm_episodes, e.confirmed ? "within" : "NOT within", cfg.fallback_tolerance,
                  e.confirmed ? " (it collects the data; the replay is the buffer up to that step)" : "");
    } else if (e.phase == data::CollectEvent::Phase::Train) {
      const double target = e.kind == "expert" ? cfg.expert_target : cfg.medium_target;
      std::printf("[%7.1fs] %-7s training step %7lld / %lld  eval score %6.1f (target %.1f)%s\n", now,
                  e.kind.c_str(), static_cast<long long>(e.step), static_cast<long long>(e.total), e.score,
                  target,
                  !e.done ? ""
                  : e.gave_up ? "  no judged score nearer the target for --fallback-patience evaluations"
                  : (e.kind != "expert" && cfg.target_band > 0 ? std::abs(e.score - target) <= cfg.target_band
                                                               : e.score >= target)
                      ? "  reached"
                      : "  step cap reached, target NOT reached");
    } else {
      std::printf("[%7.1fs] %-7s collected %8lld / %lld transitions\n", now, e.kind.c_str(),
                  static_cast<long long>(e.step), static_cast<long long>(e.total));
    }
    std::fflush(stdout);
  };
  const std::vector<data::Dataset> made = data::make_datasets(env, kinds, cfg, observer);

  std::printf("\n%-26s %10s %9s %9s %9s %12s %9s %19s %7s %10s %7s\n", "dataset", "size", "episodes", "terminals",
              "timeouts", "mean return", "std", "range", "data", "behaviour", "target");
  for (const auto& d : made) {
    const auto eps = data::episodes(d);
    const data::EpisodeReturnStats ret = data::complete_episode_return_stats(d);  // the cut last episode left out
    int terminals = 0, timeouts = 0;
    for (std::size_t i = 0; i < d.terminals.size(); ++i) {
      terminals += d.terminals[i];
      timeouts += d.timeouts[i];
    }
    const std::string name = d.metadata.env + "-" + d.metadata.kind;
    char range[64];
    std::snprintf(range, sizeof range, "%.1f..%.1f", ret.min, ret.max);
    std::printf("%-26s %10lld %9zu %9d %9d %12.2f %9.2f %19s %7.1f %10.1f %7.1f\n", name.c_str(),
                static_cast<long long>(d.size()), eps.size(), terminals, timeouts, ret.mean, ret.stddev, range,
                d.metadata.data_score, d.metadata.behavior_score, d.metadata.target_score);
  }
  std::printf("(mean return, std, range and data: the data's episodes but the last, which is usually cut, raw "
              "and normalised (data); behaviour: the behaviour policy's normalised mean return on fresh episodes "
              "(replay: over its finished training episodes); target: what the data were made for)\n");
  // A replay's level is not steered: it is the buffer of the SAC run up to where medium training
  // stopped. It is shown beside D4RL's and, in the D4RL-level mode, refused as the medium data are.
  const auto replay_miss = [&](const data::Dataset& d) -> std::string {
    const double d4rl = data::d4rl_v2_medium_replay_score(d.metadata.env);
    if (d.metadata.kind != "medium-replay" || std::isnan(d4rl)) return "";
    const double off = d.metadata.data_score - d4rl;
    const bool within = std::abs(off) <= tolerance;
    std::printf("%s-%s: level %.1f against D4RL v2's %.1f (%+.1f: %s the %g of --data-tolerance); it holds SAC's "
                "first %lld training steps, up to where medium training stopped\n",
                d.metadata.env.c_str(), d.metadata.kind.c_str(), d.metadata.data_score, d4rl, off,
                within ? "within" : "NOT within", tolerance, static_cast<long long>(d.size()));
    if (within || cfg.target_band <= 0) return "";
    return d.metadata.env + "-" + d.metadata.kind + ": the data's level " + to_text(d.metadata.data_score) +
           " is not within " + to_text(tolerance) + " of D4RL v2's " + to_text(d4rl) +
           " (a replay's level is not steered: another --seed trains another SAC)";
  };
  std::string replay_error;
  for (const auto& d : made)
    if (std::string why = replay_miss(d); !why.empty() && replay_error.empty()) replay_error = why;
#if defined(SDV_WITH_HDF5)
  if (write)
    for (const auto& d : made) {
      const std::string path = (std::filesystem::path(out_dir) / (d.metadata.env + "-" + d.metadata.kind + ".hdf5")).string();
      data::save_d4rl_hdf5(path, d);
      std::printf("wrote %s (%s)\n", path.c_str(), data::content_checksum(d).c_str());
    }
#endif
  // Data that missed their level are written (hours of training are not thrown away) but refused
  // as what was asked for.
  if (cfg.target_band > 0)
    for (const auto& d : made)
      if (!std::isnan(d.metadata.target_score) && !(std::abs(d.metadata.data_score - d.metadata.target_score) <= tolerance))
        throw Error(d.metadata.env + "-" + d.metadata.kind + ": the data's level " + to_text(d.metadata.data_score) +
                        " is not within " + to_text(tolerance) + " of the target " +
                        to_text(d.metadata.target_score) +
                        " (more --max-train-steps, another --seed or a wider --target-band may reach it)",
                    kProgram);
  if (!replay_error.empty()) throw Error(replay_error, kProgram);
  std::printf("total time %.1fs\n", elapsed());
  return 0;
}

// One line per built-in environment; its defaults are data::default_collect_config's.
const std::map<std::string, std::function<int(const io::Cli&)>>& environments() {
  static const std::map<std::string, std::function<int(const io::Cli&)>> envs = {
      {"pendulum", [](const io::Cli& c) { return run(envs::Pendulum(), c); }},
#if defined(SDV_WITH_MUJOCO)
      {"halfcheetah", [](const io::Cli& c) { return run(envs::HalfCheetah(), c); }},
      {"hopper", [](const io::Cli& c) { return run(envs::Hopper(), c); }},
      {"walker2d", [](const io::Cli& c) { return run(envs::Walker2d(), c); }},
#endif
  };
  return envs;
}

}  // namespace

int main(int argc, char** argv) {
  sdv::programs::wait_passively_unless_chosen(argv);  // first: it may start the program again
  return io::run_main(kProgram, [&] {
    std::string names;
    for (const auto& [name, _] : environments()) names += (names.empty() ? "" : ", ") + name;
    io::Cli cli(kProgram,
                "Make D4RL-style offline datasets on a built-in environment: random (a randomly initialised\n"
                "SAC actor), medium (SAC trained until it reaches --target-score: on MuJoCo, D4RL v2's medium\n"
                "data level, judged on the stochastic policy that collects; elsewhere its deterministic score),\n"
                "medium-replay (that SAC's replay buffer), expert (SAC trained to --expert-target-score) and\n"
                "medium-expert (medium then expert). Behaviour policies are sampled stochastically. Files are\n"
                "DIR/<env>-<kind>.hdf5 in D4RL's layout (needs HDF5; without it, summaries only).");
    cli.option("env", "pendulum", "environment: " + names)
        .option("kind", "all", "random, medium, medium-replay, expert, medium-expert, or all "
                               "(= random, medium, medium-replay); comma-separated list allowed")
        .option("steps", "", "transitions per random/medium/expert dataset (pendulum: 50000; MuJoCo: 1000000)")
        .option("target-score", "", "normalised score that ends medium training (pendulum: 50; hopper 44.3, walker2d 62.1, "
                                    "halfcheetah 40.7: D4RL v2's medium data)")
        .option("target-band", "", "0: stop once the deterministic evaluation reaches the target; > 0: once the stochastic "
                                   "policy scores within +-band of it, twice (pendulum: 0; MuJoCo: 1.5)")
        .option("confirm-episodes", "30", "episodes of the second, confirming evaluation (target-band > 0)")
        .option("data-tolerance", "3", "with target-band > 0: the data's level must be within this of the target (a "
                                       "MuJoCo medium-replay: of D4RL v2's medium-replay level), else the files are "
                                       "written and the program fails")
        .option("fallback-patience", "0", "with target-band > 0: when SAC jumps over the band, stop after this many judged "
                                          "evaluations without one nearer the target than the nearest so far (within "
                                          "--data-tolerance), and collect with that nearest policy if fresh episodes confirm "
                                          "its level (medium-replay: the buffer up to its step); 0: off, train to the cap")
        .option("expert-target-score", "", "normalised score that ends expert training (95)")
        .option("max-train-steps", "", "cap on environment steps of each SAC training run (pendulum: 30000; MuJoCo: 1000000)")
        .option("seed", "0", "random seed")
        .option("out", "datasets", "output directory (empty: do not write)")
        .option("threads", "1", "threads for batched maths")
        .option("hidden", "256", "hidden width of SAC's actor and critics (2 layers each)")
        .option("start-steps", "", "uniform random actions before SAC's first update (pendulum: 1000; MuJoCo: 10000)")
        .option("eval-every", "", "training steps between evaluations (pendulum: 100; MuJoCo: 1000)")
        .option("eval-episodes", "", "episodes of each deterministic evaluation (pendulum: 10; MuJoCo: 1, progress only)")
        .option("target-episodes", "10", "with target-band > 0: stochastic episodes that judge each evaluation (every "
                                        "5th while more than 10 below the target)")
        .option("behavior-episodes", "100", "episodes that measure each behaviour policy's score");
    cli.version(programs::build_info());
    if (!cli.parse(argc, argv)) return 0;
    programs::use_threads_flag(cli);
    const std::string env = cli.str("env");
    const auto it = environments().find(env);
    if (it == environments().end())
      throw InvalidArgument("unknown environment '" + env + "'", kProgram, names, env);
    return it->second(cli);
  });
}
