#include "apfc/control/adaptive_controller.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace apfc {

namespace {

double sat(double x) { return std::clamp(x, -1.0, 1.0); }

void checkGainMatrix(const Matrix& x, Eigen::Index rows, Eigen::Index cols, const char* what) {
  if (x.rows() != rows || x.cols() != cols) {
    std::ostringstream msg;
    msg << what << " is " << x.rows() << "x" << x.cols() << ", expected " << rows << "x" << cols
        << " (one row per joint)";
    throw std::invalid_argument(msg.str());
  }
  if (!x.allFinite() || (x.array() < 0.0).any()) {
    throw std::invalid_argument(std::string(what) + " entries must be finite and >= 0");
  }
}

}  // namespace

AdaptiveEstimates::AdaptiveEstimates(int nv)
    : theta_FS(decltype(theta_FS)::Zero(nv, 8)), theta_FD(decltype(theta_FD)::Zero(nv, 2)) {}

void AdaptiveEstimates::write(VectorRef out) const {
  const Eigen::Index n = theta_FS.rows();
  out[0] = m;
  out[1] = I;
  out.segment(2, 8 * n) = Eigen::Map<const Vector>(theta_FS.data(), 8 * n);
  out.segment(2 + 8 * n, 2 * n) = Eigen::Map<const Vector>(theta_FD.data(), 2 * n);
}

AdaptiveController::AdaptiveController(std::shared_ptr<const RobotModel> robot,
                                       const AdaptiveGains& gains, double dt)
    : AdaptiveController(robot, gains, dt, AdaptiveEstimates(robot ? robot->nv() : 0)) {}

AdaptiveController::AdaptiveController(std::shared_ptr<const RobotModel> robot,
                                       const AdaptiveGains& gains, double dt,
                                       const AdaptiveEstimates& initial)
    : Controller(robot ? robot->nv() : 0),
      robot_(std::move(robot)),
      gains_(gains),
      dt_(dt),
      initial_(initial),
      estimates_(initial),
      workspace_(*robot_),
      regressors_(robot_->nv()),
      error_(robot_->nv()),
      adaptation_S_(Vector::Zero(robot_->nv())),
      friction_speed_(Vector::Zero(robot_->nv())),
      xi_FS_(decltype(xi_FS_)::Zero(robot_->nv(), 8)) {
  const Eigen::Index n = robot_->nv();
  checkGain(gains.Lambda, n, "Lambda", true);
  checkGain(gains.K_S, n, "K_S", true);
  checkGain(gains.Phi, n, "Phi", true);
  checkGain(gains.D_FM, n, "D_FM", false);
  checkGain(gains.gamma_m, "gamma_m", false);
  checkGain(gains.gamma_I, "gamma_I", false);
  checkGainMatrix(gains.Gamma_FS, n, 8, "Gamma_FS");
  checkGainMatrix(gains.Gamma_FD, n, 2, "Gamma_FD");
  checkGain(gains.v_sw_positive, n, "v_sw (positive direction)", true);
  checkGain(gains.v_sw_negative, n, "v_sw (negative direction)", true);
  checkGain(dt, "control period dt", true);
  if (initial.theta_FS.rows() != n || initial.theta_FD.rows() != n) {
    throw std::invalid_argument("initial estimates must have one row per joint");
  }
}

void AdaptiveController::computeTorque(double /*t*/, const VectorCRef& q, const VectorCRef& v,
                                       const VectorCRef& q_d, const VectorCRef& v_d,
                                       const VectorCRef& a_d, VectorRef tau) {
  error_.compute(gains_.Lambda, q, v, q_d, v_d, a_d);
  // include_C_I = false: the paper's Y_I = H_I ar, without the Jw' vr term.
  computePayloadRegressors(*robot_, workspace_, q, v, error_.vr, error_.ar, regressors_,
                           gains_.include_C_I);
  // The friction regressors (12)-(13) and (6), at the measured or the desired velocity.
  const bool desired = gains_.friction_velocity == FrictionVelocity::kDesired;
  for (Eigen::Index i = 0; i < friction_speed_.size(); ++i) {
    friction_speed_[i] = desired ? v_d[i] : v[i];
    const DirectionalPair v_sw{gains_.v_sw_positive[i], gains_.v_sw_negative[i]};
    const FrictionRegressor xi = xiFS(friction_speed_[i], v_sw);
    xi_FS_.row(i) = Eigen::Map<const Eigen::Matrix<double, 1, 8>>(xi.data());
  }

  // (18) first, then (17) with the updated estimates: see the header on the discretization.
  adapt();
  // (17), METHOD §5.
  tau = regressors_.Y_R + estimates_.m * regressors_.Y_m + estimates_.I * regressors_.Y_I -
        gains_.K_S.cwiseProduct(error_.S);
  for (Eigen::Index i = 0; i < tau.size(); ++i) {
    const double tau_FS = estimates_.theta_FS.row(i).dot(xi_FS_.row(i));
    const double tau_FD =
        estimates_.theta_FD(i, 0) + estimates_.theta_FD(i, 1) * std::abs(friction_speed_[i]);
    tau[i] += tau_FS - (tau_FD + gains_.D_FM[i]) * sat(error_.S[i] / gains_.Phi[i]);
  }
  S_ = error_.S;
}

void AdaptiveController::adapt() {
  // (18), METHOD §6, integrated over dt.
  const bool robust = gains_.adaptation == Adaptation::kRobust;
  for (Eigen::Index i = 0; i < adaptation_S_.size(); ++i) {
    const double S = error_.S[i];
    adaptation_S_[i] = robust ? S - gains_.Phi[i] * sat(S / gains_.Phi[i]) : S;
  }
  estimates_.m -= dt_ * gains_.gamma_m * adaptation_S_.dot(regressors_.Y_m);
  estimates_.I -= dt_ * gains_.gamma_I * adaptation_S_.dot(regressors_.Y_I);
  for (Eigen::Index i = 0; i < adaptation_S_.size(); ++i) {
    const double S = adaptation_S_[i];
    estimates_.theta_FS.row(i) -=
        (dt_ * S) * gains_.Gamma_FS.row(i).cwiseProduct(xi_FS_.row(i));
    estimates_.theta_FD(i, 0) += dt_ * gains_.Gamma_FD(i, 0) * std::abs(S);
    estimates_.theta_FD(i, 1) +=
        dt_ * gains_.Gamma_FD(i, 1) * std::abs(friction_speed_[i]) * std::abs(S);
  }
  if (robust) {
    // Projection onto the physical set: m^, I^ and theta^_FD stay >= 0.
    estimates_.m = std::max(estimates_.m, 0.0);
    estimates_.I = std::max(estimates_.I, 0.0);
    estimates_.theta_FD = estimates_.theta_FD.cwiseMax(0.0);
  }
}

double AdaptiveController::parameterLyapunov(const AdaptiveEstimates& truth) const {
  auto term = [](double error, double gain) { return gain > 0.0 ? error * error / (2 * gain) : 0.0; };
  double V = term(truth.m - estimates_.m, gains_.gamma_m) + term(truth.I - estimates_.I, gains_.gamma_I);
  for (Eigen::Index i = 0; i < estimates_.theta_FS.rows(); ++i) {
    for (int k = 0; k < 8; ++k) {
      V += term(truth.theta_FS(i, k) - estimates_.theta_FS(i, k), gains_.Gamma_FS(i, k));
    }
    for (int k = 0; k < 2; ++k) {
      V += term(truth.theta_FD(i, k) - estimates_.theta_FD(i, k), gains_.Gamma_FD(i, k));
    }
  }
  return V;
}

}  // namespace apfc
