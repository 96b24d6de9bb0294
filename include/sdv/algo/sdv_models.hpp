#pragma once
// SDV's two learned models, in normalised state space:
//   transition T(s', r | s, a): input [s; a] -> Gaussian over [s'; r] (or [s' - s; r])
//   guidance   g(s' | s):       input s      -> Gaussian over s'      (or s' - s)
// The state normaliser belongs to the models: they are saved and loaded together.
#include <sdv/core/binary_io.hpp>
#include <sdv/data/normalizer.hpp>
#include <sdv/models/gaussian_mlp.hpp>

namespace sdv::algo {

struct ModelsConfig {
  Index obs_dim = 0, act_dim = 0;
  bool predict_delta = false;  // predict s' - s instead of s' (both models)
  models::VarianceMode variance = models::VarianceMode::StateIndependent;
  Index transition_width = 256;
  int transition_depth = 3;
  nn::Activation transition_activation = nn::Activation::Swish;
  Index guidance_width = 256;
  int guidance_depth = 2;
  nn::Activation guidance_activation = nn::Activation::ReLU;
};

template <class S = float>
struct SdvModels {
  ModelsConfig cfg;
  models::GaussianMlp<S> transition, guidance;
  data::Normalizer<S> state_norm;

  SdvModels() = default;
  SdvModels(const ModelsConfig& c, data::Normalizer<S> norm, Rng& rng) : cfg(c), state_norm(std::move(norm)) {
    require(state_norm.dim() == c.obs_dim, "normaliser dimension differs from the state dimension",
            "SdvModels", to_text(c.obs_dim), to_text(state_norm.dim()));
    models::GaussianMlpConfig t;
    t.in_dim = c.obs_dim + c.act_dim;
    t.out_dim = c.obs_dim + 1;
    t.width = c.transition_width;
    t.depth = c.transition_depth;
    t.hidden = c.transition_activation;
    t.variance = c.variance;
    transition = models::GaussianMlp<S>(t);
    transition.init_pytorch_default(rng);
    models::GaussianMlpConfig g = t;
    g.in_dim = c.obs_dim;
    g.out_dim = c.obs_dim;
    g.width = c.guidance_width;
    g.depth = c.guidance_depth;
    g.hidden = c.guidance_activation;
    guidance = models::GaussianMlp<S>(g);
    guidance.init_pytorch_default(rng);
  }

  /// Training targets for a normalised batch: T's [s' (or delta); r] and g's s' (or delta).
  void targets(const Matrix<S>& obs_n, const Matrix<S>& next_n, const Vector<S>& reward,
               Matrix<S>& t_target, Matrix<S>& g_target) const {
    const Index O = cfg.obs_dim;
    if (cfg.predict_delta) t_target.topRows(O) = next_n - obs_n;
    else t_target.topRows(O) = next_n;
    t_target.row(O) = reward.transpose();
    g_target = t_target.topRows(O);
  }

  void write(BinaryWriter& w) const {
    w.put<std::uint8_t>(cfg.predict_delta ? 1 : 0);
    state_norm.write(w);
    transition.write(w);
    guidance.write(w);
  }
  void read(BinaryReader& r) {
    const auto delta = r.get<std::uint8_t>("models.predict_delta");
    if ((delta != 0) != cfg.predict_delta)
      throw IoError("models file predicts another target", r.name(),
                    cfg.predict_delta ? "delta next state" : "absolute next state",
                    delta ? "delta next state" : "absolute next state");
    state_norm.read(r);
    transition.read(r);
    guidance.read(r);
  }
};

}  // namespace sdv::algo
