// Bad-input campaign for sdv's loaders (Reliability, item 3): parameter files (Mlp, GaussianMlp in
// both variance modes, the SAC actor), BinaryReader, and D4RL HDF5 files. Each case feeds one
// malformed input and requires an sdv::IoError whose message names the file (and the field or
// key), never another exception, a crash, a hang or a huge allocation; objects that fail to
// load stay unchanged. The number of cases is printed at the end ("bad-input loader cases: N").
#include "bad_files.hpp"
#if __has_include(<sdv/io/checkpoint.hpp>)
#include "tiny_pipeline.hpp"

#include <sdv/io/checkpoint.hpp>
#endif

#include <sdv/core/binary_io.hpp>
#include <sdv/core/error.hpp>
#include <sdv/models/gaussian_mlp.hpp>
#include <sdv/nn/mlp.hpp>
#include <sdv/nn/parameter_file.hpp>
#include <sdv/rl/tanh_gaussian_actor.hpp>

#include "../temp_dir.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <memory>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <sys/stat.h>
#include <unistd.h>

using namespace sdv;
namespace fs = std::filesystem;
using sdv::nn::Activation;

namespace {

std::size_t g_cases = 0;

class CountPrinter : public ::testing::Environment {
 public:
  void TearDown() override { std::printf("bad-input loader cases: %zu\n", g_cases); }
};
const auto* const kPrinter = ::testing::AddGlobalTestEnvironment(new CountPrinter);

// tmpfs where there is one: the campaign writes tens of thousands of small files.
fs::path scratch_base() {
  std::error_code ec;
  if (fs::is_directory("/dev/shm", ec) && ::access("/dev/shm", W_OK) == 0) return "/dev/shm";
  return fs::temp_directory_path();
}

class TempDir : public sdv::tests::TempDir {
 public:
  explicit TempDir(const std::string& tag) : sdv::tests::TempDir("bad_input_" + tag, scratch_base()) {}
};

/// Runs `load` and requires an IoError whose message contains `path` and `expect`. Returns the
/// message ("" on failure, with the failure recorded).
std::string expect_io_error(const std::function<void()>& load, const std::string& path, const std::string& expect,
                            const std::string& label) {
  ++g_cases;
  try {
    load();
  } catch (const IoError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(path), std::string::npos) << label << ": message does not name the file: " << m;
    if (!expect.empty()) {
      EXPECT_NE(m.find(expect), std::string::npos) << label << ": message lacks '" << expect << "': " << m;
    }
    return m;
  } catch (const std::exception& e) {
    ADD_FAILURE() << label << ": expected sdv::IoError, got another exception: " << e.what();
    return "";
  } catch (...) {
    ADD_FAILURE() << label << ": expected sdv::IoError, got a non-std exception";
    return "";
  }
  ADD_FAILURE() << label << ": malformed input was accepted";
  return "";
}

/// Runs `load` on an input that may or may not be valid (a mutated file with a fixed checksum):
/// it may succeed or throw IoError, nothing else.
bool load_or_io_error(const std::function<void()>& load, const std::string& label) {
  ++g_cases;
  try {
    load();
    return true;
  } catch (const IoError&) {
    return false;
  } catch (const std::exception& e) {
    ADD_FAILURE() << label << ": expected success or sdv::IoError, got: " << e.what();
  } catch (...) {
    ADD_FAILURE() << label << ": expected success or sdv::IoError, got a non-std exception";
  }
  return false;
}

// --- parameter files ---------------------------------------------------------------------------

/// The loaders under test: each knows how to build a fresh object, save it, load a path into
/// one, and compare parameters (to check that a failed load leaves the object unchanged).
struct ParamTarget {
  std::string name, kind;
  std::function<void(const std::string&)> save;               // a valid file
  std::function<void(const std::string&)> load;               // load into the probe object
  std::function<bool()> probe_unchanged;                      // probe still holds its initial values
  std::function<bool()> probe_finite;                         // every parameter is finite
};

template <class T>
auto& params_of(T& o) {
  if constexpr (requires { o.params(); }) return o.params();
  else return o.net().params();
}
template <class T>
void init_of(T& o, Rng& rng) {
  if constexpr (requires { o.init_pytorch_default(rng); }) o.init_pytorch_default(rng);
  else o.net().init_pytorch_default(rng);
}

template <class T>
ParamTarget make_target(const std::string& name, const std::string& kind, std::function<T()> make) {
  auto saved = std::make_shared<T>(make());
  Rng rng(11);
  init_of(*saved, rng);
  auto probe = std::make_shared<T>(make());
  Rng rng2(12);
  init_of(*probe, rng2);
  auto initial = std::make_shared<T>(*probe);
  ParamTarget t;
  t.name = name;
  t.kind = kind;
  t.save = [saved, kind](const std::string& p) { nn::save_parameters(p, *saved, kind); };
  t.load = [probe, kind](const std::string& p) { nn::load_parameters(p, *probe, kind); };
  t.probe_unchanged = [probe, initial] { return params_of(*probe) == params_of(*initial); };
  t.probe_finite = [probe] { return params_of(*probe).allFinite(); };
  // Reset the probe before each load so "unchanged" means "as initialised".
  auto inner_load = t.load;
  t.load = [probe, initial, inner_load](const std::string& p) {
    *probe = *initial;
    inner_load(p);
  };
  return t;
}

