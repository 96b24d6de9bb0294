// libFuzzer target: sdv's checked binary formats. Each input is written to a file and loaded as
// every kind of parameter file (Mlp float/double, GaussianMlp in both variance modes, the SAC
// actor) and, where include/sdv/io/checkpoint.hpp exists, as a checkpoint of a tiny SDV pipeline;
// then the same with the trailing checksum recomputed, so that mutations reach the parsers behind
// it. BinaryReader's primitives get the raw bytes too. Loaders may throw sdv::Error (what bad
// input must give); any other exception, a crash, a sanitizer report, a hang (-timeout) or an
// allocation beyond -rss_limit_mb/-malloc_limit_mb is a finding.
#include <sdv/core/binary_io.hpp>
#include <sdv/core/error.hpp>
#include <sdv/models/gaussian_mlp.hpp>
#include <sdv/nn/mlp.hpp>
#include <sdv/nn/parameter_file.hpp>
#include <sdv/rl/tanh_gaussian_actor.hpp>

#if __has_include(<sdv/io/checkpoint.hpp>)
#define SDV_FUZZ_CHECKPOINT 1
#include "../bad_input/tiny_pipeline.hpp"

#include <sdv/io/checkpoint.hpp>
#endif

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <memory>
#include <string>

#include <unistd.h>

using namespace sdv;

namespace {

struct Targets {
  nn::Mlp<float> mlp = nn::Mlp<float>::make(3, 8, 2, 2, nn::Activation::Swish);
  nn::Mlp<double> mlp_d = nn::Mlp<double>::make(2, 6, 1, 1, nn::Activation::Tanh);
  models::GaussianMlp<float> g_ind, g_dep;
  rl::TanhGaussianActor<float> actor{3, 1, 8, 2};
#if defined(SDV_FUZZ_CHECKPOINT)
  data::Dataset data = bad_input::tiny_pendulum_data();
  bad_input::TinyPipeline pipeline{bad_input::tiny_config(), data, envs::Pendulum(), envs::Pendulum::termination()};
#endif
  std::string path;
  Targets() {
    models::GaussianMlpConfig c;
    c.in_dim = 4;
    c.out_dim = 3;
    c.width = 8;
    c.depth = 2;
    g_ind = models::GaussianMlp<float>(c);
    c.variance = models::VarianceMode::StateDependent;
    g_dep = models::GaussianMlp<float>(c);
    const char* dir = ::access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
    path = std::string(dir) + "/sdv_fuzz_param_" + std::to_string(::getpid()) + ".bin";
  }
  ~Targets() { std::remove(path.c_str()); }
};

Targets& targets() {
  static Targets t;
  return t;
}

template <class F>
void expect_only_sdv_errors(const char* what, F&& f) {
  try {
    f();
  } catch (const sdv::Error&) {
    // The documented outcome for bad input.
  } catch (const std::exception& e) {
    std::fprintf(stderr, "FINDING: %s threw a non-sdv exception: %s\n", what, e.what());
    std::abort();
  } catch (...) {
    std::fprintf(stderr, "FINDING: %s threw a non-std exception\n", what);
    std::abort();
  }
}

void load_everything(Targets& t, const std::string& bytes) {
  {
    std::ofstream out(t.path, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  }
  expect_only_sdv_errors("Mlp<float>", [&] { nn::load_parameters(t.path, t.mlp, "mlp"); });
  expect_only_sdv_errors("Mlp<double>", [&] { nn::load_parameters(t.path, t.mlp_d, "mlp"); });
  expect_only_sdv_errors("GaussianMlp (independent)", [&] { nn::load_parameters(t.path, t.g_ind, "gaussian_mlp"); });
  expect_only_sdv_errors("GaussianMlp (dependent)", [&] { nn::load_parameters(t.path, t.g_dep, "gaussian_mlp"); });
  expect_only_sdv_errors("TanhGaussianActor", [&] { nn::load_parameters(t.path, t.actor, "tanh_gaussian_actor"); });
#if defined(SDV_FUZZ_CHECKPOINT)
  expect_only_sdv_errors("checkpoint", [&] { io::load_checkpoint(t.path, t.pipeline); });
#endif
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Targets& t = targets();
  const std::string raw(reinterpret_cast<const char*>(data), size);
  load_everything(t, raw);
  if (size >= 8) {  // the same body behind a valid checksum
    std::string fixed = raw;
    const std::uint64_t h = fnv1a64(fixed.data(), fixed.size() - 8);
    std::memcpy(fixed.data() + fixed.size() - 8, &h, 8);
    load_everything(t, fixed);
  }
  // BinaryReader's primitives, driven by the bytes themselves.
  expect_only_sdv_errors("BinaryReader", [&] {
    BinaryReader r(raw, "fuzz");
    r.get<std::uint8_t>("a");
    r.get_string("s");
    r.get_matrix<float>("m");
    r.get_matrix<double>("d", 2, -1);
    r.expect_end();
  });
  return 0;
}
