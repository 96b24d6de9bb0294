// Writes the committed seed corpora of the fuzz targets (tests/fuzz/corpus/<target>/): small
// valid files made by sdv's own writers, a few truncated variants, and D4RL files in the other
// layouts the reader accepts. Rebuild them with: bash scripts/fuzz.sh --make-corpus
#include "../bad_input/bad_files.hpp"
#if __has_include(<sdv/io/checkpoint.hpp>)
#include "../bad_input/tiny_pipeline.hpp"

#include <sdv/io/checkpoint.hpp>
#endif

#include <sdv/data/d4rl_hdf5.hpp>
#include <sdv/models/gaussian_mlp.hpp>
#include <sdv/nn/mlp.hpp>
#include <sdv/nn/parameter_file.hpp>
#include <sdv/rl/tanh_gaussian_actor.hpp>

#include <filesystem>
#include <iostream>

using namespace sdv;
namespace fs = std::filesystem;

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: make_seed_corpus CORPUS_DIR\n";
    return 2;
  }
  const fs::path root = argv[1];
  const fs::path pf = root / "param_file", h5 = root / "d4rl_hdf5";
  fs::create_directories(pf);
  fs::create_directories(h5);
  auto truncated = [](const fs::path& from, const fs::path& to, std::size_t n) {
    const std::string b = bad_input::read_bytes(from.string());
    bad_input::write_bytes(to.string(), b.substr(0, std::min(n, b.size())));
  };
  Rng rng(1);
  auto mlp = nn::Mlp<float>::make(3, 8, 2, 2, nn::Activation::Swish);
  mlp.init_pytorch_default(rng);
  nn::save_parameters((pf / "mlp.bin").string(), mlp, "mlp");
  auto mlp_d = nn::Mlp<double>::make(2, 6, 1, 1, nn::Activation::Tanh);
  mlp_d.init_pytorch_default(rng);
  nn::save_parameters((pf / "mlp_double.bin").string(), mlp_d, "mlp");
  models::GaussianMlpConfig c;
  c.in_dim = 4;
  c.out_dim = 3;
  c.width = 8;
  c.depth = 2;
  models::GaussianMlp<float> gi(c);
  gi.init_pytorch_default(rng);
  nn::save_parameters((pf / "gaussian_independent.bin").string(), gi, "gaussian_mlp");
  c.variance = models::VarianceMode::StateDependent;
  models::GaussianMlp<float> gd(c);
  gd.init_pytorch_default(rng);
  nn::save_parameters((pf / "gaussian_dependent.bin").string(), gd, "gaussian_mlp");
  rl::TanhGaussianActor<float> actor(3, 1, 8, 2);
  actor.net().init_pytorch_default(rng);
  nn::save_parameters((pf / "actor.bin").string(), actor, "tanh_gaussian_actor");
  truncated(pf / "mlp.bin", pf / "mlp_truncated_header.bin", 30);
  truncated(pf / "mlp.bin", pf / "mlp_truncated_half.bin", fs::file_size(pf / "mlp.bin") / 2);
  truncated(pf / "actor.bin", pf / "actor_truncated_end.bin", fs::file_size(pf / "actor.bin") - 9);
#if __has_include(<sdv/io/checkpoint.hpp>)
  {
    const data::Dataset d = bad_input::tiny_pendulum_data();
    bad_input::TinyPipeline run(bad_input::tiny_config(), d, envs::Pendulum(), envs::Pendulum::termination());
    run.train_models();
    run.train_policy();
    io::save_checkpoint((pf / "checkpoint.bin").string(), run);
    bad_input::TinyPipeline fresh(bad_input::tiny_config(), d, envs::Pendulum(), envs::Pendulum::termination());
    io::save_checkpoint((pf / "checkpoint_start.bin").string(), fresh);
    truncated(pf / "checkpoint.bin", pf / "checkpoint_truncated.bin", fs::file_size(pf / "checkpoint.bin") / 3);
  }
#endif
  // D4RL files: sdv's writer (next_observations, bool flags, vlen metadata datasets), the raw
  // layout (no next_observations, uint8 flags, attribute metadata), gzip-chunked, a user block.
  {
    data::Dataset d;
    const bad_input::D4rlSpec spec = bad_input::good_spec(8, 3, 1);
    const std::string tmp = (h5 / "spec_good.tmp").string();
    bad_input::write_spec(tmp, spec);
    d = data::load_d4rl_hdf5(tmp);
    fs::remove(tmp);
    d.metadata.kind = "medium-replay";
    data::save_d4rl_hdf5((h5 / "sdv_writer.hdf5").string(), d);
  }
  for (const auto& [name, spec] : bad_input::good_d4rl_specs())
    if (name != "good") bad_input::write_spec((h5 / (name + ".hdf5")).string(), spec);
  bad_input::write_spec((h5 / "userblock512.hdf5").string(), bad_input::good_spec(8, 3, 1), 512);
  truncated(h5 / "sdv_writer.hdf5", h5 / "sdv_writer_truncated.hdf5", fs::file_size(h5 / "sdv_writer.hdf5") / 2);
  std::cout << "seed corpus written to " << root << "\n";
  return 0;
}
