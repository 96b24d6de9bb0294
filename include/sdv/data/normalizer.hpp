#pragma once
// State standardisation and reward scaling, fitted once on the dataset D and stored with the
// models, since a model trained on normalised states is meaningless without them.
//
// Normalizer: x -> (x - mean) / (std + 1e-3) per dimension, the SDV authors' convention; the
// 1e-3 keeps constant dimensions (e.g. a sensor that never moves) from dividing by zero.
// RewardScale: r -> scale * r + shift; IQL's rule for MuJoCo makes the spread of episode returns
// 1000, so that one value-learning temperature fits datasets of very different reward sizes.
#include <sdv/core/binary_io.hpp>
#include <sdv/core/checks.hpp>
#include <sdv/core/error.hpp>
#include <sdv/core/types.hpp>
#include <sdv/data/dataset.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <type_traits>

namespace sdv::data {

inline constexpr double kNormalizerStdEps = 1e-3;

template <class S>
class Normalizer {
 public:
  using Scalar = S;

  Normalizer() = default;
  /// The identity on `dim` dimensions.
  explicit Normalizer(Index dim) : mean_(Vector<S>::Zero(dim)), std_(Vector<S>::Ones(dim)) {
    require(dim >= 1, "normaliser dimension must be positive", "Normalizer", ">= 1", to_text(dim));
    inv_std_ = std_.cwiseInverse();
  }

  /// Fits mean and std (population, as numpy's default) of each row of `x` (dim x N), in double.
  template <class Derived>
  static Normalizer fit(const Eigen::MatrixBase<Derived>& x) {
    if (x.rows() < 1 || x.cols() < 1)
      throw InvalidArgument("cannot fit a normaliser on no data", "Normalizer::fit",
                            ">= 1 row and column", shape_text(x.rows(), x.cols()));
    check_finite(x, "normaliser data", "Normalizer::fit");
    const Eigen::MatrixXd xd = x.template cast<double>();
    const Eigen::VectorXd mean = xd.rowwise().mean();
    // Two passes: subtracting the mean first avoids the cancellation of E[x^2] - E[x]^2.
    const Eigen::VectorXd var =
        (xd.colwise() - mean).array().square().rowwise().sum().matrix() / static_cast<double>(xd.cols());
    Normalizer n;
    n.mean_ = mean.cast<S>();
    n.std_ = (var.array().sqrt() + kNormalizerStdEps).matrix().template cast<S>();
    n.inv_std_ = n.std_.cwiseInverse();
    return n;
  }

  /// Fits on the dataset's observations; next states are normalised with the same statistics.
  static Normalizer fit(const Dataset& d) { return fit(d.observations); }

  Index dim() const { return mean_.size(); }
  const Vector<S>& mean() const { return mean_; }
  /// Already includes the + 1e-3.
  const Vector<S>& stddev() const { return std_; }

  /// x (dim x B) <- (x - mean) / std, column by column, in place; allocates nothing.
  template <class Derived>
  void normalize(Eigen::MatrixBase<Derived>& x) const {
    static_assert(std::is_same_v<typename Derived::Scalar, S>, "normaliser and data scalar types differ");
    if (x.rows() != dim()) wrong_rows(x.rows(), "Normalizer::normalize");
    x.derived().array().colwise() -= mean_.array();
    x.derived().array().colwise() *= inv_std_.array();
  }
  /// For blocks and maps, which are temporaries: `n.normalize(batch.leftCols(k))`.
  template <class Derived>
  void normalize(Eigen::MatrixBase<Derived>&& x) const {
    normalize(static_cast<Eigen::MatrixBase<Derived>&>(x));
  }

  /// x (dim x B) <- x * std + mean, the inverse of normalize.
  template <class Derived>
  void denormalize(Eigen::MatrixBase<Derived>& x) const {
    static_assert(std::is_same_v<typename Derived::Scalar, S>, "normaliser and data scalar types differ");
    if (x.rows() != dim()) wrong_rows(x.rows(), "Normalizer::denormalize");
    x.derived().array().colwise() *= std_.array();
    x.derived().array().colwise() += mean_.array();
  }
  template <class Derived>
  void denormalize(Eigen::MatrixBase<Derived>&& x) const {
    denormalize(static_cast<Eigen::MatrixBase<Derived>&>(x));
  }

  void write(BinaryWriter& w) const {
    w.put<std::uint32_t>(sizeof(S));
    w.put_matrix(mean_);
    w.put_matrix(std_);
  }