models::GaussianMlpConfig gaussian_cfg(models::VarianceMode mode) {
  models::GaussianMlpConfig c;
  c.in_dim = 4;
  c.out_dim = 3;
  c.width = 8;
  c.depth = 2;
  c.variance = mode;
  return c;
}

std::vector<ParamTarget> param_targets() {
  return {
      make_target<nn::Mlp<float>>("mlp-float", "mlp", [] { return nn::Mlp<float>::make(3, 8, 2, 2, Activation::Swish); }),
      make_target<nn::Mlp<double>>("mlp-double", "mlp", [] { return nn::Mlp<double>::make(2, 6, 1, 1, Activation::Tanh); }),
      make_target<models::GaussianMlp<float>>("gaussian-independent", "gaussian_mlp", [] {
        return models::GaussianMlp<float>(gaussian_cfg(models::VarianceMode::StateIndependent));
      }),
      make_target<models::GaussianMlp<float>>("gaussian-dependent", "gaussian_mlp", [] {
        return models::GaussianMlp<float>(gaussian_cfg(models::VarianceMode::StateDependent));
      }),
      make_target<rl::TanhGaussianActor<float>>("actor", "tanh_gaussian_actor",
                                                [] { return rl::TanhGaussianActor<float>(3, 1, 8, 2); }),
  };
}

/// Byte layout of a parameter file, for building structural variants.
struct ParamLayout {
  static constexpr std::size_t kMagic = 0, kVersion = 8, kKindLen = 12, kKind = 20;
};

std::string u64(std::uint64_t v) { return std::string(reinterpret_cast<const char*>(&v), 8); }
std::string u32(std::uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); }
std::string f64(double v) { return std::string(reinterpret_cast<const char*>(&v), 8); }

/// An Mlp payload as Mlp::write lays it out, with every field chosen by the caller.
std::string mlp_payload(const std::vector<std::uint64_t>& sizes, std::uint8_t hidden, std::uint8_t output,
                        std::uint32_t scalar, std::uint64_t extra, std::uint64_t rows, std::uint64_t cols,
                        const std::string& values) {
  std::string s = u32(static_cast<std::uint32_t>(sizes.size()));
  for (auto v : sizes) s += u64(v);
  s += std::string(1, char(hidden)) + std::string(1, char(output)) + u32(scalar) + u64(extra) + u64(rows) + u64(cols);
  return s + values;
}

std::string header(const std::string& kind, std::uint32_t version = nn::kParamFormatVersion) {
  return std::string(nn::kParamMagic, 8) + u32(version) + u64(kind.size()) + kind;
}

TEST(BadParameterFiles, TruncatedFlippedAndGarbageFiles) {
  TempDir dir("params");
  for (const auto& t : param_targets()) {
    const std::string good = dir.file(t.name + ".bin");
    t.save(good);
    ASSERT_NO_THROW(t.load(good)) << t.name;
    const std::string bytes = bad_input::read_bytes(good);
    const std::string p = dir.file(t.name + ".bad");

    // Every truncation length.
    for (std::size_t n = 0; n < bytes.size(); ++n) {
      bad_input::write_bytes(p, bytes.substr(0, n));
      expect_io_error([&] { t.load(p); }, p, "", t.name + " truncated to " + std::to_string(n));
      EXPECT_TRUE(t.probe_unchanged()) << t.name << " changed by a file truncated to " << n;
    }
    // Every byte flipped, checksum left as it is: the checksum (or the magic) catches it.
    for (std::size_t i = 0; i < bytes.size(); ++i) {
      std::string b = bytes;
      b[i] = static_cast<char>(b[i] ^ 0x01);
      bad_input::write_bytes(p, b);
      const std::string m = expect_io_error([&] { t.load(p); }, p, "", t.name + " flipped byte " + std::to_string(i));
      EXPECT_TRUE(m.find("checksum") != std::string::npos || m.find("not an sdv parameter file") != std::string::npos)
          << t.name << " byte " << i << ": " << m;
      EXPECT_TRUE(t.probe_unchanged());
    }
    // Every byte changed with the checksum fixed, so the parser sees it: a structural byte must
    // give an IoError; a changed parameter value may load, but never as NaN or infinity.
    for (std::size_t i = 0; i + 8 < bytes.size(); ++i)
      for (unsigned char x : {0x01, 0x80, 0xFF}) {
        std::string b = bytes;
        b[i] = static_cast<char>(b[i] ^ x);
        bad_input::write_bytes(p, bad_input::fix_checksum(b));
        const std::string label = t.name + " byte " + std::to_string(i) + " ^ " + std::to_string(x);
        if (load_or_io_error([&] { t.load(p); }, label)) EXPECT_TRUE(t.probe_finite()) << label << " loaded non-finite values";
        else EXPECT_TRUE(t.probe_unchanged()) << label;
      }
    // Garbage of many lengths; garbage behind the magic; garbage with a valid checksum.
    for (std::size_t n : {1, 7, 8, 9, 19, 20, 64, 100, 1000, 4096, 100000}) {
      bad_input::write_bytes(p, bad_input::garbage(n, n));
      expect_io_error([&] { t.load(p); }, p, "", t.name + " garbage " + std::to_string(n));
      bad_input::write_bytes(p, std::string(nn::kParamMagic, 8) + bad_input::garbage(n, n + 1));
      expect_io_error([&] { t.load(p); }, p, "", t.name + " magic + garbage " + std::to_string(n));
      bad_input::write_bytes(p, bad_input::with_checksum(std::string(nn::kParamMagic, 8) + bad_input::garbage(n, n + 2)));
      expect_io_error([&] { t.load(p); }, p, "", t.name + " magic + garbage + checksum " + std::to_string(n));
      bad_input::write_bytes(p, bad_input::with_checksum(header(t.kind) + bad_input::garbage(n, n + 3)));
      expect_io_error([&] { t.load(p); }, p, "", t.name + " header + garbage + checksum " + std::to_string(n));
    }
    // Trailing data after a valid payload (checksum fixed): rejected, object unchanged.
    for (std::size_t extra : {1, 8, 1000}) {
      std::string b = bytes.substr(0, bytes.size() - 8) + std::string(extra, '\0');
      bad_input::write_bytes(p, bad_input::with_checksum(b));
      expect_io_error([&] { t.load(p); }, p, "trailing data", t.name + " trailing " + std::to_string(extra));
      EXPECT_TRUE(t.probe_unchanged()) << t.name << ": changed by a file with trailing data";
    }
    EXPECT_TRUE(t.probe_unchanged());
  }
}

