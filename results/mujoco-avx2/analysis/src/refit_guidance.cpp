// scratch (issue 14 analysis): g refitted at other alphas on the converged values of a phase-1
// checkpoint; writes a models.bin per alpha (T from the checkpoint, the new g) for sdv_fit_info.
#include <sdv/algo/sdv.hpp>
#include <sdv/data/d4rl_hdf5.hpp>
#include <sdv/io/checkpoint.hpp>
#include <sdv/nn/parameter_file.hpp>
#include <chrono>
#include <cstdio>
#include <cstdlib>
using namespace sdv;
int main(int argc, char** argv) {
  const std::string in = argv[1], dsp = argv[2], prefix = argv[3];
  const long steps = std::atol(argv[4]);
  std::vector<double> alphas;
  for (int i = 5; i < argc; ++i) alphas.push_back(std::atof(argv[i]));
  auto ds = data::load_d4rl_hdf5(dsp);
  algo::SdvConfig cfg = algo::make_config(11, 3, "hopper-medium");
  cfg.model_steps = 500000; cfg.phase1_stop.value_tol = 0.01; cfg.phase1_stop.value_window = 10000;
  cfg.phase1_stop.model_patience = 20; cfg.value.batch_size = cfg.batch_size;
  BinaryReader r = BinaryReader::from_file(in);
  r.verify_checksum();
  char magic[8]; r.get_bytes(magic, 8, "magic"); r.get<std::uint32_t>("v");
  r.get<std::uint64_t>("fp"); auto m = r.get<std::int64_t>("m"); r.get<std::int64_t>("e");
  for (int i = 0; i < 5; ++i) { for (int k = 0; k < 4; ++k) r.get<std::uint64_t>("rng"); r.get<std::uint8_t>("s"); r.get<double>("s"); }
  r.get<std::uint8_t>("conv");
  algo::Phase1Stopper<float> st(cfg.phase1_stop, cfg.log_every);
  st.read(r, cfg.model_steps / cfg.log_every + 1);
  Rng init(0);
  algo::SdvModels<float> models(cfg.models, data::Normalizer<float>(11), init);
  models.read(r);
  algo::ModelTrainer<float> trainer(cfg, models, init);
  trainer.read(r);
  std::printf("checkpoint at %lld model steps\n", (long long)m);
  const auto rs = algo::reward_scale_for(cfg, ds);
  const Index N = ds.size(), O = 11, A = 3, B = 256;
  // Advantages A_g of every transition from the frozen values.
  std::vector<float> ag_all(N), at_all(N);
  data::TransitionBatch<float> b;
  b.resize(O, A, B);
  Vector<float> at, ag;
  for (Index s = 0; s < N; s += B) {
    for (Index j = 0; j < B; ++j) {
      const Index i = std::min(s + j, N - 1);
      b.obs.col(j) = ds.observations.col(i).cast<float>();
      b.next_obs.col(j) = ds.next_observations.col(i).cast<float>();
      b.act.col(j) = ds.actions.col(i).cast<float>();
      b.reward(j) = static_cast<float>(rs.apply(ds.rewards(i)));
      b.done(j) = ds.done(i) ? 1.f : 0.f;
    }
    models.state_norm.normalize(b.obs);
    models.state_norm.normalize(b.next_obs);
    trainer.values()->advantages(b, at, ag);
    for (Index j = 0; j < B && s + j < N; ++j) { ag_all[s + j] = ag(j); at_all[s + j] = at(j); }
  }
  {
    std::vector<float> s = ag_all; std::sort(s.begin(), s.end());
    std::printf("A_g quantiles: 1%% %.3f 10%% %.3f 50%% %.3f 90%% %.3f 99%% %.3f\n", s[N / 100], s[N / 10], s[N / 2], s[9 * N / 10], s[99 * N / 100]);
  }
  Matrix<float> obs_n = ds.observations.cast<float>(), next_n = ds.next_observations.cast<float>();
  models.state_norm.normalize(obs_n);
  models.state_norm.normalize(next_n);
  for (double alpha : alphas) {
    auto t0 = std::chrono::steady_clock::now();
    algo::SdvModels<float> out = models;
    Rng rng(123);
    out.guidance.init_pytorch_default(rng);
    algo::WeightedMleTrainer<float> tr(out.guidance, {alpha, cfg.w_max, cfg.model_lr});
    typename models::GaussianMlp<float>::Workspace ws;
    out.guidance.prepare(ws, B);
    Matrix<float> y(O, B);
    Vector<float> adv(B);
    double loss = 0;
    for (long k = 0; k < steps; ++k) {
      for (Index j = 0; j < B; ++j) {
        const Index i = static_cast<Index>(rng.uniform() * N);
        ws.net.input.col(j) = obs_n.col(i);
        y.col(j) = next_n.col(i);
        adv(j) = ag_all[i];
      }
      loss = tr.step(ws, y, alpha != 0 ? &adv : nullptr).loss;
    }
    const std::string path = prefix + std::to_string(static_cast<int>(alpha)) + ".bin";
    nn::save_parameters(path, out, "sdv_models");
    std::printf("alpha %g: %ld g steps, last loss %.3f, %.0f s -> %s\n", alpha, steps, loss,
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), path.c_str());
  }
}
