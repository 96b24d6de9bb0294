// sdv_bad_input_files DIR: writes the malformed D4RL files of bad_files.hpp (and a few good and
// special ones) into DIR for the program-level driver run_bad_input.sh, with a manifest
// DIR/cases.tsv of "name<TAB>path<TAB>text the error message must contain" lines.
#include "bad_files.hpp"

#include <sdv/nn/mlp.hpp>
#include <sdv/nn/parameter_file.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

using namespace sdv;

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: sdv_bad_input_files DIR\n";
    return 2;
  }
  const std::filesystem::path dir = argv[1];
  std::filesystem::create_directories(dir);
  std::ofstream manifest(dir / "cases.tsv");
  auto file = [&](const std::string& name) { return (dir / name).string(); };
  int failed = 0;
  // Good files: Pendulum's dimensions (obs 3, act 1), and another task's (obs 5, act 2).
  if (!bad_input::write_spec(file("good-pendulum.hdf5"), bad_input::good_spec(64, 3, 1))) ++failed;
  if (!bad_input::write_spec(file("good-obs5-act2.hdf5"), bad_input::good_spec(64, 5, 2))) ++failed;
  for (const auto& c : bad_input::d4rl_cases(dir.string())) {
    bad_input::D4rlSpec spec = bad_input::good_spec();
    c.mutate(spec);
    const std::string p = file(c.name + ".hdf5");
    if (!bad_input::write_spec(p, spec)) {
      std::cerr << "sdv_bad_input_files: could not write " << p << "\n";
      ++failed;
      continue;
    }
    manifest << c.name << '\t' << p << '\t' << c.expect << '\n';
  }
  // Loadable but invalid for training: actions outside [-1, 1].
  {
    bad_input::D4rlSpec spec = bad_input::good_spec();
    spec["actions"].values[3] = 1.5;
    const std::string p = file("actions-out-of-range.hdf5");
    if (!bad_input::write_spec(p, spec)) ++failed;
    manifest << "actions-out-of-range" << '\t' << p << '\t' << "action" << '\n';
  }
  // Raw-byte cases.
  const std::string good = bad_input::read_bytes(file("good-pendulum.hdf5"));
  for (std::size_t n : {std::size_t(0), std::size_t(7), std::size_t(100), good.size() / 3, good.size() / 2, good.size() - 1}) {
    const std::string p = file("truncated-" + std::to_string(n) + ".hdf5");
    bad_input::write_bytes(p, good.substr(0, n));
    manifest << "truncated-" << n << '\t' << p << '\t' << "" << '\n';
  }
  const std::string g = file("garbage.hdf5");
  bad_input::write_bytes(g, bad_input::garbage(4096, 1));
  manifest << "garbage" << '\t' << g << '\t' << "not an HDF5 file" << '\n';
  const std::string sig = file("signature-garbage.hdf5");
  bad_input::write_bytes(sig, std::string("\x89HDF\r\n\x1a\n", 8) + bad_input::garbage(4096, 2));
  manifest << "signature-garbage" << '\t' << sig << '\t' << "" << '\n';
  const std::string text = file("text.hdf5");
  bad_input::write_bytes(text, "observations,actions\n1,2\n");
  manifest << "text" << '\t' << text << '\t' << "not an HDF5 file" << '\n';
  // A parameter file where a dataset is expected.
  const std::string params = file("params.bin");
  nn::save_parameters(params, nn::Mlp<float>::make(3, 4, 1, 1, nn::Activation::ReLU), "mlp");
  manifest << "parameter-file" << '\t' << params << '\t' << "not an HDF5 file" << '\n';
  return failed ? 1 : 0;
}