TEST(BadParameterFiles, HeaderFields) {
  TempDir dir("header");
  const auto targets = param_targets();
  const ParamTarget& t = targets.front();  // the header is the same for every object
  const std::string good = dir.file("good.bin");
  t.save(good);
  const std::string body = bad_input::read_bytes(good).substr(0, bad_input::read_bytes(good).size() - 8);
  const std::string payload = body.substr(ParamLayout::kKind + t.kind.size());
  const std::string p = dir.file("bad.bin");
  auto check = [&](const std::string& bytes, const std::string& expect, const std::string& label) {
    bad_input::write_bytes(p, bytes);
    expect_io_error([&] { t.load(p); }, p, expect, label);
  };
  check(std::string("SDVPARAN") + body.substr(8) + "01234567", "not an sdv parameter file", "wrong magic");
  check(std::string(8, '\0') + body.substr(8), "not an sdv parameter file", "zero magic");
  for (std::uint32_t v : {0u, 2u, 255u, 0xFFFFFFFFu})
    check(bad_input::with_checksum(header(t.kind, v) + payload), "version", "version " + std::to_string(v));
  for (const std::string& kind : {std::string(""), std::string("mlq"), std::string("gaussian_mlp"),
                                  std::string("mlp\0", 4), std::string(300, 'm')})
    check(bad_input::with_checksum(header(kind) + payload), "another kind", "kind '" + kind.substr(0, 10) + "'");
  // A declared kind length past the end of the file (huge or just one too many).
  for (std::uint64_t n : {std::uint64_t(1) << 63, std::uint64_t(1) << 40, std::uint64_t(~0ull),
                          std::uint64_t(payload.size() + t.kind.size() + 1)})
    check(bad_input::with_checksum(std::string(nn::kParamMagic, 8) + u32(1) + u64(n) + t.kind + payload), "'kind'",
          "kind length " + std::to_string(n));
  // Only a header, header without kind, header and a checksum.
  check(std::string(nn::kParamMagic, 8), "", "magic only");
  check(bad_input::with_checksum(std::string(nn::kParamMagic, 8)), "format_version", "magic + checksum");
  check(bad_input::with_checksum(std::string(nn::kParamMagic, 8) + u32(1)), "'kind'", "no kind");
  check(bad_input::with_checksum(header(t.kind)), "mlp.num_sizes", "no payload");
}

