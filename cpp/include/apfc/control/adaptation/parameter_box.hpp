// The parameter box and the projection onto it (docs/method.md §9.3, §9.5): each estimate
// in [min, max]. With diagonal gains the clip after the Euler step is the component-wise
// projection of the derivative at the faces, which never increases V'; with the
// least-squares gain P the step onto a crossed face goes in P^-1's metric first.
#pragma once

#include "apfc/control/adaptation/estimates.hpp"
#include "apfc/control/adaptation/options.hpp"

namespace apfc {

class ParameterBox {
 public:
  // Throws std::invalid_argument naming the bounds of the wrong size, with a NaN or with
  // min > max. "robust" adds m^, I^, theta^_FD >= 0 (docs/method.md §6).
  ParameterBox(const BoxOptions& options, Adaptation adaptation, Eigen::Index nv);
  // Any finite face (else the projection is skipped, and the law is bit for bit unprojected).
  bool active() const { return active_; }
  // Clips x onto the box.
  void clip(AdaptiveEstimates& x) const;
  // x = (m, I, theta_FS) with the gain P (docs/method.md §9.5): onto a crossed face
  // x_j = b, x -= P e_j (x_j - b) / P_jj; two sweeps over the faces (then clip the rest).
  void projectInMetric(VectorRef x, const Matrix& P) const;
  const AdaptiveEstimates& lower() const { return lower_; }
  const AdaptiveEstimates& upper() const { return upper_; }
  // The box of x = (m, I, theta_FS), flattened as x (for a projection in another metric).
  const Vector& linearLower() const { return linear_lower_; }
  const Vector& linearUpper() const { return linear_upper_; }

 private:
  AdaptiveEstimates lower_, upper_;
  Vector linear_lower_, linear_upper_;  // the box of (m, I, theta_FS), flattened
  bool active_ = false;
};

}  // namespace apfc
