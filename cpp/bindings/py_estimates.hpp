// The adapted parameters as Python sees them: (m, I, theta_FS (nv x 8), theta_FD (nv x 2)).
// Shared by the controller and closed-loop bindings.
#pragma once

#include <stdexcept>

#include "apfc/control/adaptive_controller.hpp"

namespace apfc {

using ThetaFS = Eigen::Matrix<double, Eigen::Dynamic, 8, Eigen::RowMajor>;
using ThetaFD = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;

inline AdaptiveEstimates makeEstimates(double m, double I, const ThetaFS& theta_FS,
                                const ThetaFD& theta_FD) {
  if (theta_FS.rows() != theta_FD.rows()) {
    throw std::invalid_argument("theta_FS and theta_FD must have one row per joint");
  }
  AdaptiveEstimates e(static_cast<int>(theta_FS.rows()));
  e.m = m;
  e.I = I;
  e.theta_FS = theta_FS;
  e.theta_FD = theta_FD;
  return e;
}

}  // namespace apfc