TEST(BadParameterFiles, MlpPayloadFields) {
  TempDir dir("payload");
  auto probe = nn::Mlp<float>::make(3, 8, 2, 2, Activation::Swish);
  Rng rng(3);
  probe.init_pytorch_default(rng);
  const auto initial = probe.params();
  const std::uint64_t n = static_cast<std::uint64_t>(probe.num_params());
  const std::vector<std::uint64_t> sizes = {3, 8, 8, 2};
  std::string values;
  for (std::uint64_t i = 0; i < n; ++i) {
    const float v = 0.01f * float(i);
    values.append(reinterpret_cast<const char*>(&v), 4);
  }
  const std::string p = dir.file("net.bin");
  auto file = [&](const std::string& payload) { return bad_input::with_checksum(header("mlp") + payload); };
  auto check = [&](const std::string& payload, const std::string& expect, const std::string& label) {
    bad_input::write_bytes(p, file(payload));
    expect_io_error([&] { nn::load_parameters(p, probe, "mlp"); }, p, expect, label);
    EXPECT_EQ(probe.params(), initial) << label << ": a rejected file changed the network";
  };
  // Control: the hand-built payload is the real format.
  bad_input::write_bytes(p, file(mlp_payload(sizes, 2, 0, 4, 0, n, 1, values)));
  ASSERT_NO_THROW(nn::load_parameters(p, probe, "mlp"));
  EXPECT_FLOAT_EQ(probe.params()(5), 0.05f);
  probe.params() = initial;

  for (std::uint32_t layers : {0u, 1u, 5u, 1025u, 0xFFFFFFFFu}) {
    std::string pl = u32(layers) + mlp_payload(sizes, 2, 0, 4, 0, n, 1, values).substr(4);
    check(pl, layers > 1024 ? "implausible number of MLP layers" : "", "num_sizes " + std::to_string(layers));
  }
  for (std::size_t i = 0; i < sizes.size(); ++i)
    for (std::uint64_t v : {std::uint64_t(0), std::uint64_t(9), std::uint64_t(1) << 40, ~std::uint64_t(0)}) {
      auto s = sizes;
      s[i] = v;
      check(mlp_payload(s, 2, 0, 4, 0, n, 1, values), "architecture", "size[" + std::to_string(i) + "] = " + std::to_string(v));
    }
  check(mlp_payload({3, 8, 2}, 2, 0, 4, 0, n, 1, values), "architecture", "one layer fewer");
  check(mlp_payload({3, 8, 8, 8, 2}, 2, 0, 4, 0, n, 1, values), "architecture", "one layer more");
  for (std::uint8_t h : {0, 1, 3, 4, 200, 255})
    check(mlp_payload(sizes, h, 0, 4, 0, n, 1, values), h <= 3 ? "architecture" : "unknown activation", "hidden " + std::to_string(h));
  for (std::uint8_t o : {1, 4, 255})
    check(mlp_payload(sizes, 2, o, 4, 0, n, 1, values), o <= 3 ? "architecture" : "unknown activation", "output " + std::to_string(o));
  for (std::uint32_t sc : {0u, 2u, 8u, 16u, 0xFFFFFFFFu}) check(mlp_payload(sizes, 2, 0, sc, 0, n, 1, values), "scalar", "scalar " + std::to_string(sc));
  for (std::uint64_t e : {std::uint64_t(1), std::uint64_t(1) << 62, ~std::uint64_t(0)})
    check(mlp_payload(sizes, 2, 0, 4, e, n, 1, values), "architecture", "extra " + std::to_string(e));
  // The parameter matrix: wrong, huge and zero shapes, and too few values.
  for (auto [r, c] : std::vector<std::pair<std::uint64_t, std::uint64_t>>{
           {n, 2}, {n - 1, 1}, {n + 1, 1}, {0, 0}, {0, 1}, {1, n}, {std::uint64_t(1) << 62, 1},
           {std::uint64_t(1) << 32, std::uint64_t(1) << 32}, {~std::uint64_t(0), ~std::uint64_t(0)}, {n, 0}})
    check(mlp_payload(sizes, 2, 0, 4, 0, r, c, values), "mlp.params", "params " + std::to_string(r) + "x" + std::to_string(c));
  check(mlp_payload(sizes, 2, 0, 4, 0, n, 1, values.substr(0, values.size() - 4)), "mlp.params", "one value short");
  check(mlp_payload(sizes, 2, 0, 4, 0, n, 1, ""), "mlp.params", "no values");
  // Non-finite parameters with a valid checksum.
  for (std::size_t at : {std::size_t(0), std::size_t(n / 2), std::size_t(n - 1)})
    for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                      -std::numeric_limits<float>::infinity(), std::numeric_limits<float>::signaling_NaN()}) {
      std::string v = values;
      std::memcpy(v.data() + 4 * at, &bad, 4);
      check(mlp_payload(sizes, 2, 0, 4, 0, n, 1, v), "non-finite", "non-finite at " + std::to_string(at));
    }
}

