// The README's main job: on the built-in Pendulum, make a medium-replay dataset, train SDV and
// SDV-n (plain offline MBPO) on it for several seeds, evaluate both, print a table of normalised
// scores, and write learning curves (CSV and PNG) and report.json.
#include <sdv/algo/sdv.hpp>
#include <sdv/collect/d4rl_collect.hpp>
#include <sdv/envs/pendulum.hpp>
#include <sdv/io/cli.hpp>
#include <sdv/io/compute_flags.hpp>
#include <sdv/io/csv_logger.hpp>
#include <sdv/io/json.hpp>
#include <sdv/io/progress.hpp>

#include "build_info.hpp"
#include "wait_policy.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <thread>

#if defined(_OPENMP)
#include <omp.h>
#endif

using namespace sdv;
namespace fs = std::filesystem;

namespace {
struct RunResult {
  algo::Variant variant;
  std::uint64_t seed;
  algo::SdvReport report;
};

double mean_of(const std::vector<double>& x) {
  double s = 0;
  for (double v : x) s += v;
  return x.empty() ? NAN : s / static_cast<double>(x.size());
}
double std_of(const std::vector<double>& x) {
  const double m = mean_of(x);
  double s = 0;
  for (double v : x) s += (v - m) * (v - m);
  return x.size() < 2 ? 0.0 : std::sqrt(s / static_cast<double>(x.size() - 1));
}

std::string find_plot_script(const char* argv0) {
  // Next to the sources (build tree) or in the installed share directory.
  for (fs::path p : {fs::path(SDV_SOURCE_DIR) / "scripts" / "plot_curves.py",
                     fs::absolute(argv0).parent_path() / "plot_curves.py"})
    if (fs::exists(p)) return p.string();
  return {};
}
}  // namespace

