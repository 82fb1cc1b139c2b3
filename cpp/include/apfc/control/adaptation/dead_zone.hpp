// The dead zone on the sliding variable (docs/method.md §9.3): the adaptation law sees
// S_delta = S - delta sat(S / delta) per joint, so that noise inside |S_i| <= delta_i does
// not drive the estimates. "robust" (docs/method.md §6) is the dead zone delta = Phi.
#pragma once

#include "apfc/control/adaptation/options.hpp"

namespace apfc {

class DeadZone {
 public:
  // Throws std::invalid_argument naming dead_zone unless it is empty or nv entries >= 0.
  DeadZone(const DeadZoneOptions& options, Adaptation adaptation, const Vector& Phi,
           Eigen::Index nv);
  // S_delta for S, joint by joint (S itself where delta_i = 0).
  void apply(const Vector& S, Vector& S_delta) const;
  const Vector& width() const { return width_; }

 private:
  Vector width_;  // delta per joint; 0: none
};

}  // namespace apfc