TEST(BadParameterFiles, GaussianAndActorFields) {
  TempDir dir("objects");
  const std::string p = dir.file("obj.bin");
  // GaussianMlp: variance mode, log-std range, then the network.
  for (auto mode : {models::VarianceMode::StateIndependent, models::VarianceMode::StateDependent}) {
    models::GaussianMlp<float> g(gaussian_cfg(mode)), probe(gaussian_cfg(mode));
    Rng rng(4);
    g.init_pytorch_default(rng);
    const auto initial = probe.params();
    nn::save_parameters(p, g, "gaussian_mlp");
    const std::string bytes = bad_input::read_bytes(p);
    const std::size_t at = ParamLayout::kKind + std::string("gaussian_mlp").size();  // variance mode byte
    auto variant = [&](std::size_t off, const std::string& repl) {
      std::string b = bytes;
      b.replace(off, repl.size(), repl);
      return bad_input::fix_checksum(b);
    };
    const std::string tag = mode == models::VarianceMode::StateDependent ? "dependent" : "independent";
    for (std::uint8_t m : {std::uint8_t(mode == models::VarianceMode::StateDependent ? 0 : 1), std::uint8_t(2), std::uint8_t(255)}) {
      bad_input::write_bytes(p, variant(at, std::string(1, char(m))));
      expect_io_error([&] { nn::load_parameters(p, probe, "gaussian_mlp"); }, p, "variance mode", tag + " mode " + std::to_string(m));
    }
    for (double v : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(), -1e300, 0.0}) {
      bad_input::write_bytes(p, variant(at + 1, f64(v)));
      expect_io_error([&] { nn::load_parameters(p, probe, "gaussian_mlp"); }, p, "log-std", tag + " min_log_std " + std::to_string(v));
      bad_input::write_bytes(p, variant(at + 9, f64(v)));
      expect_io_error([&] { nn::load_parameters(p, probe, "gaussian_mlp"); }, p, "log-std", tag + " max_log_std " + std::to_string(v));
    }
    // A GaussianMlp of another shape, and an Mlp file given to the Gaussian loader.
    auto other_cfg = gaussian_cfg(mode);
    other_cfg.width = 9;
    models::GaussianMlp<float> other(other_cfg);
    nn::save_parameters(p, other, "gaussian_mlp");
    expect_io_error([&] { nn::load_parameters(p, probe, "gaussian_mlp"); }, p, "architecture", tag + " other width");
    nn::save_parameters(p, nn::Mlp<float>::make(4, 8, 2, 3, Activation::Swish), "mlp");
    expect_io_error([&] { nn::load_parameters(p, probe, "gaussian_mlp"); }, p, "another kind", tag + " mlp file");
    EXPECT_EQ(probe.params(), initial);
  }
  // The actor: log-std range and network.
  rl::TanhGaussianActor<float> actor(3, 1, 8, 2), probe(3, 1, 8, 2);
  nn::save_parameters(p, actor, "tanh_gaussian_actor");
  const std::string bytes = bad_input::read_bytes(p);
  const std::size_t at = ParamLayout::kKind + std::string("tanh_gaussian_actor").size();
  for (double v : {std::numeric_limits<double>::quiet_NaN(), -std::numeric_limits<double>::infinity(), -19.0, 2.5}) {
    for (std::size_t off : {at, at + 8}) {
      std::string b = bytes;
      b.replace(off, 8, f64(v));
      bad_input::write_bytes(p, bad_input::fix_checksum(b));
      expect_io_error([&] { nn::load_parameters(p, probe, "tanh_gaussian_actor"); }, p, "log-std",
                      "actor log_std field " + std::to_string(off) + " = " + std::to_string(v));
    }
  }
  rl::TanhGaussianActor<float> wider(3, 1, 16, 2), other_act(3, 2, 8, 2);
  nn::save_parameters(p, wider, "tanh_gaussian_actor");
  expect_io_error([&] { nn::load_parameters(p, probe, "tanh_gaussian_actor"); }, p, "architecture", "actor wider");
  nn::save_parameters(p, other_act, "tanh_gaussian_actor");
  expect_io_error([&] { nn::load_parameters(p, probe, "tanh_gaussian_actor"); }, p, "architecture", "actor 2 actions");
  nn::save_parameters(p, rl::TanhGaussianActor<double>(3, 1, 8, 2), "tanh_gaussian_actor");
  expect_io_error([&] { nn::load_parameters(p, probe, "tanh_gaussian_actor"); }, p, "scalar", "actor double file");
}

TEST(BadParameterFiles, PathsThatAreNotFiles) {
  TempDir dir("paths");
  for (const auto& t : param_targets()) {
    const std::string missing = dir.file("absent.bin");
    expect_io_error([&] { t.load(missing); }, missing, "cannot open", t.name + " missing file");
    const std::string nested = dir.file("no/such/dir/p.bin");
    expect_io_error([&] { t.load(nested); }, nested, "", t.name + " missing directory");
    expect_io_error([&] { t.load(dir.str()); }, dir.str(), "directory", t.name + " directory");
    const std::string empty = dir.file("empty.bin");
    bad_input::write_bytes(empty, "");
    expect_io_error([&] { t.load(empty); }, empty, "", t.name + " empty file");
    expect_io_error([&] { t.load("/dev/null"); }, "/dev/null", "not a regular file", t.name + " /dev/null");
    expect_io_error([&] { t.load("/dev/zero"); }, "/dev/zero", "not a regular file", t.name + " /dev/zero (endless)");
    const std::string fifo = dir.file("fifo");
    if (!fs::exists(fifo)) {
      ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    }
    expect_io_error([&] { t.load(fifo); }, fifo, "not a regular file", t.name + " FIFO (would block)");
    EXPECT_TRUE(t.probe_unchanged());
  }
}

TEST(BadBinaryReader, DeclaredSizesAndBounds) {
  auto reader = [](const std::string& bytes) { return BinaryReader(bytes, "buf"); };
  auto expect = [&](const std::function<void()>& f, const std::string& what, const std::string& label) {
    expect_io_error(f, "buf", what, label);
  };
  for (std::uint64_t n : {std::uint64_t(9), std::uint64_t(1) << 32, std::uint64_t(1) << 63, ~std::uint64_t(0)}) {
    expect([&] { reader(u64(n) + "abcdefgh").get_string("s"); }, "'s'", "string length " + std::to_string(n));
    expect([&] { reader(u64(n) + u64(n) + "xx").get_matrix<float>("m"); }, "m", "matrix " + std::to_string(n) + "^2");
    expect([&] { reader(u64(1) + u64(n) + "xx").get_matrix<double>("m"); }, "m", "matrix 1x" + std::to_string(n));
    expect([&] { reader(u64(n) + u64(1)).get_matrix<double>("m"); }, "m", "matrix " + std::to_string(n) + "x1");
  }
  expect([&] { reader(u64(2) + u64(2) + f64(1)).get_matrix<double>("m", 2, 2); }, "m", "matrix short");
  expect([&] { reader(u64(2) + u64(3)).get_matrix<double>("m", 2, 2); }, "wrong shape", "matrix shape");
  expect([&] { reader("abc").get<std::uint64_t>("u"); }, "'u'", "short u64");
  expect([&] { reader("").get<std::uint8_t>("b"); }, "'b'", "empty u8");
  expect([&] {
    auto r = reader("1234567");
    r.verify_checksum();
  }, "too short", "checksum of 7 bytes");
  expect([&] {
    auto r = reader("12345678abcdefgh");
    r.verify_checksum();
  }, "checksum", "bad checksum");
  expect([&] {
    auto r = reader(bad_input::with_checksum("xy"));
    r.verify_checksum();
    r.get<std::uint8_t>("x");
    r.expect_end();
  }, "trailing", "trailing byte");
  expect([&] {
    auto r = reader(bad_input::with_checksum("x"));
    r.verify_checksum();
    r.get<std::uint8_t>("x");
    r.get<std::uint8_t>("past");  // the checksum is not data
  }, "'past'", "read into checksum");
  // Found by fuzzing: a dimension >= 2^63 beside a zero one (no data, but a negative Eigen size),
  // and the empty matrix whose data pointer is null (memcpy(nullptr, p, 0) is undefined).
  for (auto [r, c] : std::vector<std::pair<std::uint64_t, std::uint64_t>>{
           {std::uint64_t(1) << 63, 0}, {0, std::uint64_t(1) << 63}, {~std::uint64_t(0), 0}, {0, ~std::uint64_t(0)}})
    expect([&] { reader(u64(r) + u64(c)).get_matrix<float>("m"); }, "implausible shape",
           "matrix " + std::to_string(r) + "x" + std::to_string(c));
  ++g_cases;
  EXPECT_EQ(reader(u64(0) + u64(0)).get_matrix<float>("e").size(), 0);
  ++g_cases;
  EXPECT_EQ(reader(u64(0) + u64(5)).get_matrix<double>("e").cols(), 5);
  // Within bounds everything still works.
  auto ok = reader(u64(3) + "abc" + u64(1) + u64(2) + f64(1) + f64(2));
  EXPECT_EQ(ok.get_string("s"), "abc");
  EXPECT_EQ(ok.get_matrix<double>("m", 1, 2)(0, 1), 2.0);
}

