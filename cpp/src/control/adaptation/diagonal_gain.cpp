#include "apfc/control/adaptation/diagonal_gain.hpp"

namespace apfc {

DiagonalGain::DiagonalGain(const AdaptiveGains& gains, double dt)
    : gamma_m_(gains.gamma_m),
      gamma_I_(gains.gamma_I),
      Gamma_FS_(gains.Gamma_FS),
      Gamma_FD_(gains.Gamma_FD),
      dt_(dt),
      composite_(gains.composite.composite),
      composite_friction_(gains.composite.composite_friction),
      implicit_(gains.composite.composite_step == CompositeStep::kImplicit),
      theta_FS_k_(FrictionRows::Zero(gains.Gamma_FS.rows(), 8)),
      composite_offset_(Vector::Zero(gains.Gamma_FS.rows())),
      composite_damping_(Vector::Zero(gains.Gamma_FS.rows())) {}

void DiagonalGain::step(const LawInputs& in, const LeakageTerm& leakage, AdaptiveEstimates& x) {
  // (18), docs/method.md §6, integrated over dt; then the modifications of §9.
  const Vector& S_delta = in.S_delta;
  const bool leak = leakage.active();
  // Leakage uses the estimates of step k: sigma (x^ - x_0), scaled by |S_delta| for e-mod.
  const double payload_scale = leakage.payloadScale(S_delta);
  const double leak_m = leakage.massRate(x.m, payload_scale);
  const double leak_I = leakage.inertiaRate(x.I, payload_scale);
  const double m_k = x.m, I_k = x.I;
  // composite_friction: the composite term on (m, I, theta_FS) together, after the rest.
  const bool payload_composite = composite_ && !composite_friction_;
  if (composite_friction_) theta_FS_k_ = x.theta_FS;

  x.m -= dt_ * gamma_m_ * S_delta.dot(in.Y_m);
  x.I -= dt_ * gamma_I_ * S_delta.dot(in.Y_I);
  const Matrix& W = in.W;
  const Matrix& Z = in.Z;  // W, or the instrument ((9.5e))
  const bool instrumented = in.instrumented();
  if (payload_composite) {
    // Slotine & Li (1989): -gamma Z^T R eps, eps computed from the estimates of step k.
    x.m -= dt_ * gamma_m_ * Z.col(0).dot(in.row_weight.cwiseProduct(in.eps));
    x.I -= dt_ * gamma_I_ * Z.col(1).dot(in.row_weight.cwiseProduct(in.eps));
  }
  if (leak) {
    x.m -= dt_ * gamma_m_ * leak_m;
    x.I -= dt_ * gamma_I_ * leak_I;
  }
  if (payload_composite && implicit_) {
    // Backward Euler in the prediction error, eps_{k+1} = eps_k + W (x^+ - x^_k):
    // (1 + dt Gamma G) x^+ = x^_explicit + dt Gamma G x^_k, G = W^T R W (2 x 2, PSD), so the
    // determinant is >= 1 and the step contracts eps for any gain (docs/method.md §9.3).
    // With the instrument G = Z^T R W, near W^T R W while the arm tracks q_d.
    const Vector& r = in.row_weight;
    const double a = Z.col(0).dot(r.cwiseProduct(W.col(0)));
    const double b = Z.col(0).dot(r.cwiseProduct(W.col(1)));
    const double b_10 = instrumented ? Z.col(1).dot(r.cwiseProduct(W.col(0))) : b;
    const double c = Z.col(1).dot(r.cwiseProduct(W.col(1)));
    const double gm = dt_ * gamma_m_, gI = dt_ * gamma_I_;
    const double rhs_m = x.m + gm * (a * m_k + b * I_k);
    const double rhs_I = x.I + gI * (b_10 * m_k + c * I_k);
    const double M00 = 1.0 + gm * a, M01 = gm * b, M10 = gI * b_10, M11 = 1.0 + gI * c;
    const double det = M00 * M11 - M01 * M10;
    x.m = (M11 * rhs_m - M01 * rhs_I) / det;
    x.I = (M00 * rhs_I - M10 * rhs_m) / det;
  }
  for (Eigen::Index i = 0; i < S_delta.size(); ++i) {
    const double S = S_delta[i];
    Eigen::Matrix<double, 1, 8> leak_FS = Eigen::Matrix<double, 1, 8>::Zero();
    if (leak) {
      leak_FS = leakage.frictionStep(dt_, leakage.options().sigma_FS, leakage.jointScale(S),
                                     Gamma_FS_.row(i), x.theta_FS.row(i));
    }
    x.theta_FS.row(i) -= (dt_ * S) * Gamma_FS_.row(i).cwiseProduct(in.xi_FS.row(i));
    if (leak) x.theta_FS.row(i) -= leak_FS;
    stepDynamicFriction(i, in, Gamma_FD_, leakage, dt_, x);
  }
  if (composite_friction_) compositeWithFriction(in, m_k, I_k, x);
}

void DiagonalGain::compositeWithFriction(const LawInputs& in, double m_k, double I_k,
                                         AdaptiveEstimates& x) {
  // Slotine & Li (1989) on x = (m, I, theta_FS): x^' gets -Gamma W_x^T R eps, with
  // eps_i = w_i (m^, I^) + phi_i theta^_FS,i - y_i and phi_i = F[xi_FS,i] (docs/method.md §9.5).
  // The estimates hold x~, the step without this term; x_k is the step's start.
  const double gm = dt_ * gamma_m_, gI = dt_ * gamma_I_;
  const Matrix& W = in.W;
  const Matrix& Z = in.Z;  // W, or the instrument ((9.5e)): the gradient's rows
  const bool instrumented = in.instrumented();
  const Vector& r = in.row_weight;
  const Eigen::Index n = in.eps.size();
  if (!implicit_) {
    for (Eigen::Index i = 0; i < n; ++i) {
      const double e = r[i] * in.eps[i];
      x.m -= gm * Z(i, 0) * e;
      x.I -= gI * Z(i, 1) * e;
      x.theta_FS.row(i) -= (dt_ * e) * Gamma_FS_.row(i).cwiseProduct(in.phi.row(i));
    }
    return;
  }
  // Backward Euler, eps taken at x^+. Substituting theta^+_FS,i = theta~_FS,i - dt r_i e_i
  // Gamma_FS,i phi_i makes e_i = eps_i(x^+) affine in p^+ = (m^+, I^+):
  //   (1 + c_i) e_i = b_i + w_i (p^+ - p_k),  c_i = dt r_i phi_i^T Gamma_FS,i phi_i >= 0,
  //   b_i = eps_i + phi_i (theta~_FS,i - theta_FS,k,i),
  // and p^+ solves (1 + dt Gamma_p G') p^+ = p~ - dt Gamma_p sum_i r'_i w_i^T (b_i - w_i p_k),
  // G' = sum_i r'_i w_i^T w_i with r'_i = r_i / (1 + c_i): a 2 x 2 system of determinant >= 1.
  // With the instrument, z_i^T takes w_i^T's place on the left ((9.5e)).
  double a = 0.0, b = 0.0, b_10 = 0.0, c = 0.0, pull_m = 0.0, pull_I = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto phi = in.phi.row(i);
    composite_damping_[i] = dt_ * r[i] * Gamma_FS_.row(i).cwiseProduct(phi).dot(phi);
    composite_offset_[i] = in.eps[i] + phi.dot(x.theta_FS.row(i) - theta_FS_k_.row(i));
    const double weight = r[i] / (1.0 + composite_damping_[i]);
    const double w0 = W(i, 0), w1 = W(i, 1), z0 = Z(i, 0), z1 = Z(i, 1);
    a += weight * z0 * w0;
    b += weight * z0 * w1;
    if (instrumented) b_10 += weight * z1 * w0;
    c += weight * z1 * w1;
    const double offset = composite_offset_[i] - w0 * m_k - w1 * I_k;
    pull_m += weight * z0 * offset;
    pull_I += weight * z1 * offset;
  }
  if (!instrumented) b_10 = b;
  const double rhs_m = x.m - gm * pull_m, rhs_I = x.I - gI * pull_I;
  const double M00 = 1.0 + gm * a, M01 = gm * b, M10 = gI * b_10, M11 = 1.0 + gI * c;
  const double det = M00 * M11 - M01 * M10;
  x.m = (M11 * rhs_m - M01 * rhs_I) / det;
  x.I = (M00 * rhs_I - M10 * rhs_m) / det;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double e = (composite_offset_[i] + W(i, 0) * (x.m - m_k) + W(i, 1) * (x.I - I_k)) /
                     (1.0 + composite_damping_[i]);
    x.theta_FS.row(i) -= (dt_ * r[i] * e) * Gamma_FS_.row(i).cwiseProduct(in.phi.row(i));
  }
}

}  // namespace apfc
