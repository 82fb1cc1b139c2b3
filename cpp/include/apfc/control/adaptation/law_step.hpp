// What one step of the adaptation law (18) and its modifications (docs/method.md §6, §9)
// reads, shared by the two gains (DiagonalGain, LeastSquaresGain), and the law of theta^_FD,
// which is the same for both.
#pragma once

#include <cmath>

#include "apfc/control/adaptation/estimates.hpp"
#include "apfc/control/adaptation/leakage.hpp"

namespace apfc {

struct LawInputs {
  const Vector& S_delta;  // S after the dead zone, per joint
  const Vector& Y_m;      // the law's payload regressors (measured or desired)
  const Vector& Y_I;
  const FrictionRows& xi_FS;     // the law's friction regressor rows, xi_FS,i
  const Vector& friction_speed;  // the velocity xi_FD sees, per joint
  // The composite filter's (docs/method.md §9.3): W = (w_m, w_I), eps, phi = F[xi_FS] and
  // the row weights R_i; read only with composite adaptation.
  const Matrix& W;
  // The instrument Z (nv x 2, docs/method.md (9.5e)): the gain and the step's metric read Z
  // where least squares reads W; eps and its change W (x^+ - x^_k) stay W's. W without it.
  const Matrix& Z;
  const Vector& eps;
  const FrictionRows& phi;
  const Vector& row_weight;
  // Z is another matrix than W (composite_regression = "instrument"): Z^T R W is then not
  // symmetric, and its off-diagonal terms differ.
  bool instrumented() const { return &Z != &W; }
};

// (18) for theta^_FD,i (sign-definite), with its leakage on the step's start value.
inline void stepDynamicFriction(Eigen::Index i, const LawInputs& in, const Matrix& Gamma_FD,
                                const LeakageTerm& leakage, double dt, AdaptiveEstimates& x) {
  const double S = in.S_delta[i];
  const bool leak = leakage.active();
  Eigen::Matrix<double, 1, 2> leak_FD = Eigen::Matrix<double, 1, 2>::Zero();
  if (leak) {
    leak_FD = leakage.frictionStep(dt, leakage.options().sigma_FD, leakage.jointScale(S),
                                   Gamma_FD.row(i), x.theta_FD.row(i));
  }
  x.theta_FD(i, 0) += dt * Gamma_FD(i, 0) * std::abs(S);
  x.theta_FD(i, 1) += dt * Gamma_FD(i, 1) * std::abs(in.friction_speed[i]) * std::abs(S);
  if (leak) x.theta_FD.row(i) -= leak_FD;
}

}  // namespace apfc
