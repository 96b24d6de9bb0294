// sdv_dataset_info FILE [--json]: what sdv sees in a D4RL-layout HDF5 file, i.e. after the
// loader has dropped the steps without a next state, so counts can differ from h5py's.
// Exit codes: 0 loaded and valid; 2 bad arguments, unreadable file, or a dataset that fails
// validation (the report is still printed for the last).
#include <sdv/data/d4rl_hdf5.hpp>
#include <sdv/data/minari_hdf5.hpp>
#include <sdv/data/dataset.hpp>

#include "build_info.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <numeric>
#include <string>
#include <vector>

namespace {

constexpr const char* kUsage =
    "usage: sdv_dataset_info FILE [--json]\n"
    "Loads a D4RL-layout HDF5 file or a Minari dataset (its directory or main_data.hdf5) and\n"
    "prints the number of transitions, observation and action dimensions, episodes, terminals,\n"
    "timeouts, episode-return statistics, metadata and whether the data passes sdv's validation\n"
    "(finite values, consistent lengths, actions in [-1, 1]).\n"
    "  --json      print one JSON object on stdout instead of text\n"
    "  --version   which build this is (sdv version, commit, compiler)\n"
    "  --help      print this message\n"
    "Exit code 0: valid; 2: bad arguments, unreadable file or invalid data.\n";

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (const unsigned char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\b': out += "\\b"; break;
      case '\f': out += "\\f"; break;
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      default:
        if (c < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += static_cast<char>(c);  // UTF-8 bytes pass through
        }
    }
  }
  return out + "\"";
}

/// Shortest text that reads back as the same double; JSON has no NaN or infinity.
std::string json_number(double x) {
  if (!std::isfinite(x)) return "null";
  char buf[32];
  for (int prec = 6; prec <= 17; ++prec) {
    std::snprintf(buf, sizeof buf, "%.*g", prec, x);
    if (std::strtod(buf, nullptr) == x) break;
  }
  return buf;
}

struct Info {
  sdv::Index transitions = 0, obs_dim = 0, act_dim = 0, episodes = 0, terminals = 0, timeouts = 0;
  double ret_mean = 0, ret_min = 0, ret_max = 0;
  sdv::data::DatasetMetadata meta;
  bool valid = true;
  std::string validation_error;
};

Info describe(const sdv::data::Dataset& d, const std::string& path) {
  Info info;
  info.transitions = d.size();
  info.obs_dim = d.obs_dim();
  info.act_dim = d.act_dim();
  info.terminals = std::count_if(d.terminals.begin(), d.terminals.end(), [](auto v) { return v != 0; });
  info.timeouts = std::count_if(d.timeouts.begin(), d.timeouts.end(), [](auto v) { return v != 0; });
  const auto returns = sdv::data::episode_returns(d);
  info.episodes = static_cast<sdv::Index>(returns.size());
  info.ret_mean = std::accumulate(returns.begin(), returns.end(), 0.0) / static_cast<double>(returns.size());
  info.ret_min = *std::min_element(returns.begin(), returns.end());
  info.ret_max = *std::max_element(returns.begin(), returns.end());
  info.meta = d.metadata;
  try {
    sdv::data::validate(d, path);
  } catch (const sdv::InvalidArgument& e) {
    info.valid = false;
    info.validation_error = e.what();
  }
  return info;
}

void print_text(const Info& i, const std::string& path) {
  std::cout << "file:             " << path << "\n"
            << "transitions:      " << i.transitions << "\n"
            << "obs_dim:          " << i.obs_dim << "\n"
            << "act_dim:          " << i.act_dim << "\n"
            << "episodes:         " << i.episodes << "\n"
            << "terminals:        " << i.terminals << "\n"
            << "timeouts:         " << i.timeouts << "\n"
            << "episode return:   mean " << i.ret_mean << ", min " << i.ret_min << ", max " << i.ret_max << "\n"
            << "env:              " << (i.meta.env.empty() ? "(none)" : i.meta.env) << "\n"
            << "kind:             " << (i.meta.kind.empty() ? "(none)" : i.meta.kind) << "\n"
            << "behavior score:   ";
  if (std::isnan(i.meta.behavior_score)) std::cout << "(unknown)\n";
  else std::cout << i.meta.behavior_score << "\n";
  auto score = [](double x) { return std::isnan(x) ? std::string("(unknown)") : sdv::to_text(x); };
  std::cout << "data level:       " << score(i.meta.data_score) << "  (normalised mean return of its complete episodes)\n"
            << "target level:     " << score(i.meta.target_score) << "\n"
            << "checksum:         " << (i.meta.checksum.empty() ? "(none)" : i.meta.checksum + " (checked on loading)") << "\n"
            << "seed:             " << i.meta.seed << "\n"
            << "validation:       " << (i.valid ? "ok" : "FAILED: " + i.validation_error) << "\n";
}

void print_json(const Info& i, const std::string& path) {
  std::cout << "{\"file\": " << json_string(path) << ", \"transitions\": " << i.transitions
            << ", \"obs_dim\": " << i.obs_dim << ", \"act_dim\": " << i.act_dim
            << ", \"episodes\": " << i.episodes << ", \"terminals\": " << i.terminals
            << ", \"timeouts\": " << i.timeouts << ", \"episode_return\": {\"mean\": "
            << json_number(i.ret_mean) << ", \"min\": " << json_number(i.ret_min)
            << ", \"max\": " << json_number(i.ret_max) << "}, \"metadata\": {\"env\": "
            << json_string(i.meta.env) << ", \"kind\": " << json_string(i.meta.kind)
            << ", \"behavior_score\": " << json_number(i.meta.behavior_score)
            << ", \"data_score\": " << json_number(i.meta.data_score)
            << ", \"target_score\": " << json_number(i.meta.target_score)
            << ", \"checksum\": " << json_string(i.meta.checksum)
            << ", \"seed\": " << i.meta.seed << "}, \"valid\": " << (i.valid ? "true" : "false")
            << ", \"validation_error\": " << (i.valid ? "null" : json_string(i.validation_error)) << "}\n";
}

}  // namespace

int main(int argc, char** argv) {
  std::string path;
  bool json = false;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--help" || arg == "-h") {
      std::cout << kUsage;
      return 0;
    } else if (arg == "--version") {
      std::cout << "sdv_dataset_info: " << sdv::programs::build_info() << "\n";
      return 0;
    } else if (arg == "--json") {
      json = true;
    } else if (arg.size() > 1 && arg[0] == '-') {
      std::cerr << "sdv_dataset_info: unknown option '" << arg << "'\n" << kUsage;
      return 2;
    } else if (path.empty()) {
      path = arg;
    } else {
      std::cerr << "sdv_dataset_info: more than one FILE given ('" << path << "', '" << arg << "')\n" << kUsage;
      return 2;
    }
  }
  if (path.empty()) {
    std::cerr << "sdv_dataset_info: no FILE given\n" << kUsage;
    return 2;
  }
  try {
    const sdv::data::Dataset d =
        sdv::data::is_minari_hdf5(path) ? sdv::data::load_minari_hdf5(path) : sdv::data::load_d4rl_hdf5(path);
    const Info info = describe(d, path);
    if (json) print_json(info, path);
    else print_text(info, path);
    if (!info.valid) {
      std::cerr << "sdv_dataset_info: " << info.validation_error << "\n";
      return 2;
    }
    return 0;
  } catch (const sdv::InvalidArgument& e) {
    std::cerr << "sdv_dataset_info: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "sdv_dataset_info: " << e.what() << "\n";
    return 1;
  }
}
