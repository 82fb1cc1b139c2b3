#include "apfc/control/adaptation/parameter_box.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace apfc {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// A box side: an empty matrix is the constant `fill`, else it must be rows x cols.
template <class Block>
void setSide(Block& out, const Matrix& given, double fill, const char* what) {
  if (given.size() == 0) {
    out.setConstant(fill);
    return;
  }
  if (given.rows() != out.rows() || given.cols() != out.cols()) {
    std::ostringstream msg;
    msg << what << " is " << given.rows() << "x" << given.cols() << ", expected " << out.rows()
        << "x" << out.cols() << " (one row per joint)";
    throw std::invalid_argument(msg.str());
  }
  if (given.array().isNaN().any()) throw std::invalid_argument(std::string(what) + " has a NaN");
  out = given;
}

void checkBounds(const Bounds& b, const char* what) {
  if (std::isnan(b.min) || std::isnan(b.max) || b.min > b.max) {
    std::ostringstream msg;
    msg << what << ": min (" << b.min << ") must be <= max (" << b.max << ")";
    throw std::invalid_argument(msg.str());
  }
}

}  // namespace

ParameterBox::ParameterBox(const BoxOptions& options, Adaptation adaptation, Eigen::Index nv)
    : lower_(static_cast<int>(nv)),
      upper_(static_cast<int>(nv)),
      linear_lower_(Vector::Zero(2 + 8 * nv)),
      linear_upper_(Vector::Zero(2 + 8 * nv)) {
  checkBounds(options.m_bounds, "m_bounds");
  checkBounds(options.I_bounds, "I_bounds");
  setSide(lower_.theta_FS, options.theta_FS_bounds.min, -kInf, "theta_FS_bounds (min)");
  setSide(upper_.theta_FS, options.theta_FS_bounds.max, kInf, "theta_FS_bounds (max)");
  setSide(lower_.theta_FD, options.theta_FD_bounds.min, -kInf, "theta_FD_bounds (min)");
  setSide(upper_.theta_FD, options.theta_FD_bounds.max, kInf, "theta_FD_bounds (max)");
  if ((lower_.theta_FS.array() > upper_.theta_FS.array()).any()) {
    throw std::invalid_argument("theta_FS_bounds: min must be <= max for every entry");
  }
  if ((lower_.theta_FD.array() > upper_.theta_FD.array()).any()) {
    throw std::invalid_argument("theta_FD_bounds: min must be <= max for every entry");
  }
  const bool robust = adaptation == Adaptation::kRobust;
  active_ = robust || std::isfinite(options.m_bounds.min) || std::isfinite(options.m_bounds.max) ||
            std::isfinite(options.I_bounds.min) || std::isfinite(options.I_bounds.max) ||
            lower_.theta_FS.array().isFinite().any() || upper_.theta_FS.array().isFinite().any() ||
            lower_.theta_FD.array().isFinite().any() || upper_.theta_FD.array().isFinite().any();
  lower_.m = options.m_bounds.min;
  upper_.m = options.m_bounds.max;
  lower_.I = options.I_bounds.min;
  upper_.I = options.I_bounds.max;
  if (robust) {
    // "robust" keeps its projection onto m^, I^, theta^_FD >= 0 (docs/method.md §6 remedy).
    lower_.m = std::max(lower_.m, 0.0);
    lower_.I = std::max(lower_.I, 0.0);
    lower_.theta_FD = lower_.theta_FD.cwiseMax(0.0);
    if (lower_.m > upper_.m || lower_.I > upper_.I ||
        (lower_.theta_FD.array() > upper_.theta_FD.array()).any()) {
      throw std::invalid_argument("bounds: \"robust\" needs max >= 0 for m, I and theta_FD");
    }
  }
  lower_.writeLinear(linear_lower_);
  upper_.writeLinear(linear_upper_);
}

void ParameterBox::clip(AdaptiveEstimates& x) const {
  // Component-wise projection onto the box (docs/method.md §9.3). With diagonal gains, the
  // clip of an Euler step at a face is the projection of the derivative's component that
  // points out of the box; for a truth inside the box it can only shrink |x~_j|, so V'
  // never exceeds the unprojected law's. Infinite faces leave the paper's law bit-for-bit.
  x.m = std::clamp(x.m, lower_.m, upper_.m);
  x.I = std::clamp(x.I, lower_.I, upper_.I);
  x.theta_FS = x.theta_FS.cwiseMax(lower_.theta_FS).cwiseMin(upper_.theta_FS);
  x.theta_FD = x.theta_FD.cwiseMax(lower_.theta_FD).cwiseMin(upper_.theta_FD);
}

void ParameterBox::projectInMetric(VectorRef x, const Matrix& P) const {
  // Projection in P^-1's metric (docs/method.md §9.5): onto a violated face x_j = b,
  // x -= P e_j (x_j - b) / P_jj, which does not increase the P^-1 distance to any point
  // inside that face's half-space (the truth).
  for (int sweep = 0; sweep < 2; ++sweep) {
    for (Eigen::Index j = 0; j < x.size(); ++j) {
      const double lo = linear_lower_[j], hi = linear_upper_[j];
      const double excess = x[j] > hi ? x[j] - hi : x[j] < lo ? x[j] - lo : 0.0;
      if (excess == 0.0 || !(P(j, j) > 0.0)) continue;
      x -= P.col(j) * (excess / P(j, j));
    }
  }
}

}  // namespace apfc
