#pragma once
// Where the MJCF models bundled with sdv (half_cheetah.xml, hopper.xml, walker2d.xml) are found
// at run time:
//   1. the directory in the environment variable SDV_MUJOCO_MODEL_DIR, when it is set and not
//      empty (an override for relocated installs or for trying other model files);
//   2. otherwise the directory compiled in as SDV_MUJOCO_MODEL_DIR (the sdv_mujoco CMake target
//      defines it: the source tree's assets/mujoco in a build tree, <prefix>/share/sdv/mujoco once
//      installed).
// Every environment also takes an explicit MJCF path, which bypasses both.
#include <sdv/core/error.hpp>

#include <cstdlib>
#include <string>

namespace sdv::envs::mujoco {

inline constexpr const char* kModelDirEnvVar = "SDV_MUJOCO_MODEL_DIR";

/// The directory that holds the bundled models (see the top of this header for the search order).
inline std::string model_directory() {
  if (const char* env = std::getenv(kModelDirEnvVar); env != nullptr && env[0] != '\0')
    return env;
#if defined(SDV_MUJOCO_MODEL_DIR)
  return SDV_MUJOCO_MODEL_DIR;
#else
  throw InvalidArgument("no directory for sdv's bundled MuJoCo models", "sdv::envs::mujoco::model_directory",
                        "the environment variable SDV_MUJOCO_MODEL_DIR, the compile definition "
                        "SDV_MUJOCO_MODEL_DIR (link the sdv::mujoco target), or an explicit MJCF path",
                        "neither is set");
#endif
}

/// The path of bundled model `file` (e.g. "hopper.xml").
inline std::string bundled_model_path(const std::string& file) {
  std::string dir = model_directory();
  if (!dir.empty() && dir.back() != '/') dir += '/';
  return dir + file;
}

}  // namespace sdv::envs::mujoco