// --- checkpoints (include/sdv/io/checkpoint.hpp, when it is there) ------------------------------
#if __has_include(<sdv/io/checkpoint.hpp>)

TEST(BadCheckpointFiles, TruncatedChangedForeignAndFieldValues) {
  TempDir dir("ckpt");
  using bad_input::TinyPipeline;
  const data::Dataset ds = bad_input::tiny_pendulum_data();
  const algo::SdvConfig cfg = bad_input::tiny_config();
  TinyPipeline run(cfg, ds, envs::Pendulum(), envs::Pendulum::termination());
  run.train_models();
  run.train_policy();  // the checkpoint then holds the model buffer and evaluations too
  const std::string good = dir.file("checkpoint.bin");
  io::save_checkpoint(good, run);
  TinyPipeline probe(cfg, ds, envs::Pendulum(), envs::Pendulum::termination());
  auto load = [&](const std::string& p) { io::load_checkpoint(p, probe); };
  ASSERT_NO_THROW(load(good));
  EXPECT_EQ(probe.epochs_done(), cfg.epochs);
  const std::string bytes = bad_input::read_bytes(good);
  const std::string p = dir.file("bad.bin");
  for (std::size_t n : bad_input::truncation_lengths(bytes.size(), 41)) {
    bad_input::write_bytes(p, bytes.substr(0, n));
    expect_io_error([&] { load(p); }, p, "", "checkpoint truncated to " + std::to_string(n));
  }
  for (std::size_t i = 0; i < bytes.size(); i += 13) {
    std::string b = bytes;
    b[i] = static_cast<char>(b[i] ^ 0x10);
    bad_input::write_bytes(p, b);
    expect_io_error([&] { load(p); }, p, "checksum", "checkpoint byte " + std::to_string(i) + " flipped");
  }
  // Changed bytes with the checksum fixed reach every reader inside the checkpoint.
  for (std::size_t i = 0; i + 8 < bytes.size(); i += 3) {
    std::string b = bytes;
    b[i] = static_cast<char>(b[i] ^ 0xFF);
    bad_input::write_bytes(p, bad_input::fix_checksum(b));
    load_or_io_error([&] { load(p); }, "checkpoint byte " + std::to_string(i) + " ^ 0xff, checksum fixed");
  }
  // Header and field values (magic 8, version 4, fingerprint 8, model steps 8, epochs 8, RNGs).
  const std::string body = bytes.substr(0, bytes.size() - 8);
  auto with = [&](std::size_t off, const std::string& repl) {
    std::string b = body;
    b.replace(off, repl.size(), repl);
    return bad_input::with_checksum(b);
  };
  auto check = [&](const std::string& b, const std::string& expect, const std::string& label) {
    bad_input::write_bytes(p, b);
    expect_io_error([&] { load(p); }, p, expect, label);
  };
  check(with(0, "SDVPARAM"), "not an sdv checkpoint", "parameter-file magic");
  check(with(0, std::string(8, '\0')), "not an sdv checkpoint", "zero magic");
  for (std::uint32_t v : {0u, 1u, 4u, 0xFFFFFFFFu}) check(with(8, u32(v)), "version", "version " + std::to_string(v));
  {  // Version 2 (before the fit-diagnostics flag, this run's last byte: 0) still loads.
    std::string v2 = body.substr(0, body.size() - 1);
    ASSERT_EQ(body.back(), '\0');
    v2.replace(8, 4, u32(2));
    bad_input::write_bytes(p, bad_input::with_checksum(v2));
    EXPECT_NO_THROW(load(p)) << "a version-2 checkpoint";
  }
  check(with(12, u64(0)), "another dataset", "fingerprint 0");
  auto i64 = [](std::int64_t v) { return std::string(reinterpret_cast<const char*>(&v), 8); };
  for (std::int64_t m : {std::int64_t(-1), std::int64_t(cfg.model_steps + 1), std::numeric_limits<std::int64_t>::min()})
    check(with(20, i64(m)), "counters", "model steps " + std::to_string(m));
  for (std::int64_t e : {std::int64_t(-1), std::int64_t(cfg.epochs + 1), std::numeric_limits<std::int64_t>::max()})
    check(with(28, i64(e)), "counters", "epochs " + std::to_string(e));
  for (int g = 0; g < 5; ++g) check(with(36 + 41 * g, std::string(32, '\0')), "RNG", "RNG " + std::to_string(g) + " all zero");
  check(bad_input::with_checksum(body + "x"), "trailing", "trailing byte");
  check(bad_input::with_checksum(body.substr(0, 12)), "checkpoint.fingerprint", "header only");
  for (std::size_t n : {0, 1, 8, 100, 5000}) {
    check(bad_input::garbage(n, n + 9), "", "garbage " + std::to_string(n));
    check(bad_input::with_checksum(body.substr(0, 12) + bad_input::garbage(n, n + 10)), "", "header + garbage " + std::to_string(n));
  }
  // Checkpoints of another dataset, another seed and another configuration.
  {
    TinyPipeline other(cfg, bad_input::tiny_pendulum_data(64, 0.5), envs::Pendulum(), envs::Pendulum::termination());
    io::save_checkpoint(p, other);
    expect_io_error([&] { load(p); }, p, "another dataset", "other dataset's checkpoint");
    TinyPipeline seed1(bad_input::tiny_config(1), ds, envs::Pendulum(), envs::Pendulum::termination());
    io::save_checkpoint(p, seed1);
    expect_io_error([&] { load(p); }, p, "another dataset", "other seed's checkpoint");
    algo::SdvConfig wide = cfg;
    wide.models.transition_width = 9;
    TinyPipeline w(wide, ds, envs::Pendulum(), envs::Pendulum::termination());
    io::save_checkpoint(p, w);
    expect_io_error([&] { load(p); }, p, "architecture", "wider transition model's checkpoint");
    algo::SdvConfig plain = cfg;
    plain.apply_variant(algo::Variant::SdvN);  // no value functions
    TinyPipeline n(plain, ds, envs::Pendulum(), envs::Pendulum::termination());
    io::save_checkpoint(p, n);
    expect_io_error([&] { load(p); }, p, "", "SDV-n checkpoint into SDV");
  }
  // A parameter file, and paths that are not files.
  nn::save_parameters(p, run.sac().actor(), "tanh_gaussian_actor");
  expect_io_error([&] { load(p); }, p, "not an sdv checkpoint", "parameter file");
  expect_io_error([&] { load(dir.file("absent.bin")); }, dir.file("absent.bin"), "cannot open", "missing");
  expect_io_error([&] { load(dir.str()); }, dir.str(), "directory", "directory");
  expect_io_error([&] { load("/dev/zero"); }, "/dev/zero", "not a regular file", "/dev/zero");
  bad_input::write_bytes(p, "");
  expect_io_error([&] { load(p); }, p, "", "empty");
  // After all that, the good checkpoint still loads into the same object.
  EXPECT_NO_THROW(load(good));
}

