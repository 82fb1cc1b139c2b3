#include "apfc/control/adaptation/estimates.hpp"

namespace apfc {

AdaptiveEstimates::AdaptiveEstimates(int nv)
    : theta_FS(FrictionRows::Zero(nv, 8)), theta_FD(DynamicFrictionRows::Zero(nv, 2)) {}

void AdaptiveEstimates::write(VectorRef out) const {
  const Eigen::Index n = theta_FS.rows();
  out[0] = m;
  out[1] = I;
  out.segment(2, 8 * n) = Eigen::Map<const Vector>(theta_FS.data(), 8 * n);
  out.segment(2 + 8 * n, 2 * n) = Eigen::Map<const Vector>(theta_FD.data(), 2 * n);
}

void AdaptiveEstimates::writeLinear(VectorRef x) const {
  const Eigen::Index n = theta_FS.rows();
  x[0] = m;
  x[1] = I;
  x.segment(2, 8 * n) = Eigen::Map<const Vector>(theta_FS.data(), 8 * n);
}

void AdaptiveEstimates::readLinear(const VectorCRef& x) {
  const Eigen::Index n = theta_FS.rows();
  m = x[0];
  I = x[1];
  Eigen::Map<Vector>(theta_FS.data(), 8 * n) = x.segment(2, 8 * n);
}

}  // namespace apfc
