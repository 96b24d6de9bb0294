#pragma once
// The built-in environments by name, each with its model-rollout termination function, for
// programs that pick an environment at run time. With SDV_WITH_MUJOCO (the sdv::mujoco CMake
// target) the MuJoCo locomotion tasks halfcheetah, hopper and walker2d are built in too, on their
// bundled models.
#include <sdv/core/error.hpp>
#include <sdv/envs/pendulum.hpp>
#include <sdv/envs/toy.hpp>
#if defined(SDV_WITH_MUJOCO)
#include <sdv/envs/mujoco.hpp>
#endif

#include <string>
#include <utility>

namespace sdv::envs {

inline std::string builtin_environment_names() {
#if defined(SDV_WITH_MUJOCO)
  return "pendulum, toy-continuous, toy-discrete, halfcheetah, hopper, walker2d";
#else
  return "pendulum, toy-continuous, toy-discrete";
#endif
}

/// Calls f(env, termination) with the environment called `name`.
template <class F>
decltype(auto) with_builtin_environment(const std::string& name, F&& f) {
  if (name == "pendulum") return f(Pendulum(), Pendulum::termination());
  if (name == "toy-continuous") return f(ToyContinuous(), ToyContinuous::termination());
  if (name == "toy-discrete") return f(ToyDiscrete(), ToyDiscrete::termination());
#if defined(SDV_WITH_MUJOCO)
  if (name == "halfcheetah") return f(HalfCheetah(), HalfCheetah::termination());
  if (name == "hopper") {
    Hopper env;
    const auto term = env.termination();
    return f(std::move(env), term);
  }
  if (name == "walker2d") {
    Walker2d env;
    const auto term = env.termination();
    return f(std::move(env), term);
  }
#else
  if (name == "halfcheetah" || name == "hopper" || name == "walker2d")
    throw InvalidArgument("environment '" + name + "' needs MuJoCo 2.2, and this build has none "
                          "(install libmujoco-dev, or run scripts/install_deps.sh, and rebuild)",
                          "environment", builtin_environment_names(), name);
#endif
  throw InvalidArgument("unknown environment '" + name + "'", "environment", builtin_environment_names(), name);
}

}  // namespace sdv::envs
