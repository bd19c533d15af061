#pragma once
/// @file
/// Vectors and matrices whose storage only grows, for the NMPC step's
/// workspaces: a resize within the capacity reached so far allocates
/// nothing (the "no allocation inside the step").
///
/// The NLP's size changes from step to step: one slack per active obstacle
/// row, and the rows themselves come and go. An Eigen::VectorXd frees and
/// allocates on every size change, so a step whose row count differs from
/// the last one's allocated 29–65 times in the SQP backend. These types are
/// an Eigen::Map over storage kept at the largest size seen: every Eigen
/// expression, reduction and block works on them as on a plain vector of
/// their current size, and an assignment resizes first, as a plain vector's
/// does (a Map's would not). Functions read them through
/// `const Eigen::Ref<const Eigen::VectorXd>&` (no copy) and write through
/// `CapacityVector&`.
///
/// Not a general container: a growing resize keeps no values (like
/// Eigen's resize), and a view taken before a resize may dangle after one
/// that grows. Assignments that do not resize (noalias(), swap with a plain
/// vector) demand equal sizes, as on any Map: Eigen asserts them in debug
/// builds only. The Map is re-pointed by placement new on the base
/// subobject, Eigen's documented idiom for a Map (formally the C++17
/// object-lifetime rules ask more of a base subobject with const members;
/// GCC and Clang compile it as intended, and the sanitizer build runs it).

#include <new>
#include <utility>

#include <Eigen/Core>

namespace vigil::control {

template <typename Plain>
class Capacity : public Eigen::Map<Plain, Eigen::AlignedMax> {
  // Aligned: the storage is a plain vector's, aligned as Eigen aligns them.
  using Base = Eigen::Map<Plain, Eigen::AlignedMax>;

 public:
  using Index = Eigen::Index;

  Capacity() : Base(nullptr, Plain::RowsAtCompileTime == 1 ? 1 : 0, Plain::ColsAtCompileTime == 1 ? 1 : 0) {}
  explicit Capacity(Index size) : Capacity() { resize(size); }
  Capacity(const Capacity& other) : Capacity() { *this = other; }
  Capacity(Capacity&& other) noexcept : Capacity() { swap(other); }
  template <typename Derived>
  Capacity(const Eigen::DenseBase<Derived>& other) : Capacity() {  // NOLINT: implicit, as a plain vector's
    *this = other;
  }

  Capacity& operator=(const Capacity& other) {
    if (this != &other) {
      resize(other.rows(), other.cols());
      Base::operator=(other);
    }
    return *this;
  }
  Capacity& operator=(Capacity&& other) noexcept {
    swap(other);
    return *this;
  }
  template <typename Derived>
  Capacity& operator=(const Eigen::DenseBase<Derived>& other) {
    if constexpr (Plain::IsVectorAtCompileTime) {
      resize(other.size());  // a row vector into a column one, as a plain vector takes it
    } else {
      resize(other.rows(), other.cols());
    }
    Base::operator=(other.derived());
    return *this;
  }

  /// Sets the size; allocates only beyond capacity(), and then keeps no values.
  void resize(Index rows, Index cols) {
    if (rows * cols > storage_.size()) storage_.resize(rows * cols);
    Reseat(rows, cols);
  }
  /// For a vector.
  void resize(Index size) {
    if (Plain::ColsAtCompileTime == 1) {
      resize(size, 1);
    } else {
      resize(1, size);
    }
  }
  Capacity& setZero(Index size) { resize(size); Base::setZero(); return *this; }
  Capacity& setZero(Index rows, Index cols) { resize(rows, cols); Base::setZero(); return *this; }
  Capacity& setConstant(Index size, double value) { resize(size); Base::setConstant(value); return *this; }
  using Base::setConstant;
  using Base::setZero;

  /// The entries it can hold without allocating.
  Index capacity() const { return storage_.size(); }

  void swap(Capacity& other) noexcept {
    const Index rows = this->rows(), cols = this->cols();
    storage_.swap(other.storage_);
    Reseat(other.rows(), other.cols());
    other.Reseat(rows, cols);
  }

 private:
  // A Map's data pointer and size are set only by its constructor
  // (Eigen's documented way to re-point one: placement new).
  void Reseat(Index rows, Index cols) { new (static_cast<Base*>(this)) Base(storage_.data(), rows, cols); }

  Eigen::Matrix<typename Plain::Scalar, Eigen::Dynamic, 1> storage_;
};

using CapacityVector = Capacity<Eigen::VectorXd>;
using CapacityMatrix = Capacity<Eigen::MatrixXd>;

}  // namespace vigil::control
