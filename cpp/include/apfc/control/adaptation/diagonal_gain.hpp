// The adaptation law with the diagonal gains gamma_m, gamma_I, Gamma_FS, Gamma_FD: (18)
// integrated over dt (docs/method.md §6), with the leakage and the composite term of §9.3
// (explicit or implicit step) and, with composite_friction, theta^_FS in the composite
// regression (§9.5). The box is applied after it, by the caller.
#pragma once

#include "apfc/control/adaptation/law_step.hpp"
#include "apfc/control/adaptation/options.hpp"

namespace apfc {

class DiagonalGain {
 public:
  // The gains are those of AdaptiveGains, checked by the caller.
  DiagonalGain(const AdaptiveGains& gains, double dt);
  // One step of x: x_{k+1} from x_k.
  void step(const LawInputs& in, const LeakageTerm& leakage, AdaptiveEstimates& x);

 private:
  // composite_friction: the composite term on (m, I, theta_FS) together.
  void compositeWithFriction(const LawInputs& in, double m_k, double I_k, AdaptiveEstimates& x);

  double gamma_m_, gamma_I_;
  Matrix Gamma_FS_, Gamma_FD_;
  double dt_;
  bool composite_, composite_friction_, implicit_;
  FrictionRows theta_FS_k_;  // theta^_FS at the step's start (composite_friction)
  Vector composite_offset_, composite_damping_;  // b_i and c_i of the implicit step
};

}  // namespace apfc
