// Scratch (issue 14): a phase-1 fit's transition and guidance models, state normaliser and reward
// scale as a flat file that benchmarks/sdv_torch_reference.py --fit reads, so that the PyTorch
// reference runs phase 2 from the very models sdv's phase 2 used.
//   export_fit FIT.bin OUT.bin [task]        (task: a make_config preset, default hopper-medium;
//                                             its environment gives the sizes: hopper 11 x 3,
//                                             walker2d and halfcheetah 17 x 6)
// Layout, little-endian: "SDVFITX1", u32 predict_delta, f64 reward scale, f64 reward shift,
// u32 obs_dim, obs_dim f32 mean, obs_dim f32 std (with the + 1e-3), then T and g, each:
// u32 layers, per layer u32 out, u32 in, out*in f32 weight (row-major, PyTorch's (out, in)),
// out f32 bias; u32 n, n f32 raw log-std.
#include <sdv/algo/sdv.hpp>
#include <sdv/io/models_file.hpp>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>

using namespace sdv;

namespace {
template <class T>
void put(std::ofstream& f, T v) { f.write(reinterpret_cast<const char*>(&v), sizeof v); }

void put_model(std::ofstream& f, const models::GaussianMlp<float>& m) {
  const auto& net = m.net();
  put<std::uint32_t>(f, static_cast<std::uint32_t>(net.num_layers()));
  for (Index l = 0; l < net.num_layers(); ++l) {
    const auto w = net.weight(l);
    put<std::uint32_t>(f, static_cast<std::uint32_t>(w.rows()));
    put<std::uint32_t>(f, static_cast<std::uint32_t>(w.cols()));
    for (Index i = 0; i < w.rows(); ++i)
      for (Index j = 0; j < w.cols(); ++j) put<float>(f, w(i, j));
    const auto b = net.bias(l);
    for (Index i = 0; i < b.size(); ++i) put<float>(f, b(i));
  }
  const auto ls = const_cast<models::GaussianMlp<float>&>(m).raw_log_std();
  put<std::uint32_t>(f, static_cast<std::uint32_t>(ls.size()));
  for (Index i = 0; i < ls.size(); ++i) put<float>(f, ls(i));
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: export_fit FIT.bin OUT.bin [task]\n");
    return 2;
  }
  try {
    const std::string task = argc > 3 ? argv[3] : "hopper-medium";
    const bool hopper = task.rfind("hopper", 0) == 0;
    const algo::SdvConfig cfg = algo::make_config(hopper ? 11 : 17, hopper ? 3 : 6, task);
    Rng rng(0);
    algo::SdvModels<float> models(cfg.models, data::Normalizer<float>(cfg.models.obs_dim), rng);
    const io::ModelsFileInfo info = io::load_models_file(argv[1], models);
    if (models.transition.state_dependent()) throw InvalidArgument("state-dependent variance is not exported", "export_fit", "state-independent", "state-dependent");
    const data::RewardScale rs = info.reward_scale.value_or(data::RewardScale{});
    std::ofstream f(argv[2], std::ios::binary);
    f.write("SDVFITX1", 8);
    put<std::uint32_t>(f, models.cfg.predict_delta ? 1 : 0);
    put<double>(f, rs.scale);
    put<double>(f, rs.shift);
    const auto& n = models.state_norm;
    put<std::uint32_t>(f, static_cast<std::uint32_t>(n.dim()));
    for (Index i = 0; i < n.dim(); ++i) put<float>(f, n.mean()(i));
    for (Index i = 0; i < n.dim(); ++i) put<float>(f, n.stddev()(i));
    put_model(f, models.transition);
    put_model(f, models.guidance);
    if (!f) throw IoError("write failed", argv[2], "a written file", "an error");
    std::printf("%s -> %s (reward scale %.6f%s)\n", argv[1], argv[2], rs.scale,
                info.reward_scale ? "" : ", unknown: 1 assumed");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "export_fit: %s\n", e.what());
    return 1;
  }
  return 0;
}