  /// Reads a normaliser written by write. If this one already has a dimension, the file's must
  /// equal it (a normaliser for another environment is a silent disaster otherwise).
  void read(BinaryReader& r) {
    const auto scalar = r.get<std::uint32_t>("normalizer.scalar_size");
    if (scalar != sizeof(S))
      throw IoError("normaliser scalar type in file differs", r.name(),
                    to_text(sizeof(S)) + "-byte floats", to_text(scalar) + "-byte floats");
    const Index expect = dim() > 0 ? dim() : -1;
    Vector<S> mean = r.template get_matrix<S>("normalizer.mean", expect, 1);
    Vector<S> sd = r.template get_matrix<S>("normalizer.std", mean.size(), 1);
    if (mean.size() < 1) throw IoError("normaliser in file has no dimensions", r.name(), ">= 1", "0");
    for (Index i = 0; i < sd.size(); ++i)
      if (!std::isfinite(static_cast<double>(mean(i))) || !std::isfinite(static_cast<double>(sd(i))) ||
          !(sd(i) > S(0)))
        throw IoError("invalid normaliser statistics in file at dimension " + to_text(i), r.name(),
                      "finite mean and std > 0", "mean " + to_text(mean(i)) + ", std " + to_text(sd(i)));
    mean_ = std::move(mean);
    std_ = std::move(sd);
    inv_std_ = std_.cwiseInverse();
  }

  friend bool operator==(const Normalizer& a, const Normalizer& b) {
    return a.mean_ == b.mean_ && a.std_ == b.std_;
  }

 private:
  // Out of line so that the per-batch path builds no strings (and allocates nothing) unless it throws.
  [[noreturn]] void wrong_rows(Index rows, const char* where) const {
    throw InvalidArgument("wrong number of rows of data to (de)normalise", where,
                          to_text(dim()) + " rows", to_text(rows) + " rows");
  }
  Vector<S> mean_, std_;
  Vector<S> inv_std_;  // multiplying is cheaper than dividing in the per-batch path
};

struct RewardScale {
  double scale = 1.0, shift = 0.0;

  double apply(double r) const { return scale * r + shift; }
  double invert(double r) const { return (r - shift) / scale; }

  /// In place on any vector or matrix of rewards; allocates nothing.
  template <class Derived>
  void apply(Eigen::MatrixBase<Derived>& r) const {
    using T = typename Derived::Scalar;
    r.derived().array() = r.derived().array() * static_cast<T>(scale) + static_cast<T>(shift);
  }
  template <class Derived>
  void invert(Eigen::MatrixBase<Derived>& r) const {
    using T = typename Derived::Scalar;
    r.derived().array() = (r.derived().array() - static_cast<T>(shift)) / static_cast<T>(scale);
  }
  void apply(Dataset& d) const { apply(d.rewards); }
  void invert(Dataset& d) const { invert(d.rewards); }

  void write(BinaryWriter& w) const {
    w.put<double>(scale);
    w.put<double>(shift);
  }
  void read(BinaryReader& r) {
    const double sc = r.get<double>("reward_scale.scale");
    const double sh = r.get<double>("reward_scale.shift");
    if (!std::isfinite(sc) || sc == 0.0 || !std::isfinite(sh))
      throw IoError("invalid reward scale in file", r.name(), "finite scale != 0 and finite shift",
                    "scale " + to_text(sc) + ", shift " + to_text(sh));
    scale = sc;
    shift = sh;
  }
  friend bool operator==(const RewardScale&, const RewardScale&) = default;
};

/// IQL's MuJoCo reward scaling: scale = 1000 / (max - min episode return), shift 0, with episodes
/// split as `episodes` does. Throws if every episode has the same return (e.g. only one episode).
inline RewardScale fit_iql_reward_scale(const Dataset& d) {
  const char* where = "fit_iql_reward_scale";
  if (d.size() == 0) throw InvalidArgument("empty dataset", where, ">= 1 transition", "0 transitions");
  detail::check_finite_columns(d.rewards.transpose(), "rewards", where);
  const std::vector<double> returns = episode_returns(d);
  const auto [lo, hi] = std::minmax_element(returns.begin(), returns.end());
  const double range = *hi - *lo;
  if (!(range > 0.0) || !std::isfinite(1000.0 / range))
    throw InvalidArgument("cannot scale rewards: all episode returns are equal", where,
                          "episodes with different returns",
                          to_text(returns.size()) + " episode(s), all with return " + to_text(*lo));
  return RewardScale{1000.0 / range, 0.0};
}

}  // namespace sdv::data
