#include "apfc/control/adaptation/least_squares_gain.hpp"

#include <cmath>

#include "apfc/control/controller.hpp"

namespace apfc {

LeastSquaresGain::LeastSquaresGain(const AdaptiveGains& gains, double dt, bool active)
    : active_(active),
      gamma_m_(gains.gamma_m),
      gamma_I_(gains.gamma_I),
      Gamma_FS_(gains.Gamma_FS),
      Gamma_FD_(gains.Gamma_FD),
      dt_(dt) {
  checkGain(gains.gain.composite_forgetting, "composite_forgetting", false);
  forget_share_ = -std::expm1(-gains.gain.composite_forgetting * dt);
  const Eigen::Index n = active ? gains.Gamma_FS.rows() : 0;
  const Eigen::Index N = active ? 2 + 8 * n : 0;
  gain_start_ = Vector::Zero(N);
  linear_ = linear_k_ = gradient_ = tracking_step_ = Vector::Zero(N);
  nonzero_ = Eigen::VectorXi::Zero(N);
  rows_gain_ = Matrix::Zero(N, n);
  innovation_cov_ = Matrix::Identity(n, n);
  innovation_ = Vector::Zero(n);
  innovation_llt_ = Eigen::LLT<Matrix>(n);
  lyapunov_gain_ = Matrix::Zero(N, N);
  lyapunov_error_ = lyapunov_solved_ = Vector::Zero(N);
  lyapunov_llt_ = Eigen::LLT<Matrix>(N);
  if (active) {
    gain_start_[0] = gains.gamma_m;
    gain_start_[1] = gains.gamma_I;
    for (Eigen::Index i = 0; i < n; ++i) gain_start_.segment<8>(2 + 8 * i) = gains.Gamma_FS.row(i);
  }
  gain_ = gain_start_.asDiagonal();
}

void LeastSquaresGain::step(const LawInputs& in, const LeakageTerm& leakage,
                            const ParameterBox& box, AdaptiveEstimates& x) {
  // Slotine & Li (1989) with the least-squares gain P on x = (m, I, theta_FS), docs/method.md
  // §9.5; theta_FD keeps its diagonal law. Over one step: the tracking term x -= dt P g, the
  // leakage (diagonal gains, as without P), then the prediction error of all joints' rows
  // as one recursive-least-squares update with weights r_i dt, which is the backward-Euler
  // step of -P X^T R eps (it never overshoots), then the forgetting and the projection.
  const Eigen::Index n = in.S_delta.size();
  const Vector& S_delta = in.S_delta;
  const Matrix& W = in.W;
  // The instrument's rows in U = P Z^T and S = diag + Z P Z^T ((9.5e)); e stays W's.
  const Matrix& Z = in.Z;
  const Vector& r = in.row_weight;
  const bool leak = leakage.active();
  x.writeLinear(linear_);
  linear_k_ = linear_;
  gradient_[0] = S_delta.dot(in.Y_m);
  gradient_[1] = S_delta.dot(in.Y_I);
  for (Eigen::Index i = 0; i < n; ++i) {
    gradient_.segment<8>(2 + 8 * i) = S_delta[i] * in.xi_FS.row(i).transpose();
  }
  // x -= dt P g. g touches m, I and the active line of each joint's xi_FS (two of its eight
  // entries, (12)-(13)): P g over g's non-zero entries, in increasing order, adds the same
  // products in the same order as the dense product, so x is the same bit for bit.
  Eigen::Index nonzero = 0;
  for (Eigen::Index j = 0; j < gradient_.size(); ++j) {
    if (gradient_[j] != 0.0) nonzero_[nonzero++] = static_cast<int>(j);
  }
  tracking_step_.setZero();
  for (Eigen::Index t = 0; t < nonzero; ++t) {
    tracking_step_ += gain_.col(nonzero_[t]) * gradient_[nonzero_[t]];
  }
  linear_ -= dt_ * tracking_step_;
  // -sigma gamma (x_k - x_0), scaled by |S_delta| (e-modification)
  if (leak) leakage.stepLinear(dt_, gamma_m_, gamma_I_, Gamma_FS_, S_delta, linear_k_, linear_);
  for (Eigen::Index i = 0; i < n; ++i) stepDynamicFriction(i, in, Gamma_FD_, leakage, dt_, x);
  // The prediction error as one recursive-least-squares update of all joints' rows
  // X_i = (w_i, 0.., phi_i at joint i's block, ..0), weight r_i dt, at the current x:
  //   e = eps + X (x - x_k),  U = P X^T,  S = diag(1 / (r_i dt)) + X U = L L^T,
  //   x -= U S^-1 e,  P -= U S^-1 U^T = V V^T with V^T = L^-1 U^T (exactly symmetric).
  // A gated row (r_i = 0) is left out: its U column is 0 and its S row the identity's.
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Index block = 2 + 8 * i;
    const auto phi = in.phi.row(i);
    if (!(r[i] > 0.0)) {
      rows_gain_.col(i).setZero();
      innovation_[i] = 0.0;
      continue;
    }
    rows_gain_.col(i).noalias() = gain_.col(0) * Z(i, 0) + gain_.col(1) * Z(i, 1);
    rows_gain_.col(i).noalias() += gain_.middleCols<8>(block) * phi.transpose();
    innovation_[i] = in.eps[i] + W(i, 0) * (linear_[0] - linear_k_[0]) +
                     W(i, 1) * (linear_[1] - linear_k_[1]) +
                     phi.dot((linear_.segment<8>(block) - linear_k_.segment<8>(block)).transpose());
  }
  for (Eigen::Index j = 0; j < n; ++j) {
    const Eigen::Index block = 2 + 8 * j;
    const auto phi = in.phi.row(j);
    const bool gated = !(r[j] > 0.0);
    for (Eigen::Index i = j; i < n; ++i) {  // S = X U, lower triangle
      innovation_cov_(i, j) = gated ? 0.0
                                    : Z(j, 0) * rows_gain_(0, i) + Z(j, 1) * rows_gain_(1, i) +
                                          phi.dot(rows_gain_.col(i).segment<8>(block).transpose());
    }
    innovation_cov_(j, j) += r[j] > 0.0 ? 1.0 / (r[j] * dt_) : 1.0;
  }
  innovation_cov_.triangularView<Eigen::StrictlyUpper>() = innovation_cov_.transpose();
  innovation_llt_.compute(innovation_cov_);
  // V = U L^-T by forward substitution on U's columns (axpys over N, in place).
  const Matrix& L = innovation_llt_.matrixLLT();  // its lower triangle is L
  for (Eigen::Index k = 0; k < n; ++k) {
    for (Eigen::Index j = 0; j < k; ++j) rows_gain_.col(k) -= L(k, j) * rows_gain_.col(j);
    rows_gain_.col(k) /= L(k, k);
  }
  innovation_llt_.matrixL().solveInPlace(innovation_);  // L^-1 e
  linear_.noalias() -= rows_gain_ * innovation_;        // U S^-1 e = V L^-1 e
  // P -= V V^T on the lower triangle (Eigen's symmetric rank update: each entry is
  // P_rc - sum_k V_rk V_ck, summed over k in order, as the column-by-column gemv did), the
  // forgetting's scaling of the same triangle, then mirrored: P is exactly symmetric, so
  // this is the full update at half its cost. The mirror writes the upper triangle column
  // by column (contiguous), which costs half the row-by-row writes.
  const double keep = 1.0 - forget_share_;
  gain_.selfadjointView<Eigen::Lower>().rankUpdate(rows_gain_, -1.0);
  if (forget_share_ > 0.0) gain_.triangularView<Eigen::Lower>() *= keep;
  gain_.triangularView<Eigen::StrictlyUpper>() = gain_.transpose();
  // Forgetting toward the start: P += (1 - exp(-lambda_0 dt)) (P_0 - P) (its scaling is in
  // the pass above), so that P stays between 0 and P_0 and recovers in the directions the
  // data stop exciting (after a payload event); V' <= 0 holds since P <= P_0 (§9.5).
  if (forget_share_ > 0.0) gain_.diagonal() += forget_share_ * gain_start_;
  // Projection in P^-1's metric, two sweeps over the faces (the caller clips what is left).
  if (box.active()) box.projectInMetric(linear_, gain_);
  x.readLinear(linear_);
}

double LeastSquaresGain::lyapunov(const AdaptiveEstimates& truth,
                                  const AdaptiveEstimates& x) const {
  // 1/2 x~^T P^-1 x~ on the adapted entries of x = (m, I, theta_FS) (those with P_0 > 0;
  // a frozen entry's row and column of P stay 0, so P + 1 there leaves them out).
  truth.writeLinear(lyapunov_error_);
  x.writeLinear(lyapunov_solved_);
  lyapunov_error_ -= lyapunov_solved_;
  lyapunov_gain_ = gain_;
  for (Eigen::Index j = 0; j < gain_start_.size(); ++j) {
    if (!(gain_start_[j] > 0.0)) {
      lyapunov_gain_(j, j) = 1.0;
      lyapunov_error_[j] = 0.0;
    }
  }
  lyapunov_llt_.compute(lyapunov_gain_);
  lyapunov_solved_ = lyapunov_error_;
  lyapunov_llt_.solveInPlace(lyapunov_solved_);
  return 0.5 * lyapunov_error_.dot(lyapunov_solved_);
}

}  // namespace apfc
