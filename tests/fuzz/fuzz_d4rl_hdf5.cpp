// libFuzzer target: sdv's D4RL HDF5 reader. Each input is written to a file and given to
// load_d4rl_hdf5, which may throw sdv::Error (what bad input must give); any other exception, a
// crash or sanitizer report in sdv's code or in libhdf5, a hang (-timeout) or an allocation
// beyond -rss_limit_mb/-malloc_limit_mb is a finding. libhdf5 itself is not instrumented: its
// crashes are found, its coverage does not guide the search (only sdv's does).
#include <sdv/core/error.hpp>
#include <sdv/data/d4rl_hdf5.hpp>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <string>

#include <unistd.h>

namespace {

struct TempFile {
  std::string path = std::string(::access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp") + "/sdv_fuzz_d4rl_" +
                     std::to_string(::getpid()) + ".hdf5";
  ~TempFile() { std::remove(path.c_str()); }
};

const std::string& temp_path() {
  static const TempFile f;
  return f.path;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string& path = temp_path();
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  try {
    const sdv::data::Dataset d = sdv::data::load_d4rl_hdf5(path);
    // What loads must be consistent: every column has its row count.
    if (d.actions.cols() != d.size() || d.next_observations.cols() != d.size() || d.rewards.size() != d.size() ||
        d.terminals.size() != static_cast<std::size_t>(d.size()) ||
        d.timeouts.size() != static_cast<std::size_t>(d.size()) || d.next_observations.rows() != d.obs_dim()) {
      std::fprintf(stderr, "FINDING: load_d4rl_hdf5 returned an inconsistent dataset\n");
      std::abort();
    }
  } catch (const sdv::Error&) {
    // The documented outcome for bad input.
  } catch (const std::exception& e) {
    std::fprintf(stderr, "FINDING: load_d4rl_hdf5 threw a non-sdv exception: %s\n", e.what());
    std::abort();
  } catch (...) {
    std::fprintf(stderr, "FINDING: load_d4rl_hdf5 threw a non-std exception\n");
    std::abort();
  }
  if (H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL) != 0) {
    std::fprintf(stderr, "FINDING: load_d4rl_hdf5 left HDF5 objects open\n");
    std::abort();
  }
  return 0;
}
