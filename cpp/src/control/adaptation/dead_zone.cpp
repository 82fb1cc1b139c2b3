#include "apfc/control/adaptation/dead_zone.hpp"

#include <algorithm>

#include "apfc/control/controller.hpp"

namespace apfc {

DeadZone::DeadZone(const DeadZoneOptions& options, Adaptation adaptation, const Vector& Phi,
                   Eigen::Index nv)
    : width_(Vector::Zero(nv)) {
  if (options.dead_zone.size() != 0) {
    checkGain(options.dead_zone, nv, "dead_zone", false);
    width_ = options.dead_zone;
  }
  if (adaptation == Adaptation::kRobust) width_ = Phi;  // Phi is checked by the law
}

void DeadZone::apply(const Vector& S, Vector& S_delta) const {
  for (Eigen::Index i = 0; i < S.size(); ++i) {
    const double delta = width_[i];
    S_delta[i] = delta > 0.0 ? S[i] - delta * std::clamp(S[i] / delta, -1.0, 1.0) : S[i];
  }
}

}  // namespace apfc
