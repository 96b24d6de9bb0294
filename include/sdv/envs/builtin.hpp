#pragma once
// The built-in environments by name, each with its model-rollout termination function, for
// programs that pick an environment at run time.
#include <sdv/core/error.hpp>
#include <sdv/envs/pendulum.hpp>
#include <sdv/envs/toy.hpp>

#include <string>

namespace sdv::envs {

inline std::string builtin_environment_names() { return "pendulum, toy-continuous, toy-discrete"; }

/// Calls f(env, termination) with the environment called `name`.
template <class F>
decltype(auto) with_builtin_environment(const std::string& name, F&& f) {
  if (name == "pendulum") return f(Pendulum(), Pendulum::termination());
  if (name == "toy-continuous") return f(ToyContinuous(), ToyContinuous::termination());
  if (name == "toy-discrete") return f(ToyDiscrete(), ToyDiscrete::termination());
  throw InvalidArgument("unknown environment '" + name + "'", "environment", builtin_environment_names(), name);
}

}  // namespace sdv::envs
