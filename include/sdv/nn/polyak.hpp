#pragma once
// Polyak (exponential moving) averaging of target network parameters:
// target <- (1 - tau) * target + tau * source.
#include <sdv/core/error.hpp>
#include <sdv/core/types.hpp>

namespace sdv::nn {

template <class S>
void polyak_update(Eigen::Ref<Vector<S>> target, const Eigen::Ref<const Vector<S>>& source, double tau) {
  if (target.size() != source.size())
    throw InvalidArgument("target and source parameter counts differ", "polyak_update",
                          to_text(source.size()), to_text(target.size()));
  if (!(tau >= 0.0 && tau <= 1.0))
    throw InvalidArgument("Polyak coefficient out of range", "polyak_update", "[0, 1]", to_text(tau));
  const S t = static_cast<S>(tau);
  target = (S(1) - t) * target + t * source;
}

}  // namespace sdv::nn
