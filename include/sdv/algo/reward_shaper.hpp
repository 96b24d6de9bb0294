#pragma once
// Double validation (SDV Eq. 4): a model reward is clipped to the dataset's reward range and
// penalised by how far the transition model's next state lies from the guidance model's
// suggestion: r~ = clip(r, r_min, r_max) - lambda * || s' - mu_g(s) ||, in normalised state space.
#include <sdv/core/error.hpp>
#include <sdv/core/types.hpp>

#include <algorithm>
#include <cmath>
#include <string>

namespace sdv::algo {

enum class PenaltyNorm { L2, L1 };

struct ShapingConfig {
  double lambda = 1.0;
  bool use_mean_next_state = false;  // distance from T's mean instead of its sample
  PenaltyNorm norm = PenaltyNorm::L2;
  double r_min = -1e30, r_max = 1e30;

  void validate(const char* where) const {
    require(lambda >= 0 && std::isfinite(lambda), "penalty coefficient lambda must be >= 0", where, ">= 0", to_text(lambda));
    require(r_min <= r_max, "reward clip range is empty", where, "r_min <= r_max",
            to_text(r_min) + " > " + to_text(r_max));
  }
};

inline PenaltyNorm penalty_norm_from_string(const std::string& s) {
  if (s == "l2") return PenaltyNorm::L2;
  if (s == "l1") return PenaltyNorm::L1;
  throw InvalidArgument("unknown penalty norm '" + s + "'", "penalty_norm_from_string", "l2 or l1", s);
}

/// Shapes column j: returns the penalty; writes the shaped reward into reward(j).
template <class S, class DS, class DG>
S shape_reward(const ShapingConfig& c, const Eigen::MatrixBase<DS>& next_norm,
               const Eigen::MatrixBase<DG>& guide_mean, S& reward) {
  S dist;
  if (c.norm == PenaltyNorm::L2) dist = (next_norm - guide_mean).norm();
  else dist = (next_norm - guide_mean).template lpNorm<1>();
  const S penalty = static_cast<S>(c.lambda) * dist;
  reward = std::clamp(reward, static_cast<S>(c.r_min), static_cast<S>(c.r_max)) - penalty;
  return penalty;
}

}  // namespace sdv::algo
