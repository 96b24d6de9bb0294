#pragma once
// An offline RL dataset D of transitions (s, a, r, s'), one transition per column, in double
// precision whatever the file held: statistics (means, return ranges) are computed over millions
// of values, and programs cast batches to their own scalar type when they draw them.
//
// `terminals` and `timeouts` are kept apart because they mean different things: a terminal is the
// environment ending the episode (done = 1, no bootstrapping from s'), a timeout is a truncation
// by a time limit (the episode could have gone on, so value targets must still bootstrap).
#include <sdv/core/checks.hpp>
#include <sdv/core/error.hpp>
#include <sdv/core/types.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace sdv::data {

struct DatasetMetadata {
  std::string env;   // e.g. "hopper-medium-v2"
  std::string kind;  // e.g. "medium", "random", "toy-continuous"
  double behavior_score = std::numeric_limits<double>::quiet_NaN();  // NaN: unknown
  std::uint64_t seed = 0;
  // Made by the collection (NaN / empty where unknown, e.g. a D4RL download):
  double data_score = std::numeric_limits<double>::quiet_NaN();    // mean normalised return of the
                                                                   // data's complete episodes
  double target_score = std::numeric_limits<double>::quiet_NaN();  // the level it was made for
  std::string checksum;  // data::content_checksum at writing ("fnv1a64:<16 hex digits>")
};

struct Dataset {
  Eigen::MatrixXd observations;       // obs_dim x N
  Eigen::MatrixXd actions;            // act_dim x N
  Eigen::MatrixXd next_observations;  // obs_dim x N
  Eigen::VectorXd rewards;            // N
  std::vector<std::uint8_t> terminals;  // N, 0 or 1
  std::vector<std::uint8_t> timeouts;   // N, 0 or 1
  DatasetMetadata metadata;

  Index size() const { return observations.cols(); }
  Index obs_dim() const { return observations.rows(); }
  Index act_dim() const { return actions.rows(); }
  /// The done flag of value targets. Timeouts are truncations and never count.
  bool done(Index i) const { return terminals[static_cast<std::size_t>(i)] != 0; }
};

namespace detail {

inline void check_length(const std::string& field, Index n, Index expected, const std::string& where) {
  if (n != expected)
    throw InvalidArgument("mismatched lengths: observations has " + to_text(expected) +
                              " transitions but " + field + " has " + to_text(n),
                          where, to_text(expected) + " " + field, to_text(n) + " " + field);
}

template <class Derived>
void check_finite_columns(const Eigen::DenseBase<Derived>& m, const std::string& field,
                          const std::string& where) {
  for (Index j = 0; j < m.cols(); ++j)
    for (Index i = 0; i < m.rows(); ++i)
      if (!std::isfinite(m(i, j)))
        throw InvalidArgument("non-finite value in " + field + " at row " + to_text(i) +
                                  " of transition " + to_text(j),
                              where, "a finite number", to_text(m(i, j)));
}

inline void check_flags(const std::vector<std::uint8_t>& flags, const std::string& field,
                        const std::string& where) {
  for (std::size_t i = 0; i < flags.size(); ++i)
    if (flags[i] > 1)
      throw InvalidArgument(field + " flag of transition " + to_text(i) + " is not 0 or 1", where,
                            "0 or 1", to_text(int(flags[i])));
}

/// The checks `episodes` needs to index safely, without the full (slower) validation.
inline void check_lengths(const Dataset& d, const std::string& where) {
  const Index n = d.size();
  check_length("actions", d.actions.cols(), n, where);
  check_length("next_observations", d.next_observations.cols(), n, where);
  check_length("rewards", d.rewards.size(), n, where);
  check_length("terminals", static_cast<Index>(d.terminals.size()), n, where);
  check_length("timeouts", static_cast<Index>(d.timeouts.size()), n, where);
  if (d.next_observations.rows() != d.obs_dim())
    throw InvalidArgument("next_observations and observations have different dimensions", where,
                          to_text(d.obs_dim()) + " rows (as observations)",
                          to_text(d.next_observations.rows()) + " rows");
}

}  // namespace detail

