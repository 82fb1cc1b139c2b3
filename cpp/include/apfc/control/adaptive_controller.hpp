// The paper's adaptive payload and friction compensation: the control law (17) and the
// adaptation laws (18), as corrected in docs/method.md §5 and §6.
//
//   tau = Y_R + m^ Y_m + I^ Y_I + tau^_FS - K_S S - (tau^_FD + D_FM) o sat(S / Phi)
//   m^' = -gamma_m S^T Y_m            I^' = -gamma_I S^T Y_I
//   theta^_FS,i' = -Gamma_FS,i xi_FS,i S_i    theta^_FD,i' = +Gamma_FD,i xi_FD,i |S_i|
//
// Discretization: the estimates are integrated at the control period dt, semi-implicitly.
// Step k first sets x^_{k+1} = x^_k + dt * x^'(S_k, Y_k, xi_k) (and projects, for
// "robust"), then computes tau_k with x^_{k+1}. Computing tau_k with x^_k instead (plain
// forward Euler) makes the coupled (S, x^) oscillation grow at every step; on the SCARA it
// diverged within 0.3 s of a fast motion, where this symplectic ordering stays stable and
// keeps V non-increasing to O(dt^2) (tests/test_closed_loop.py). Gains are diagonal:
// Gamma_FS,i is the diagonal matrix of row i of Gamma_FS (8 entries), likewise Gamma_FD.
//
// The modifications beyond the paper (docs/method.md §9) are parts, each a class of
// control/adaptation/ with its options' struct in AdaptiveGains (options.hpp), all off by
// default so that the paper's law is unchanged. A step applies them in this order:
//   regressor "desired"   Y_m, Y_I, xi_FS on (q_d, q_d', q_d', q_d'') in the feedforward and
//                         the law (Sadegh & Horowitz 1990), plus the optional extra feedback
//                         -k_e |e|^2 S of their proof; Y_R and the feedback stay measured;
//   DeadZone              S_delta = S - delta sat(S/delta) drives the law (delta per joint);
//   CompositeFilter       W and the filtered torque-prediction error eps (Slotine & Li 1989);
//   DiagonalGain or       the law's step with the diagonal gains (the composite term
//   LeastSquaresGain or   -gamma W^T R eps and the LeakageTerm within), or with P(t),
//   InformationGain       or with P(t) kept as Omega = P^-1;
//   ParameterBox          each estimate clipped to its box [min, max] after the step.
#pragma once

#include <memory>

#include "apfc/control/adaptation/composite_filter.hpp"
#include "apfc/control/adaptation/dead_zone.hpp"
#include "apfc/control/adaptation/diagonal_gain.hpp"
#include "apfc/control/adaptation/estimates.hpp"
#include "apfc/control/adaptation/information_gain.hpp"
#include "apfc/control/adaptation/leakage.hpp"
#include "apfc/control/adaptation/least_squares_gain.hpp"
#include "apfc/control/adaptation/options.hpp"
#include "apfc/control/adaptation/parameter_box.hpp"
#include "apfc/control/controller.hpp"
#include "apfc/model/payload_dynamics.hpp"

namespace apfc {

class AdaptiveController final : public Controller {
 public:
  // Throws std::invalid_argument naming a gain of the wrong size or sign, or a bad dt.
  // The estimates start at `initial` (all zero by default, as in the paper).
  AdaptiveController(std::shared_ptr<const RobotModel> robot, const AdaptiveGains& gains,
                     double dt);
  AdaptiveController(std::shared_ptr<const RobotModel> robot, const AdaptiveGains& gains, double dt,
                     const AdaptiveEstimates& initial);

  int nv() const override { return robot_->nv(); }
  int numEstimates() const override { return estimates_.size(); }
  void observeAppliedTorque(const VectorCRef& tau_applied) override;
  // With composite_payload_restart, the information form's restart ((9.5d)); else nothing.
  void payloadChanged() override;
  void writeEstimates(VectorRef out) const override { estimates_.write(out); }
  bool diagnose(const AdaptiveEstimates& truth, Diagnostics& out) const override;

  const AdaptiveEstimates& estimates() const { return estimates_; }
  const AdaptiveGains& gains() const { return gains_; }
  // The estimation-error part of the Lyapunov function (19), for estimates against
  // `truth`: m~^2/(2 gamma_m) + I~^2/(2 gamma_I) + 1/2 sum theta~^T Gamma^-1 theta~, and
  // with the least-squares gain 1/2 x~^T P^-1 x~ for x = (m, I, theta_FS) (docs/method.md
  // §9.5). Terms whose gain is 0 (frozen estimates) are left out.
  double parameterLyapunov(const AdaptiveEstimates& truth) const;
  // The composite law's last filtered regressor W = (w_m, w_I) (nv x 2) and prediction
  // error eps = W (m^, I^) - y (nv), before this step's update; zero without composite.
  const Matrix& compositeRegressor() const { return composite_.W(); }
  const Vector& predictionError() const { return composite_.eps(); }

 private:
  void computeTorque(double t, const VectorCRef& q, const VectorCRef& v, const VectorCRef& q_d,
                     const VectorCRef& v_d, const VectorCRef& a_d, VectorRef tau) override;
  void resetState() override;

  std::shared_ptr<const RobotModel> robot_;
  AdaptiveGains gains_;  // checked (checkedGains) before the parts below are made
  double dt_;
  AdaptiveEstimates initial_, estimates_;
  DynamicsWorkspace workspace_;
  PayloadRegressors regressors_;
  PayloadRegressors desired_regressors_;  // on the desired trajectory ("desired")
  TrackingError error_;
  Vector adaptation_S_;    // S after the dead zone, per joint
  Vector friction_speed_;  // the velocity the friction regressors see, per joint
  FrictionRows xi_FS_;     // row i: xi_FS,i
  // The parts (docs/method.md §9).
  DeadZone dead_zone_;
  ParameterBox box_;
  LeakageTerm leakage_;
  CompositeFilter composite_;
  DiagonalGain diagonal_gain_;
  LeastSquaresGain least_squares_gain_;
  InformationGain information_gain_;
};

}  // namespace apfc
