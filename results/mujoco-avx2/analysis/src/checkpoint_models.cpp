// scratch: the models of a phase-1 checkpoint as a models.bin (for sdv_fit_info)
#include <sdv/algo/sdv.hpp>
#include <sdv/io/checkpoint.hpp>
#include <sdv/nn/parameter_file.hpp>
#include <cstdio>
using namespace sdv;
int main(int argc, char** argv) {
  const std::string in = argv[1], out = argv[2];
  algo::SdvConfig cfg = algo::make_config(11, 3, "hopper-medium");
  cfg.model_steps = 500000; cfg.phase1_stop.value_tol = 0.01; cfg.phase1_stop.value_window = 10000;
  cfg.phase1_stop.model_patience = 20;
  BinaryReader r = BinaryReader::from_file(in);
  r.verify_checksum();
  char magic[8]; r.get_bytes(magic, 8, "magic"); r.get<std::uint32_t>("v");
  r.get<std::uint64_t>("fp"); auto m = r.get<std::int64_t>("m"); r.get<std::int64_t>("e");
  for (int i = 0; i < 5; ++i) { for (int k = 0; k < 4; ++k) r.get<std::uint64_t>("rng"); r.get<std::uint8_t>("s"); r.get<double>("s"); }
  r.get<std::uint8_t>("conv");
  algo::Phase1Stopper<float> st(cfg.phase1_stop, cfg.log_every);
  st.read(r, cfg.model_steps / cfg.log_every + 1);
  Rng u(0);
  algo::SdvModels<float> models(cfg.models, data::Normalizer<float>(11), u);
  models.read(r);
  nn::save_parameters(out, models, "sdv_models");
  std::printf("model steps %lld -> %s\n", (long long)m, out.c_str());
}