int main(int argc, char** argv) {
  sdv::programs::wait_passively_unless_chosen(argv);  // first: it may start the program again
  return io::run_main("sdv_quickstart", [&] {
    io::Cli cli("sdv_quickstart",
                "Pendulum end to end: make a medium-replay dataset, train SDV and SDV-n on it,\n"
                "evaluate, and report normalised scores with learning curves.");
    cli.option("seeds", "3", "seeds per variant")
        .option("out", "quickstart_out", "output directory")
        .option("jobs", "2", "runs trained in parallel (each on one thread)")
        .option("model-steps", "", "phase-1 steps (default: the pendulum preset's)")
        .option("epochs", "", "phase-2 epochs of 1000 SAC steps (default: the preset's)")
        .option("dataset-seed", "0", "seed of the behaviour policy that makes the dataset")
        // The authors' choices are the defaults (issue 14); these bring back the earlier ones.
        .option("sac-order", "", "SAC update order: critic-actor-alpha | actor-alpha-critic (critic-actor-alpha)")
        .option("sac-normalize", "", "1: SAC sees normalised states; 0: raw (1)")
        .option("v-loss-on-min", "", "1: expectile loss on min(V1,V2); 0: on each head (1)")
        .option("values-before-update", "", "1: Q target and advantages from the values before each step (1)");
    io::declare_compute_flags(cli);
    {  // --help shows the values that run: the pendulum-medium-replay preset's
      const algo::SdvConfig preset = algo::make_config(3, 1, "pendulum-medium-replay");
      cli.show_default("model-steps", to_text(preset.model_steps))
          .show_default("epochs", to_text(preset.epochs))
          .show_default("sac-order", rl::to_string(preset.sac.order))
          .show_default("sac-normalize", preset.sac_normalized_states ? "1" : "0")
          .show_default("v-loss-on-min", preset.value.v_loss_on_min ? "1" : "0")
          .show_default("values-before-update", preset.value.values_before_update ? "1" : "0");
    }
    cli.version(programs::build_info());
    if (!cli.parse(argc, argv)) return 0;
    const int seeds = static_cast<int>(cli.integer("seeds", 1, 100));
    const int jobs = static_cast<int>(cli.integer("jobs", 1, 64));
    // Every flag is parsed here, before any work: parsed inside the worker threads, a bad value
    // threw out of a std::thread (std::terminate, SIGABRT) after the dataset had been made.
    const std::optional<std::int64_t> model_steps =
        cli.has("model-steps") ? std::optional<std::int64_t>(cli.integer("model-steps", 0)) : std::nullopt;
    const std::optional<std::int64_t> epochs =
        cli.has("epochs") ? std::optional<std::int64_t>(cli.integer("epochs", 1)) : std::nullopt;
    const auto dataset_seed = static_cast<std::uint64_t>(cli.integer("dataset-seed", 0));
    const nn::Compute compute = io::compute_from_flags(cli);
    algo::SdvConfig defaults =
        algo::make_config(envs::Pendulum().obs_dim(), envs::Pendulum().act_dim(), "pendulum-medium-replay");
    if (cli.has("sac-order")) defaults.sac.order = rl::sac_update_order_from_string(cli.str("sac-order"));
    if (cli.has("sac-normalize")) defaults.sac_normalized_states = cli.integer("sac-normalize", 0, 1) != 0;
    if (cli.has("v-loss-on-min")) defaults.value.v_loss_on_min = cli.integer("v-loss-on-min", 0, 1) != 0;
    if (cli.has("values-before-update"))
      defaults.value.values_before_update = cli.integer("values-before-update", 0, 1) != 0;
    const fs::path out = cli.str("out");
    io::OutputDir out_dir(cli.str("out"), "--out", "sdv_quickstart");
    out_dir.keep();
    const auto t0 = std::chrono::steady_clock::now();
    auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };

    // 1. The dataset: SAC's replay buffer up to the point where it reached the medium target.
    envs::Pendulum env;
    data::CollectConfig cc = data::default_collect_config(env.name());
    cc.seed = dataset_seed;
    cc.n_steps = 1000;  // only the replay buffer is kept
    std::printf("[%6.1fs] making the pendulum medium-replay dataset (SAC until score %.0f)\n", elapsed(), cc.medium_target);
    std::fflush(stdout);
    // One progress line per task: the dataset now, then each run (two at a time by default).
    io::Progress progress(stdout, -1, 5.0, t0);
    const int ds_task = progress.add("dataset");
    bool ds_started = false;
    const auto sets = data::make_datasets(env, {"medium-replay"}, cc, [&](const data::CollectEvent& e) {
      if (e.phase != data::CollectEvent::Phase::Train) return;
      // The step total is SAC's cap: training stops earlier, once the score target is reached.
      if (!ds_started) progress.start(ds_task, "SAC", static_cast<double>(e.total), 0, "env steps");
      ds_started = true;
      char note[64];
      std::snprintf(note, sizeof note, "score %.1f (stops at %.0f)", e.score, cc.medium_target);
      if (e.done) progress.finish(ds_task, note, static_cast<double>(e.step));
      else progress.update(ds_task, static_cast<double>(e.step), note);
    });
    const data::Dataset& ds = sets.front();
    const auto eps = data::episodes(ds);
    std::printf("[%6.1fs] dataset: %lld transitions, %zu episodes, behaviour score %.1f\n", elapsed(),
                static_cast<long long>(ds.size()), eps.size(), ds.metadata.behavior_score);

    // 2. SDV and SDV-n on every seed, `jobs` runs at a time.
    std::vector<std::pair<algo::Variant, std::uint64_t>> todo;
    for (auto v : {algo::Variant::Sdv, algo::Variant::SdvN})
      for (int s = 0; s < seeds; ++s) todo.emplace_back(v, static_cast<std::uint64_t>(s));
    std::vector<RunResult> results(todo.size());
    std::mutex print_mutex;
    std::size_t next = 0;
    std::vector<int> run_tasks;
    for (const auto& [v, s] : todo) run_tasks.push_back(progress.add(std::string(algo::to_string(v)) + " seed " + std::to_string(s)));
    auto worker = [&] {
#if defined(_OPENMP)
      omp_set_num_threads(1);
#endif
      for (;;) {
        std::size_t i;
        {
          std::lock_guard<std::mutex> lock(print_mutex);
          if (next >= todo.size()) return;
          i = next++;
        }
        const auto [variant, seed] = todo[i];
        algo::SdvConfig cfg = defaults;
        cfg.apply_variant(variant);
        cfg.seed = seed;
        cfg.compute = compute;
        if (model_steps) cfg.model_steps = *model_steps;
        if (epochs) cfg.epochs = *epochs;
        algo::SdvPipeline<envs::Pendulum, envs::NeverTerminates> run(cfg, ds, env, envs::Pendulum::termination());
        const int task = run_tasks[i];
        int shown_phase = 0;
        std::string last_score;
        run.set_progress_observer([&](int phase, std::int64_t done, std::int64_t total) {
          if (phase != shown_phase) {
            progress.start(task, phase == 1 ? "models" : "policy", static_cast<double>(total), 0,
                           phase == 1 ? "steps" : "SAC steps");
            shown_phase = phase;
          }
          progress.update(task, static_cast<double>(done), last_score);
        });
        run.train_models();
        run.train_policy([&](const algo::PolicyLogRow& row) {
          if (!row.evaluated) return;
          char b[160];
          std::snprintf(b, sizeof b, "[%6.1fs] %-5s seed %llu  epoch %3lld/%lld  return %8.1f  score %6.1f  penalty %.3f",
                        elapsed(), algo::to_string(variant), static_cast<unsigned long long>(seed),
                        static_cast<long long>(row.epoch), static_cast<long long>(cfg.epochs), row.eval.mean,
                        row.eval.normalized_mean, row.rollout.mean_penalty);
          progress.message(b);
          std::snprintf(b, sizeof b, "score %.1f at epoch %lld", row.eval.normalized_mean, static_cast<long long>(row.epoch));
          last_score = b;
        });
        char final_note[64];
        std::snprintf(final_note, sizeof final_note, "final score %.1f", run.report().final_score);
        progress.finish(task, final_note);
        results[i] = {variant, seed, run.report()};
      }
    };
    std::vector<std::thread> pool;
    for (int j = 0; j < std::min<int>(jobs, static_cast<int>(todo.size())); ++j) pool.emplace_back(worker);
    for (auto& t : pool) t.join();

    // 3. Table, curves, report.
    const fs::path csv_path = out / "curves.csv", json_path = out / "report.json", png_path = out / "curves.png";
    {
      // Variant names, not codes, so the file reads on its own; written whole and atomically.
      std::string csv = "variant,seed,step,return,normalised_score\n";
      for (const auto& r : results)
        for (std::size_t k = 0; k < r.report.eval_steps.size(); ++k) {
          char line[160];
          std::snprintf(line, sizeof line, "%s,%llu,%lld,%.17g,%.17g\n", algo::to_string(r.variant),
                        static_cast<unsigned long long>(r.seed), static_cast<long long>(r.report.eval_steps[k]),
                        r.report.eval_returns[k], r.report.eval_scores[k]);
          csv += line;
        }
      write_file_atomically(csv_path.string(), csv);
    }
    std::printf("\n%-8s %-28s %s\n", "variant", "normalised score (mean ± std)", "per seed");
    std::vector<std::pair<std::string, std::string>> variants_json;
    for (auto v : {algo::Variant::Sdv, algo::Variant::SdvN}) {
      std::vector<double> finals;
      std::string per;
      for (const auto& r : results)
        if (r.variant == v) {
          finals.push_back(r.report.final_score);
          char b[32];
          std::snprintf(b, sizeof b, "%s%.1f", per.empty() ? "" : ", ", r.report.final_score);
          per += b;
        }
      std::printf("%-8s %8.1f ± %-18.1f %s\n", algo::to_string(v), mean_of(finals), std_of(finals), per.c_str());
      variants_json.emplace_back(algo::to_string(v),
                                 io::Json::object({{"per_seed", io::Json::array(finals)},
                                                   {"mean", io::Json::num(mean_of(finals))},
                                                   {"std", io::Json::num(std_of(finals))}}, 4));
    }
    std::ofstream(json_path) << io::Json::object(
        {{"task", io::Json::str("pendulum-medium-replay")},
         {"dataset", io::Json::object({{"transitions", io::Json::num(static_cast<double>(ds.size()))},
                                       {"episodes", io::Json::num(static_cast<double>(eps.size()))},
                                       {"behavior_score", io::Json::num(ds.metadata.behavior_score)}}, 2)},
         {"seeds", io::Json::num(seeds)},
         {"options", io::Json::object({{"sac_order", io::Json::str(rl::to_string(defaults.sac.order))},
                                       {"sac_normalized_states", defaults.sac_normalized_states ? "true" : "false"},
                                       {"v_loss_on_min", defaults.value.v_loss_on_min ? "true" : "false"},
                                       {"values_before_update", defaults.value.values_before_update ? "true" : "false"}}, 2)},
         {"variants", io::Json::object(variants_json, 2)},
         {"wall_seconds", io::Json::num(elapsed())}}) << "\n";
    const std::string plot = find_plot_script(argv[0]);
    bool plotted = false;
    if (!plot.empty()) {
      // The first python3 that has matplotlib (Debian's python3-matplotlib lives in /usr/bin).
      for (const char* py : {"python3", "/usr/bin/python3"}) {
        const std::string title = "Pendulum medium-replay, " + std::to_string(seeds) + " seeds";
        const std::string cmd = std::string(py) + " '" + plot + "' '" + csv_path.string() + "' '" + png_path.string() +
                                "' '" + title + "' > /dev/null 2>&1";
        if ((plotted = std::system(cmd.c_str()) == 0)) break;
      }
    }
    std::printf("\ncurves:  %s\n", csv_path.c_str());
    if (plotted) std::printf("plot:    %s\n", png_path.c_str());
    else std::printf("plot:    not made (needs python3 with matplotlib: apt-get install python3-matplotlib)\n");
    std::printf("report:  %s\n", json_path.c_str());
    std::printf("total time %.1fs\n", elapsed());
    return 0;
  });
}
