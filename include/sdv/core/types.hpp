#pragma once
// Eigen aliases. A batch is a column-major matrix with one sample per column.
#include <Eigen/Core>
#include <cstdint>

namespace sdv {

using Index = Eigen::Index;
template <class S> using Matrix = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
template <class S> using Vector = Eigen::Matrix<S, Eigen::Dynamic, 1>;
template <class S> using RowVector = Eigen::Matrix<S, 1, Eigen::Dynamic>;
template <class S> using MatrixRef = Eigen::Ref<Matrix<S>>;
template <class S> using ConstMatrixRef = Eigen::Ref<const Matrix<S>>;
template <class S> using VectorRef = Eigen::Ref<Vector<S>>;
template <class S> using ConstVectorRef = Eigen::Ref<const Vector<S>>;

}  // namespace sdv
