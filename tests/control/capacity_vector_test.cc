#include "control/capacity_vector.h"

#include <gtest/gtest.h>

namespace vigil::control {
namespace {

// Within the capacity reached, a resize keeps the storage (the controller
// step's "no allocation": tests/control/allocation_test.cc counts it);
// beyond it the storage grows. Fails if resize reallocated on every size
// change (an Eigen::VectorXd's behaviour).
TEST(CapacityVectorTest, AResizeWithinCapacityKeepsTheStorage) {
  CapacityVector v(8);
  const double* storage = v.data();
  EXPECT_EQ(v.size(), 8);
  EXPECT_EQ(v.capacity(), 8);
  v.resize(3);
  EXPECT_EQ(v.size(), 3);
  EXPECT_EQ(v.data(), storage);
  v.setZero(8);
  EXPECT_EQ(v.data(), storage);
  EXPECT_EQ(v.sum(), 0.0);
  v.resize(0);
  EXPECT_EQ(v.size(), 0);
  v.resize(20);
  EXPECT_EQ(v.capacity(), 20);
  EXPECT_EQ(v.size(), 20);
}

// An assignment resizes first, as a plain vector's does (a Map's would
// not), and every expression sees the current size only.
TEST(CapacityVectorTest, AssignmentsBehaveAsAPlainVectorsDo) {
  const Eigen::VectorXd a = Eigen::VectorXd::LinSpaced(6, 1.0, 6.0);
  CapacityVector v = a;
  EXPECT_EQ(v.size(), 6);
  EXPECT_EQ(Eigen::VectorXd(v), a);
  v = a.head(3);
  EXPECT_EQ(v.size(), 3);
  EXPECT_EQ(v.sum(), 6.0);  // not the stale entries beyond the size
  EXPECT_EQ(v.maxCoeff(), 3.0);
  v = 2.0 * v + Eigen::VectorXd::Ones(3);
  EXPECT_EQ(Eigen::Vector3d(v), Eigen::Vector3d(3.0, 5.0, 7.0));
  // A row vector into a column one: every entry (as a VectorXd takes it).
  // Fails if assignment resized to the row's rows × cols: a Map of one
  // column keeps one entry.
  const Eigen::RowVectorXd row = a.transpose();
  v = row;
  EXPECT_EQ(v.size(), 6);
  EXPECT_EQ(Eigen::VectorXd(v), a);
}

// Copies are deep; a move or a swap trades the storage.
TEST(CapacityVectorTest, CopiesAreDeepAndMovesTradeTheStorage) {
  CapacityVector a = Eigen::VectorXd::Constant(4, 1.0);
  CapacityVector b = a;
  b[0] = 5.0;
  EXPECT_EQ(a[0], 1.0);
  EXPECT_NE(a.data(), b.data());
  const double* a_storage = a.data();
  CapacityVector c = std::move(a);
  EXPECT_EQ(c.data(), a_storage);
  EXPECT_EQ(c.size(), 4);
  b.resize(2);
  c.swap(b);
  EXPECT_EQ(b.data(), a_storage);
  EXPECT_EQ(b.size(), 4);
  EXPECT_EQ(c.size(), 2);
  EXPECT_EQ(c[0], 5.0);
  c = c;  // NOLINT: self-assignment keeps it
  EXPECT_EQ(c.size(), 2);
  EXPECT_EQ(c[0], 5.0);
}

TEST(CapacityVectorTest, AMatrixKeepsItsStorageAndIsColumnMajor) {
  CapacityMatrix m;
  m.resize(3, 4);
  const double* storage = m.data();
  m.setZero();
  m(2, 3) = 1.0;
  EXPECT_EQ(m.data()[3 * 3 + 2], 1.0);
  m.resize(2, 5);
  EXPECT_EQ(m.data(), storage);
  EXPECT_EQ(m.rows(), 2);
  EXPECT_EQ(m.cols(), 5);
  m = Eigen::MatrixXd::Identity(2, 2);
  EXPECT_EQ(m.data(), storage);
  EXPECT_EQ(Eigen::MatrixXd(m), Eigen::MatrixXd::Identity(2, 2));
}

}  // namespace
}  // namespace vigil::control
