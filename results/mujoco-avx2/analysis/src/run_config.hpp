#pragma once
// scratch: the settings a finished sdv_train run was made with, read from its config.json (the flat
// object sdv_train writes), so that an analysis rebuilds the run's pipeline with the run's own
// budget and stopping criteria instead of a copy of one sweep's. The checkpoint's sizes and
// counters must match the pipeline it is loaded into.
#include <sdv/algo/sdv.hpp>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

/// The text after `"key":` in a flat JSON object (up to the next ',' or '}'), quotes stripped.
inline std::string config_value(const std::string& text, const std::string& file, const std::string& key) {
  const std::string tag = "\"" + key + "\":";
  const auto at = text.find(tag);
  if (at == std::string::npos) throw std::runtime_error(file + ": no key '" + key + "'");
  const auto from = text.find_first_not_of(" \t", at + tag.size());
  const auto to = text.find_first_of(",}\n", from);
  std::string v = text.substr(from, to - from);
  if (v.size() >= 2 && v.front() == '"' && v.back() == '"') v = v.substr(1, v.size() - 2);
  return v;
}

inline double config_number(const std::string& text, const std::string& file, const std::string& key) {
  const std::string v = config_value(text, file, key);
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || *end) throw std::runtime_error(file + ": '" + key + "' is not a number: " + v);
  return x;
}

/// The preset's config with the run's seed, budget and phase-1 stopping criteria. Refuses a run of
/// another preset or seed than the ones the command line names, and one of another variant than SDV.
inline sdv::algo::SdvConfig run_config(const std::string& run_dir, sdv::Index obs_dim, sdv::Index act_dim,
                                       const std::string& preset, unsigned long long seed) {
  const std::string file = run_dir + "/config.json";
  std::ifstream in(file);
  if (!in) throw std::runtime_error(file + ": cannot open (a run directory of sdv_train?)");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  if (const std::string p = config_value(text, file, "preset"); p != preset)
    throw std::runtime_error(file + ": the run's preset is '" + p + "', the command line says '" + preset + "'");
  if (const double s = config_number(text, file, "seed"); s != static_cast<double>(seed))
    throw std::runtime_error(file + ": the run's seed is " + config_value(text, file, "seed") +
                             ", the command line says " + std::to_string(seed));
  if (const std::string v = config_value(text, file, "variant"); v != "sdv")
    throw std::runtime_error(file + ": a run of variant '" + v + "'; the preset's settings are SDV's ('sdv')");
  sdv::algo::SdvConfig cfg = sdv::algo::make_config(obs_dim, act_dim, preset);
  cfg.seed = seed;
  cfg.model_steps = static_cast<sdv::Index>(config_number(text, file, "model_steps"));
  cfg.epochs = static_cast<sdv::Index>(config_number(text, file, "epochs"));
  cfg.holdout_fraction = config_number(text, file, "holdout");
  cfg.phase1_stop.value_tol = config_number(text, file, "value_tol");
  cfg.phase1_stop.value_window = static_cast<sdv::Index>(config_number(text, file, "value_window"));
  cfg.phase1_stop.model_patience = static_cast<sdv::Index>(config_number(text, file, "model_patience"));
  return cfg;
}
