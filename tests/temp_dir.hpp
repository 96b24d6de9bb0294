#pragma once
// A scratch directory for one test, removed with everything in it when the test ends.
//
// Tests that write files take their paths from a TempDir so that a failing ASSERT (which returns
// from the test body) or an exception still removes them, and so that two test processes on one
// machine (two clones, `ctest -j`) never write the same path: the name carries the process id and
// a per-process counter. (Namespace `sdv::tests`, not `testing`, which is GoogleTest's.)
#include <atomic>
#include <filesystem>
#include <string>
#include <system_error>

#include <unistd.h>

namespace sdv::tests {

class TempDir {
 public:
  explicit TempDir(const std::string& tag,
                   const std::filesystem::path& base = std::filesystem::temp_directory_path())
      : path_(unique_path(base, tag)) {
    std::error_code ec;  // a directory left by a killed process that had the same id
    std::filesystem::remove_all(path_, ec);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;  // best effort: a destructor must not throw
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  /// The path of `name` inside the directory (the file is not created).
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  std::string str() const { return path_.string(); }

 private:
  static std::filesystem::path unique_path(const std::filesystem::path& base, const std::string& tag) {
    static std::atomic<int> counter{0};
    return base / ("sdv_" + tag + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
  }

  std::filesystem::path path_;
};

}  // namespace sdv::tests
