#pragma once
// Finite-difference gradient checking in double precision.
#include <sdv/core/types.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

namespace sdv::gradcheck {

/// Compares `analytic` with central differences of `loss` around `x` (which is restored).
/// Returns the largest relative error max|a - n| / max(1, |a|, |n|).
inline double max_gradient_error(Vector<double>& x, const Vector<double>& analytic,
                                 const std::function<double()>& loss, double h = 1e-6) {
  double worst = 0;
  for (Index i = 0; i < x.size(); ++i) {
    const double keep = x(i);
    x(i) = keep + h;
    const double lp = loss();
    x(i) = keep - h;
    const double lm = loss();
    x(i) = keep;
    const double numeric = (lp - lm) / (2 * h);
    const double err = std::abs(numeric - analytic(i)) /
                       std::max({1.0, std::abs(numeric), std::abs(analytic(i))});
    worst = std::max(worst, err);
  }
  return worst;
}

}  // namespace sdv::gradcheck
