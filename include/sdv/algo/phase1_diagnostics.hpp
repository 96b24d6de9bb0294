#pragma once
// What phase 1 has learnt, measured on a fixed sample (issue 14, item 2): are the values
// converged, is the advantage weighting active, how good are T and g. All in normalised units.
//   v_mean, q_mean       mean min(V1, V2)(s) and min(Qhat1, Qhat2)(s, a) on the training sample
//   t_at_cap, g_at_cap   fraction of T's and g's weights exp(alpha A) clipped at w_max
//   t_rms_error          sqrt(mean over transitions and outputs of (T's mean - target)^2), on the
//                        holdout sample (the training sample without a holdout)
//   t_mean_std           mean over transitions and outputs of T's sigma, on the same sample
//   tg_rms               the authors' diagnostic: mean over transitions of the RMS over state
//                        dimensions of (T's mean next state - g's mean next state)
//   t_rms_std            the authors' other one: mean over transitions of the RMS of T's sigma
//                        (next state and reward)
// Weights and values need the value functions (alpha != 0); without them they are NaN.
#include <sdv/algo/sdv_models.hpp>
#include <sdv/algo/weighted_mle.hpp>
#include <sdv/data/replay_buffer.hpp>
#include <sdv/data/transition_batch.hpp>
#include <sdv/value/expectile_value_learner.hpp>

#include <array>
#include <cmath>

namespace sdv::algo {

struct Phase1Diagnostics {
  double v_mean = NAN, q_mean = NAN, t_at_cap = NAN, g_at_cap = NAN;
  double t_rms_error = NAN, t_mean_std = NAN, tg_rms = NAN, t_rms_std = NAN;
};

/// The fields in the order files store them (fit files, checkpoints).
inline std::array<double, 8> diagnostic_values(const Phase1Diagnostics& d) {
  return {d.v_mean, d.q_mean, d.t_at_cap, d.g_at_cap, d.t_rms_error, d.t_mean_std, d.tg_rms, d.t_rms_std};
}
inline std::array<double*, 8> diagnostic_fields(Phase1Diagnostics& d) {
  return {&d.v_mean, &d.q_mean, &d.t_at_cap, &d.g_at_cap, &d.t_rms_error, &d.t_mean_std, &d.tg_rms, &d.t_rms_std};
}

/// Sample chunks of the value learner's batch size; the same transitions at every call.
struct DiagnosticsConfig {
  Index chunks = 16;
  std::uint64_t seed = 54321;
};

template <class S>
class Phase1Diagnostician {
 public:
  Phase1Diagnostician(Index obs_dim, Index act_dim, Index batch, DiagnosticsConfig cfg = {}) : cfg_(cfg) {
    b_.resize(obs_dim, act_dim, batch);
    tt_.resize(obs_dim + 1, batch);
    gt_.resize(obs_dim, batch);
    tin_.resize(obs_dim + act_dim, batch);
  }

  /// `values` may be null (alpha = 0); `held` may be null (no holdout: T is judged on `train`).
  Phase1Diagnostics measure(const SdvModels<S>& models, value::ExpectileValueLearner<S>* values, double alpha,
                            double w_max, const data::ReplayBuffer<S>& train, const data::ReplayBuffer<S>* held) {
    Phase1Diagnostics d;
    const Index O = models.cfg.obs_dim, A = models.cfg.act_dim, B = b_.size();
    double n = 0, v = 0, q = 0, tcap = 0, gcap = 0;
    double err2 = 0, sd = 0, tg = 0, rstd = 0, n_err = 0;
    for (int pass = 0; pass < 2; ++pass) {
      const data::ReplayBuffer<S>* src = pass == 0 ? &train : held;
      if (!src) continue;
      Rng rng(cfg_.seed + static_cast<std::uint64_t>(pass));
      for (Index c = 0; c < cfg_.chunks; ++c) {
        src->sample(rng, b_);
        models.state_norm.normalize(b_.obs);
        models.state_norm.normalize(b_.next_obs);
        if (pass == 0 && values) {
          values->advantages(b_, at_, ag_);
          const double lw = std::log(w_max);  // exp(alpha A) >= w_max <=> alpha A >= log w_max
          for (Index j = 0; j < B; ++j) {
            tcap += alpha * static_cast<double>(at_(j)) >= lw ? 1 : 0;
            gcap += alpha * static_cast<double>(ag_(j)) >= lw ? 1 : 0;
          }
          v += static_cast<double>(values->last_v().sum());
          q += static_cast<double>(values->last_qhat().sum());
          n += static_cast<double>(B);
        }
        // T on the holdout when there is one, else on the training sample.
        if (pass == 1 || !held) {
          models.targets(b_.obs, b_.next_obs, b_.reward, tt_, gt_);
          tin_.topRows(O) = b_.obs;
          tin_.bottomRows(A) = b_.act;
          models.transition.forward(tws_, tin_);
          models.guidance.forward(gws_, b_.obs);
          for (Index j = 0; j < B; ++j) {
            double e2 = 0, s2 = 0, d2 = 0;
            for (Index i = 0; i <= O; ++i) {
              const double e = static_cast<double>(tws_.mean(i, j) - tt_(i, j));
              const double ls = static_cast<double>(tws_.log_std(i, tws_.log_std.cols() == 1 ? 0 : j));
              const double s = std::exp(ls);
              e2 += e * e;
              s2 += s * s;
              sd += s;
              // T and g predict the same target (next state or its delta): the difference of
              // their means is that of the next states either way.
              if (i < O) d2 += std::pow(static_cast<double>(tws_.mean(i, j) - gws_.mean(i, j)), 2);
            }
            err2 += e2;
            rstd += std::sqrt(s2 / static_cast<double>(O + 1));
            tg += std::sqrt(d2 / static_cast<double>(O));
            n_err += 1;
          }
        }
      }
    }
    if (n > 0) {
      d.v_mean = v / n;
      d.q_mean = q / n;
      d.t_at_cap = tcap / n;
      d.g_at_cap = gcap / n;
    }
    if (n_err > 0) {
      d.t_rms_error = std::sqrt(err2 / (n_err * static_cast<double>(O + 1)));
      d.t_mean_std = sd / (n_err * static_cast<double>(O + 1));
      d.tg_rms = tg / n_err;
      d.t_rms_std = rstd / n_err;
    }
    return d;
  }

 private:
  DiagnosticsConfig cfg_;
  data::TransitionBatch<S> b_;
  Matrix<S> tt_, gt_, tin_;
  Vector<S> at_, ag_;
  typename models::GaussianMlp<S>::Workspace tws_, gws_;
};

}  // namespace sdv::algo
