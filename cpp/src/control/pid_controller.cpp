#include "apfc/control/pid_controller.hpp"

#include "apfc/checks.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>

namespace apfc {

PidController::PidController(const PidGains& gains, double dt)
    : Controller(static_cast<int>(gains.Kp.size())), gains_(gains), dt_(dt) {
  const Eigen::Index n = gains.Kp.size();
  check::jointCount(n, "PID Kp (one gain per joint)");
  checkGain(gains.Kp, n, "PID Kp", true);
  checkGain(gains.Kd, n, "PID Kd", true);
  checkGain(gains.Ki, n, "PID Ki", false);
  // +inf is allowed: no anti-windup clamp.
  Vector finite_limit = gains.integral_limit;
  if (finite_limit.size() == n) {
    finite_limit =
        (finite_limit.array() == std::numeric_limits<double>::infinity()).select(0.0, finite_limit);
  }
  checkGain(finite_limit, n, "PID integral_limit", false);
  check::step(dt, "control period dt");
  integral_bound_.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    integral_bound_[i] = gains.Ki[i] > 0.0 ? gains.integral_limit[i] / gains.Ki[i]
                                           : std::numeric_limits<double>::infinity();
  }
  integral_ = Vector::Zero(n);
}

void PidController::computeTorque(double /*t*/, const VectorCRef& q, const VectorCRef& v,
                                  const VectorCRef& q_d, const VectorCRef& v_d,
                                  const VectorCRef& /*a_d*/, VectorRef tau) {
  for (Eigen::Index i = 0; i < integral_.size(); ++i) {
    const double e = q[i] - q_d[i];
    const double e_dot = v[i] - v_d[i];
    S_[i] = e_dot;  // a PID has no Lambda; S is reported as the velocity error
    tau[i] = -(gains_.Kp[i] * e + gains_.Kd[i] * e_dot + gains_.Ki[i] * integral_[i]);
    integral_[i] = std::clamp(integral_[i] + dt_ * e, -integral_bound_[i], integral_bound_[i]);
  }
}

}  // namespace apfc
