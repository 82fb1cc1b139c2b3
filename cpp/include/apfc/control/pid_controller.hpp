// Independent-joint PID with anti-windup, the paper's model-free baseline (docs/method.md §7).
#pragma once

#include "apfc/control/controller.hpp"

namespace apfc {

struct PidGains {
  Vector Kp, Ki, Kd;
  // Anti-windup: the integral state is clamped so that |Ki_i * integral_i| <= integral_limit_i.
  Vector integral_limit;
};

class PidController final : public Controller {
 public:
  // Throws std::invalid_argument naming a gain of the wrong size, negative or non-finite
  // (Kp and Kd must be positive), or a non-positive control period dt.
  PidController(const PidGains& gains, double dt);

  int nv() const override { return static_cast<int>(gains_.Kp.size()); }
  const Vector& integral() const { return integral_; }

 private:
  // tau_k = -(Kp e_k + Kd e'_k + Ki integral_k), then integral_{k+1} = clamp(integral_k + dt e_k).
  void computeTorque(double t, const VectorCRef& q, const VectorCRef& v, const VectorCRef& q_d,
                     const VectorCRef& v_d, const VectorCRef& a_d, VectorRef tau) override;
  void resetState() override { integral_.setZero(); }

  PidGains gains_;
  double dt_;
  Vector integral_bound_;  // integral_limit / Ki (infinite where Ki = 0)
  Vector integral_;
};

}  // namespace apfc
