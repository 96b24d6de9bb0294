#pragma once
// Elementwise activations. Forward writes the activation of Z into A. Backward turns the
// gradient with respect to A into the gradient with respect to Z in place, reading whichever of
// Z or A gives the derivative cheapest (ReLU and Tanh from A; Swish needs Z).
#include <sdv/core/error.hpp>
#include <sdv/core/types.hpp>

#include <string>

namespace sdv::nn {

enum class Activation : std::uint8_t { Identity = 0, ReLU = 1, Swish = 2, Tanh = 3 };

inline const char* to_string(Activation a) {
  switch (a) {
    case Activation::Identity: return "identity";
    case Activation::ReLU: return "relu";
    case Activation::Swish: return "swish";
    case Activation::Tanh: return "tanh";
  }
  return "unknown";
}

inline Activation activation_from_string(const std::string& s) {
  if (s == "identity" || s == "linear") return Activation::Identity;
  if (s == "relu") return Activation::ReLU;
  if (s == "swish" || s == "silu") return Activation::Swish;
  if (s == "tanh") return Activation::Tanh;
  throw InvalidArgument("unknown activation '" + s + "'", "activation_from_string",
                        "identity, relu, swish or tanh", s);
}

/// A = f(Z), column by column (Z and A have the same shape; A may alias Z for non-Swish).
template <class S, class ZT, class AT>
void activate(Activation act, const ZT& z, AT&& a) {
  switch (act) {
    case Activation::Identity: a = z; break;
    case Activation::ReLU: a = z.cwiseMax(S(0)); break;
    case Activation::Swish: a = z.array() / (S(1) + (-z.array()).exp()); break;
    case Activation::Tanh: a = z.array().tanh(); break;
  }
}

/// Scalar derivative helpers, used by the fused backward kernel.
template <class S>
inline S swish_grad(S z) {
  const S sig = S(1) / (S(1) + std::exp(-z));
  return sig * (S(1) + z * (S(1) - sig));
}

}  // namespace sdv::nn
