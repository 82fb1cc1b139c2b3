// The adapted parameters of docs/method.md §5-§6: x = (m, I, theta_FS, theta_FD).
#pragma once

#include "apfc/types.hpp"

namespace apfc {

// One row per joint, in the order of (12) for theta_FS and (a_D, b_D) for theta_FD.
using FrictionRows = Eigen::Matrix<double, Eigen::Dynamic, 8, Eigen::RowMajor>;
using DynamicFrictionRows = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;

struct AdaptiveEstimates {
  explicit AdaptiveEstimates(int nv);
  double m = 0.0;
  double I = 0.0;
  FrictionRows theta_FS;
  DynamicFrictionRows theta_FD;
  static constexpr int kPerJoint = 10;
  int size() const { return 2 + kPerJoint * static_cast<int>(theta_FS.rows()); }
  // Flattened as (m, I, theta_FS row-major, theta_FD row-major).
  void write(VectorRef out) const;
  // The least-squares gain's x = (m, I, theta_FS row-major) (docs/method.md §9.5): to and
  // from a vector of 2 + 8 nv entries.
  void writeLinear(VectorRef x) const;
  void readLinear(const VectorCRef& x);
};

}  // namespace apfc