#endif  // checkpoint.hpp

// --- D4RL HDF5 ---------------------------------------------------------------------------------
#if defined(SDV_WITH_HDF5)

ssize_t open_hdf5_objects() { return H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL); }

TEST(BadD4rlFiles, OneFlawPerFile) {
  TempDir dir("d4rl");
  for (const auto& [name, spec] : bad_input::good_d4rl_specs()) {
    const std::string p = dir.file(name + ".hdf5");
    ASSERT_TRUE(bad_input::write_spec(p, spec)) << name;
    EXPECT_NO_THROW(data::load_d4rl_hdf5(p)) << name;
  }
  // Metadata strings are read from the file's bytes (not through HDF5's vlen conversion): that
  // must give what HDF5 gives, with and without a user block before the HDF5 data.
  for (hsize_t ub : {hsize_t(0), hsize_t(512), hsize_t(4096)}) {
    bad_input::D4rlSpec spec = bad_input::good_spec();
    spec["metadata/env"] = bad_input::text_item("hopper-medium-v2 \xc3\xa9");
    spec["metadata/kind"] = bad_input::text_item("");
    const std::string p = dir.file("userblock" + std::to_string(ub) + ".hdf5");
    ASSERT_TRUE(bad_input::write_spec(p, spec, ub));
    const data::Dataset d = data::load_d4rl_hdf5(p);
    EXPECT_EQ(d.metadata.env, "hopper-medium-v2 \xc3\xa9") << "user block " << ub;
    EXPECT_EQ(d.metadata.kind, "") << "user block " << ub;
    EXPECT_EQ(d.metadata.seed, 7u);
  }
  const auto cases = bad_input::d4rl_cases(dir.str());
  EXPECT_GE(cases.size(), 90u);
  for (const auto& c : cases) {
    bad_input::D4rlSpec spec = bad_input::good_spec();
    c.mutate(spec);
    const std::string p = dir.file(c.name + ".hdf5");
    ASSERT_TRUE(bad_input::write_spec(p, spec)) << c.name << ": could not write the test file";
    const auto t0 = std::chrono::steady_clock::now();
    expect_io_error([&] { data::load_d4rl_hdf5(p); }, p, c.expect, c.name);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_LT(secs, 2.0) << c.name << ": rejecting took " << secs << "s (allocating what the header declares?)";
    EXPECT_EQ(open_hdf5_objects(), 0) << c.name << ": HDF5 handles left open";
  }
}

