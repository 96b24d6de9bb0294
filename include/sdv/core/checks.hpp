#pragma once
// Shape and finiteness checks with messages that name the argument, expected and found values.
#include <sdv/core/error.hpp>
#include <sdv/core/types.hpp>

#include <cmath>
#include <string>

namespace sdv {

inline std::string shape_text(Index rows, Index cols) {
  return to_text(rows) + "x" + to_text(cols);
}

template <class Derived>
void check_shape(const Eigen::DenseBase<Derived>& m, Index rows, Index cols,
                 const std::string& name, const std::string& where) {
  if (m.rows() != rows || m.cols() != cols)
    throw InvalidArgument("wrong shape of " + name, where, shape_text(rows, cols),
                          shape_text(m.rows(), m.cols()));
}

template <class Derived>
void check_rows(const Eigen::DenseBase<Derived>& m, Index rows, const std::string& name,
                const std::string& where) {
  if (m.rows() != rows)
    throw InvalidArgument("wrong number of rows of " + name, where, to_text(rows) + " rows",
                          to_text(m.rows()) + " rows");
}

/// Throws naming the first non-finite entry (row, column) of `m`.
template <class Derived>
void check_finite(const Eigen::DenseBase<Derived>& m, const std::string& name,
                  const std::string& where) {
  for (Index j = 0; j < m.cols(); ++j)
    for (Index i = 0; i < m.rows(); ++i)
      if (!std::isfinite(static_cast<double>(m(i, j))))
        throw InvalidArgument("non-finite value in " + name + " at row " + to_text(i) +
                                  ", column " + to_text(j),
                              where, "a finite number", to_text(m(i, j)));
}

}  // namespace sdv
