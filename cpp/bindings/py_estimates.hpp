// The adapted parameters as Python sees them: (m, I, theta_FS (nv x 8), theta_FD (nv x 2)).
// Shared by the controller and closed-loop bindings.
#pragma once

#include "apfc/checks.hpp"
#include "apfc/control/adaptive_controller.hpp"

namespace apfc {

using ThetaFS = Eigen::Matrix<double, Eigen::Dynamic, 8, Eigen::RowMajor>;
using ThetaFD = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;

// Throws apfc::InvalidArgument naming `what` unless both have nv rows (fewer or more rows
// read or wrote past the controller's buffers) and every entry is finite.
inline AdaptiveEstimates makeEstimates(int nv, double m, double I, const ThetaFS& theta_FS,
                                       const ThetaFD& theta_FD, const char* what) {
  check::estimateRows(theta_FS.rows(), theta_FD.rows(), nv, what);
  check::finite(m, "m");
  check::finite(I, "I");
  if (!theta_FS.allFinite() || !theta_FD.allFinite()) {
    check::fail(std::string(what) + ": theta_FS and theta_FD must be finite");
  }
  AdaptiveEstimates e(nv);
  e.m = m;
  e.I = I;
  e.theta_FS = theta_FS;
  e.theta_FD = theta_FD;
  return e;
}

// The parts' test bindings (bind_adaptation.cpp): as many joints as theta_FS has rows (each
// part then checks them against its own).
inline AdaptiveEstimates makeEstimates(double m, double I, const ThetaFS& theta_FS,
                                       const ThetaFD& theta_FD) {
  return makeEstimates(static_cast<int>(theta_FS.rows()), m, I, theta_FS, theta_FD, "estimates");
}

}  // namespace apfc