/// Throws InvalidArgument naming the field and the first bad transition. `action_bound` is the
/// half-width of the action box (D4RL MuJoCo: 1); pass infinity to skip the range check.
inline void validate(const Dataset& d, const std::string& where, double action_bound = 1.0) {
  require(action_bound > 0.0, "action bound must be positive",
          where, "> 0", to_text(action_bound));
  if (d.size() == 0) throw InvalidArgument("empty dataset", where, ">= 1 transition", "0 transitions");
  if (d.obs_dim() == 0)
    throw InvalidArgument("observations have no dimensions", where, ">= 1 row", "0 rows");
  if (d.act_dim() == 0) throw InvalidArgument("actions have no dimensions", where, ">= 1 row", "0 rows");
  detail::check_lengths(d, where);
  detail::check_finite_columns(d.observations, "observations", where);
  detail::check_finite_columns(d.actions, "actions", where);
  detail::check_finite_columns(d.next_observations, "next_observations", where);
  detail::check_finite_columns(d.rewards.transpose(), "rewards", where);
  detail::check_flags(d.terminals, "terminals", where);
  detail::check_flags(d.timeouts, "timeouts", where);
  // Slack: float32 files round +-1 actions to values a hair outside the box.
  const double limit = action_bound + 1e-6;
  for (Index j = 0; j < d.size(); ++j)
    for (Index i = 0; i < d.act_dim(); ++i)
      if (std::abs(d.actions(i, j)) > limit)
        throw InvalidArgument("action outside [-" + to_text(action_bound) + ", " +
                                  to_text(action_bound) + "] at row " + to_text(i) +
                                  " of transition " + to_text(j),
                              where, "|a| <= " + to_text(action_bound), to_text(d.actions(i, j)));
}

/// Episodes as half-open column ranges [begin, end). An episode ends at a terminal, at a timeout,
/// at the end of the data, or where the next transition does not start from this one's next state
/// (L2 distance > 1e-6, IQL's split_into_trajectories rule): files such as D4RL's replay
/// datasets concatenate episodes without always flagging the seams.
inline std::vector<std::pair<Index, Index>> episodes(const Dataset& d) {
  detail::check_lengths(d, "episodes");
  std::vector<std::pair<Index, Index>> out;
  const Index n = d.size();
  Index begin = 0;
  for (Index i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const bool last = i + 1 == n || d.terminals[k] || d.timeouts[k] ||
                      (d.next_observations.col(i) - d.observations.col(i + 1)).norm() > 1e-6;
    if (last) {
      out.emplace_back(begin, i + 1);
      begin = i + 1;
    }
  }
  return out;
}

/// Undiscounted return of each of `eps` (from `episodes(d)`).
inline std::vector<double> episode_returns(const Dataset& d,
                                           const std::vector<std::pair<Index, Index>>& eps) {
  std::vector<double> out;
  out.reserve(eps.size());
  for (const auto& [b, e] : eps) {
    if (b < 0 || e > d.rewards.size() || b > e)
      throw InvalidArgument("episode range outside the dataset", "episode_returns",
                            "within [0, " + to_text(d.rewards.size()) + "]",
                            "[" + to_text(b) + ", " + to_text(e) + ")");
    out.push_back(d.rewards.segment(b, e - b).sum());
  }
  return out;
}

inline std::vector<double> episode_returns(const Dataset& d) { return episode_returns(d, episodes(d)); }

/// The spread of the returns that mean_complete_episode_return averages (the same episodes): a
/// dataset's level says little about what an offline learner gets from it without its spread.
/// All NaN (and count 0) for empty data; stddev is the population's (divides by count).
struct EpisodeReturnStats {
  std::size_t count = 0;
  double mean = std::numeric_limits<double>::quiet_NaN();
  double stddev = std::numeric_limits<double>::quiet_NaN();
  double min = std::numeric_limits<double>::quiet_NaN();
  double max = std::numeric_limits<double>::quiet_NaN();
};

/// Returns of the data's episodes but the last where there is more than one: a collection (or a
/// replay buffer) ends by cutting its last episode, whose return would bias the figures.
inline EpisodeReturnStats complete_episode_return_stats(const Dataset& d) {
  EpisodeReturnStats st;
  if (d.size() == 0) return st;
  std::vector<double> r = episode_returns(d);
  if (r.size() > 1) r.pop_back();
  double sum = 0, lo = r.front(), hi = r.front();
  for (double x : r) {
    sum += x;
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  }
  const double mean = sum / static_cast<double>(r.size());
  double sq = 0;  // two passes: a large mean would swamp one pass's sum of squares
  for (double x : r) sq += (x - mean) * (x - mean);
  st.count = r.size();
  st.mean = mean;
  st.stddev = std::sqrt(sq / static_cast<double>(r.size()));
  st.min = lo;
  st.max = hi;
  return st;
}

/// Mean return of the data's episodes but the last where there is more than one (see
/// complete_episode_return_stats). NaN for empty data. This is the "behaviour level of a dataset"
/// that D4RL-style tables quote.
inline double mean_complete_episode_return(const Dataset& d) { return complete_episode_return_stats(d).mean; }

}  // namespace sdv::data
