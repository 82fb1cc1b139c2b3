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
// Modifications beyond the paper (docs/method.md §9), all off by default so that the
// paper's law is unchanged; each is applied inside the same step, in this order:
//   regressor "desired"   Y_m, Y_I, xi_FS on (q_d, q_d', q_d', q_d'') in the feedforward and the
//                         law (Sadegh & Horowitz 1990), plus the optional extra feedback
//                         -k_e |e|^2 S of their proof; Y_R and the feedback stay measured;
//   dead zone             S_delta = S - delta sat(S/delta) drives the law (delta per joint);
//   composite             m^' and I^' also get -gamma W^T R eps, eps = W theta^ - y the
//                         filtered torque-prediction error (Slotine & Li 1989); with
//                         composite_friction, theta^_FS is in W theta^ and gets its share;
//   leakage               sigma-modification -sigma gamma (x^ - x_0) (Ioannou & Kokotovic
//                         1984) or e-modification -sigma |S| gamma (x^ - x_0) (Narendra &
//                         Annaswamy 1987), toward a nominal x_0;
//   projection            each estimate clipped to its box [min, max] after the Euler step:
//                         with diagonal gains this is the component-wise projection of the
//                         derivative at the faces, which never increases V' (docs/method.md §9).
#pragma once

#include <memory>

#include <Eigen/Cholesky>

#include "apfc/control/adaptation/estimates.hpp"
#include "apfc/control/adaptation/options.hpp"
#include "apfc/control/controller.hpp"
#include "apfc/model/payload_dynamics.hpp"
#include "apfc/friction/piecewise_friction.hpp"

namespace apfc {

class AdaptiveController final : public Controller {
 public:
  // Throws std::invalid_argument naming a gain of the wrong size or sign, or a bad dt.
  // The estimates start at `initial` (all zero by default, as in the paper).
  AdaptiveController(std::shared_ptr<const RobotModel> robot, const AdaptiveGains& gains,
                     double dt);
  AdaptiveController(std::shared_ptr<const RobotModel> robot, const AdaptiveGains& gains,
                     double dt, const AdaptiveEstimates& initial);

  int nv() const override { return robot_->nv(); }
  int numEstimates() const override { return estimates_.size(); }
  void observeAppliedTorque(const VectorCRef& tau_applied) override;
  void writeEstimates(VectorRef out) const override { estimates_.write(out); }

  const AdaptiveEstimates& estimates() const { return estimates_; }
  const AdaptiveGains& gains() const { return gains_; }
  // The estimation-error part of the Lyapunov function (19), for estimates against
  // `truth`: m~^2/(2 gamma_m) + I~^2/(2 gamma_I) + 1/2 sum theta~^T Gamma^-1 theta~, and
  // with the least-squares gain 1/2 x~^T P^-1 x~ for x = (m, I, theta_FS) (docs/method.md
  // §9.5). Terms whose gain is 0 (frozen estimates) are left out.
  double parameterLyapunov(const AdaptiveEstimates& truth) const;
  // The composite law's last filtered regressor W = (w_m, w_I) (nv x 2) and prediction
  // error eps = W (m^, I^) - y (nv), before this step's update; zero without composite.
  const Matrix& compositeRegressor() const { return W_; }
  const Vector& predictionError() const { return eps_; }

 private:
  void computeTorque(double t, const VectorCRef& q, const VectorCRef& v, const VectorCRef& q_d,
                     const VectorCRef& v_d, const VectorCRef& a_d, VectorRef tau) override;
  void resetState() override;
  void adapt();
  void filterComposite(const VectorCRef& q, const VectorCRef& v);
  void compositeWithFriction(double m_k, double I_k);
  void adaptLeastSquares();
  void adaptDynamicFriction(Eigen::Index i, bool leak, bool sigma);
  void scatterLinear(const VectorCRef& x);
  void project();

  std::shared_ptr<const RobotModel> robot_;
  AdaptiveGains gains_;
  double dt_;
  AdaptiveEstimates initial_, estimates_;
  DynamicsWorkspace workspace_;
  PayloadRegressors regressors_;
  TrackingError error_;
  Vector adaptation_S_;  // S (paper) or S_delta (robust), per joint
  Vector friction_speed_;  // the velocity the friction regressors see, per joint
  Eigen::Matrix<double, Eigen::Dynamic, 8, Eigen::RowMajor> xi_FS_;  // row i: xi_FS,i
  PayloadRegressors desired_regressors_;  // on the desired trajectory ("desired")
  const PayloadRegressors* law_regressors_ = nullptr;  // the one Y_m, Y_I of (17)-(18)
  AdaptiveEstimates lower_, upper_, nominal_;  // projection box and leakage target
  bool has_box_ = false;  // any finite face (else the projection is skipped)
  // Composite adaptation: the filter states of H_x v, (-C_x^T v + D_x) (columns R, m, I),
  // and of tau - tau^_FS; the last torque minus its friction part.
  PayloadTerms terms_;
  DynamicsWorkspace terms_workspace_;
  Matrix filtered_momentum_, filtered_bias_, W_;
  Vector filtered_input_, last_input_, eps_;
  Matrix momentum_, bias_;  // nv x 3: columns R, m, I
  Vector weight_;
  // composite_friction: the filter state of xi_FS, and theta^_FS at the step's start.
  Eigen::Matrix<double, Eigen::Dynamic, 8, Eigen::RowMajor> filtered_xi_FS_, theta_FS_k_;
  Vector composite_offset_, composite_damping_;  // b_i and c_i of the implicit step
  Vector last_friction_torque_;  // tau^_FS of the last step (composite_input = "applied")
  Vector sliding_time_;  // per joint: time since |q'_i| last fell below composite_min_speed_i
  Vector row_weight_;    // R_i, or 0 while joint i's filtered signals hold a reversal
  // composite_gain = "least_squares", on x = (m, I, theta_FS row-major): the gain P, its start's
  // diagonal, x, x at the step's start, the tracking gradient.
  Matrix gain_;
  Vector gain_start_, linear_, linear_k_, gradient_;
  Vector linear_lower_, linear_upper_;  // the box of x, flattened as x
  // The rows' update: U = P X^T (N x nv, then V = U L^-T in place), S = L L^T, e, L^-1 e.
  Matrix rows_gain_, innovation_cov_;
  Vector innovation_, row_of_v_;
  // parameterLyapunov's workspace with the least-squares gain (1/2 x~^T P^-1 x~).
  mutable Matrix lyapunov_gain_;
  mutable Vector lyapunov_error_, lyapunov_solved_;
  mutable Eigen::LLT<Matrix> lyapunov_llt_;
  Eigen::LLT<Matrix> innovation_llt_;
  double forget_share_ = 0.0;  // 1 - exp(-lambda_0 dt)
  double filter_gain_ = 0.0, filter_rate_ = 0.0;
};

}  // namespace apfc
