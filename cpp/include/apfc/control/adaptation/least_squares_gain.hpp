// The least-squares gain of Slotine & Li (1989) on x = (m, I, theta_FS) (docs/method.md
// §9.5), in place of the diagonal gains: x^' = -P (Y^T S_delta + X^T R eps),
// P' = lambda_0 (P_0 - P) - P X^T R X P, P_0 = diag(gamma_m, gamma_I, Gamma_FS). theta^_FD
// keeps its diagonal law. Needs composite adaptation with the friction (composite_friction).
#pragma once

#include <Eigen/Cholesky>

#include "apfc/control/adaptation/law_step.hpp"
#include "apfc/control/adaptation/options.hpp"
#include "apfc/control/adaptation/parameter_box.hpp"

namespace apfc {

class LeastSquaresGain {
 public:
  // Throws std::invalid_argument naming composite_forgetting if it is negative. The other
  // gains are those of AdaptiveGains, checked by the caller. Sized (about 3 N^2 doubles,
  // N = 2 + 8 nv) only when `active`.
  LeastSquaresGain(const AdaptiveGains& gains, double dt, bool active);
  bool active() const { return active_; }
  // One step of x (then the caller clips onto the box).
  void step(const LawInputs& in, const LeakageTerm& leakage, const ParameterBox& box,
            AdaptiveEstimates& x);
  // 1/2 x~^T P^-1 x~ for x = (m, I, theta_FS), over the adapted entries (P_0 > 0).
  double lyapunov(const AdaptiveEstimates& truth, const AdaptiveEstimates& x) const;
  void reset() { gain_ = gain_start_.asDiagonal(); }
  const Matrix& P() const { return gain_; }

 private:
  bool active_;
  double gamma_m_, gamma_I_;
  Matrix Gamma_FS_, Gamma_FD_;
  double dt_;
  double forget_share_ = 0.0;  // 1 - exp(-lambda_0 dt)
  // P, its start's diagonal, x, x at the step's start, the tracking gradient.
  Matrix gain_;
  Vector gain_start_, linear_, linear_k_, gradient_;
  Vector tracking_step_;     // P g
  Eigen::VectorXi nonzero_;  // the indices of g's non-zero entries
  // The rows' update: U = P X^T (N x nv, then V = U L^-T in place), S = L L^T, e, L^-1 e.
  Matrix rows_gain_, innovation_cov_;
  Vector innovation_;
  Eigen::LLT<Matrix> innovation_llt_;
  // lyapunov()'s workspace (1/2 x~^T P^-1 x~).
  mutable Matrix lyapunov_gain_;
  mutable Vector lyapunov_error_, lyapunov_solved_;
  mutable Eigen::LLT<Matrix> lyapunov_llt_;
};

}  // namespace apfc
