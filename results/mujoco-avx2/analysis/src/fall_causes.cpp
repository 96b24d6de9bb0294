// scratch: how a policy's real episodes end. Runs POLICY (deterministic, as the evaluations) for
// EPISODES walker2d or hopper episodes and counts, by episode length, which health condition ended
// the fallen ones (height below / above its range, pitched back / forward, hopper: a state entry
// out of range), and prints the first steps of the short episodes beside the full-length ones and
// the dataset's own episode starts: height, pitch, |action| and the share of saturated action
// entries (|a| > 0.99), so that a policy that falls at once can be told from one that tires.
//   fall_causes ENV POLICY DATASET EPISODES SEED
#include <sdv/algo/policy.hpp>
#include <sdv/data/d4rl_hdf5.hpp>
#include <sdv/envs/mujoco.hpp>

#include "fallable_env.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

using namespace sdv;

namespace {
constexpr int kFirst = 40;  // steps of an episode's start printed
constexpr int kBuckets = 5;
constexpr int kEdges[kBuckets] = {30, 100, 300, 1000, 1001};  // length < edge (the last: full length)
const char* const kBucketName[kBuckets] = {"fell, length < 30", "fell, 30-99", "fell, 100-299", "fell, 300-999",
                                           "full length (1000)"};

struct Start {  // per step of the first kFirst: sums over episodes; each episode's lowest pitch there
  double z[kFirst] = {}, pitch[kFirst] = {}, act[kFirst] = {}, sat[kFirst] = {};
  int n[kFirst] = {};
  std::vector<double> lowest;
  void add(int t, const Eigen::VectorXd& s, const Eigen::VectorXd& a) {
    if (t >= kFirst) return;
    if (t == 0) lowest.push_back(s(1));
    lowest.back() = std::min(lowest.back(), s(1));
    z[t] += s(0), pitch[t] += s(1), act[t] += a.norm() / std::sqrt(static_cast<double>(a.size()));
    sat[t] += (a.array().abs() > 0.99).cast<double>().mean();
    ++n[t];
  }
  void print(const char* name) const {
    std::printf("%s (episodes: %d)\n  step  height   pitch  rms|a|  saturated\n", name, n[0]);
    for (int t = 0; t < kFirst; t += (t < 10 ? 1 : 3))
      if (n[t]) std::printf("  %4d  %6.3f  %+6.3f  %6.3f  %6.1f%%\n", t, z[t] / n[t], pitch[t] / n[t], act[t] / n[t],
                            100 * sat[t] / n[t]);
    print_lowest();
  }
  void print_lowest() const {
    if (lowest.empty()) return;
    std::vector<double> q = lowest;
    std::sort(q.begin(), q.end());
    auto at = [&](double f) { return q[static_cast<std::size_t>(f * static_cast<double>(q.size() - 1))]; };
    std::printf("  lowest pitch in the first %d steps: quantiles 1/10/50/90%% %+.3f %+.3f %+.3f %+.3f;", kFirst,
                at(0.01), at(0.1), at(0.5), at(0.9));
    for (double x : {-0.6, -0.8}) {
      const auto k = std::count_if(q.begin(), q.end(), [&](double v) { return v < x; });
      std::printf("  below %.1f: %.1f%%", x, 100.0 * static_cast<double>(k) / static_cast<double>(q.size()));
    }
    std::printf("\n");
  }
};

template <class Env>
std::string why(const Env&, const Eigen::VectorXd& s1) {
  const double z = s1(0), pitch = s1(1);
  if constexpr (std::is_same_v<Env, envs::Walker2d>) {
    if (z <= 0.8) return "height <= 0.8";
    if (z >= 2.0) return "height >= 2.0";
    if (pitch <= -1) return "pitch <= -1";
    if (pitch >= 1) return "pitch >= 1";
  } else {
    if (s1.tail(s1.size() - 1).array().abs().maxCoeff() >= 100) return "state out of range";
    if (z <= 0.7) return "height <= 0.7";
    if (pitch <= -0.2) return "pitch <= -0.2";
    if (pitch >= 0.2) return "pitch >= 0.2";
  }
  return "other";
}
}  // namespace

template <class Env>
int run(char** argv) {
  Env env;
  const algo::Policy policy = algo::load_policy(argv[2]);
  const data::Dataset d = data::load_d4rl_hdf5(argv[3]);
  const int episodes = std::atoi(argv[4]);
  Rng rng(std::strtoull(argv[5], nullptr, 10));
  rl::TanhGaussianActor<float>::Workspace aws;
  int count[kBuckets] = {};
  double score[kBuckets] = {};
  std::vector<std::pair<std::string, int>> reasons[kBuckets];
  Start early, full, all, data_start;
  double total = 0;
  for (int e = 0; e < episodes; ++e) {
    const RealEpisode ep = real_episode(env, policy, aws, rng);
    const int len = static_cast<int>(ep.obs.size());
    double ret = 0;
    for (double r : ep.reward) ret += r;
    const double sc = envs::normalized_score(ret, env.reference_returns());
    total += sc;
    int b = 0;
    while (!(len < kEdges[b]) && b < kBuckets - 1) ++b;
    if (!ep.fell) b = kBuckets - 1;
    ++count[b], score[b] += sc;
    if (ep.fell) {
      const std::string w = why(env, ep.next.back());
      bool found = false;
      for (auto& [name, k] : reasons[b]) if (name == w) ++k, found = true;
      if (!found) reasons[b].emplace_back(w, 1);
    }
    for (int t = 0; t < len; ++t) {
      (ep.fell && len < 100 ? early : full).add(t, ep.obs[t], ep.act[t]);
      all.add(t, ep.obs[t], ep.act[t]);
    }
  }
  for (const auto& [b, e] : data::episodes(d))
    for (Index j = b; j < e && j - b < kFirst; ++j)
      data_start.add(static_cast<int>(j - b), d.observations.col(j), d.actions.col(j));
  std::printf("policy %s: %d episodes, mean score %.1f\n", argv[2], episodes, total / episodes);
  for (int b = 0; b < kBuckets; ++b) {
    if (!count[b]) continue;
    std::printf("  %-20s %4d episodes (%5.1f%%), mean score %6.1f;", kBucketName[b], count[b], 100.0 * count[b] / episodes,
                score[b] / count[b]);
    for (const auto& [name, k] : reasons[b]) std::printf("  %s: %d", name.c_str(), k);
    std::printf("\n");
  }
  early.print("episodes that fell within 100 steps: their first steps");
  full.print("the other episodes: their first steps");
  data_start.print("the dataset's episodes: their first steps");
  std::printf("all the policy's episodes:");
  all.print_lowest();
  return 0;
}

int main(int argc, char** argv) {
  return with_fallable_env("fall_causes", "ENV POLICY DATASET EPISODES SEED", argc, argv, 6,
                           [&](auto env) { return run<decltype(env)>(argv); });
}