TEST(BadD4rlFiles, TruncatedGarbageAndNonFiles) {
  TempDir dir("d4rl_raw");
  const std::string good = dir.file("good.hdf5");
  ASSERT_TRUE(bad_input::write_spec(good, bad_input::good_spec(200)));
  ASSERT_NO_THROW(data::load_d4rl_hdf5(good));
  const std::string bytes = bad_input::read_bytes(good);
  const std::string p = dir.file("bad.hdf5");
  for (std::size_t n : bad_input::truncation_lengths(bytes.size(), 61)) {
    bad_input::write_bytes(p, bytes.substr(0, n));
    expect_io_error([&] { data::load_d4rl_hdf5(p); }, p, "", "truncated to " + std::to_string(n));
  }
  const std::string sig("\x89HDF\r\n\x1a\n", 8);
  for (std::size_t n : {1, 8, 100, 511, 512, 4096, 65536}) {
    bad_input::write_bytes(p, bad_input::garbage(n, n));
    expect_io_error([&] { data::load_d4rl_hdf5(p); }, p, "", "garbage " + std::to_string(n));
    bad_input::write_bytes(p, sig + bad_input::garbage(n, n + 1));
    expect_io_error([&] { data::load_d4rl_hdf5(p); }, p, "", "signature + garbage " + std::to_string(n));
    // HDF5 also looks for its signature at 512, 1024, ...: a user block of garbage first.
    bad_input::write_bytes(p, bad_input::garbage(512, n + 2) + sig + bad_input::garbage(n, n + 3));
    expect_io_error([&] { data::load_d4rl_hdf5(p); }, p, "", "user block + signature + garbage " + std::to_string(n));
  }
  // The good file's superblock followed by garbage, and the good file with its middle zeroed.
  bad_input::write_bytes(p, bytes.substr(0, 96) + bad_input::garbage(bytes.size() - 96, 5));
  expect_io_error([&] { data::load_d4rl_hdf5(p); }, p, "", "superblock + garbage");
  bad_input::write_bytes(p, bytes.substr(0, 96) + std::string(bytes.size() - 96, '\0'));
  expect_io_error([&] { data::load_d4rl_hdf5(p); }, p, "", "superblock + zeros");
  bad_input::write_bytes(p, "");
  expect_io_error([&] { data::load_d4rl_hdf5(p); }, p, "", "empty file");
  bad_input::write_bytes(p, "observations,actions,rewards\n1,2,3\n");
  expect_io_error([&] { data::load_d4rl_hdf5(p); }, p, "not an HDF5 file", "CSV text");
  expect_io_error([&] { data::load_d4rl_hdf5(dir.str()); }, dir.str(), "not a regular file", "directory");
  expect_io_error([&] { data::load_d4rl_hdf5(dir.file("absent.hdf5")); }, dir.file("absent.hdf5"), "not found", "missing");
  expect_io_error([&] { data::load_d4rl_hdf5("/dev/null"); }, "/dev/null", "not a regular file", "/dev/null");
  const std::string fifo = dir.file("fifo.hdf5");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  expect_io_error([&] { data::load_d4rl_hdf5(fifo); }, fifo, "not a regular file", "FIFO");
  const std::string loop = dir.file("loop.hdf5");
  fs::create_symlink(loop, loop);
  expect_io_error([&] { data::load_d4rl_hdf5(loop); }, loop, "", "symlink loop");
  // A parameter file is not a dataset either.
  const std::string params = dir.file("policy.hdf5");
  nn::save_parameters(params, rl::TanhGaussianActor<float>(3, 1, 8, 2), "tanh_gaussian_actor");
  expect_io_error([&] { data::load_d4rl_hdf5(params); }, params, "not an HDF5 file", "parameter file");
  EXPECT_EQ(open_hdf5_objects(), 0);
}

/// Changed bytes of a valid file: the loader must load it or throw IoError. Bytes that the HDF5
/// library itself mis-parses badly enough to crash would abort the test; none do in the sampled
/// positions below (see tests/fuzz for the open-ended search).
TEST(BadD4rlFiles, ChangedBytesLoadOrFailCleanly) {
  TempDir dir("d4rl_flip");
  const std::string good = dir.file("good.hdf5");
  ASSERT_TRUE(bad_input::write_spec(good, bad_input::good_spec(40)));
  const std::string bytes = bad_input::read_bytes(good);
  const std::string p = dir.file("flip.hdf5");
  for (std::size_t i = 0; i < bytes.size(); i += 7)
    for (unsigned char x : {0x01, 0xFF}) {
      std::string b = bytes;
      b[i] = static_cast<char>(b[i] ^ x);
      bad_input::write_bytes(p, b);
      load_or_io_error([&] { data::load_d4rl_hdf5(p); }, "byte " + std::to_string(i) + " ^ " + std::to_string(x));
    }
  EXPECT_EQ(open_hdf5_objects(), 0);
}

#endif  // SDV_WITH_HDF5

}  // namespace
