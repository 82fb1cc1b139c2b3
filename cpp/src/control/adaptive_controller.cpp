#include "apfc/control/adaptive_controller.hpp"
#include "apfc/checks.hpp"

#include "apfc/friction/piecewise_friction.hpp"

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

// The law's own gains and the options that span parts, checked before the parts are made
// (each part checks its own options).
const AdaptiveGains& checkedGains(const std::shared_ptr<const RobotModel>& robot,
                                  const AdaptiveGains& gains, double dt,
                                  const AdaptiveEstimates& initial) {
  if (!robot) throw std::invalid_argument("the adaptive controller needs a robot");
  check::euclidean(robot->nq(), robot->nv(), "AdaptiveController");
  const Eigen::Index n = robot->nv();
  checkGain(gains.Lambda, n, "Lambda", true);
  checkGain(gains.K_S, n, "K_S", true);
  checkGain(gains.Phi, n, "Phi", true);
  checkGain(gains.D_FM, n, "D_FM", false);
  checkGain(gains.gamma_m, "gamma_m", false);
  checkGain(gains.gamma_I, "gamma_I", false);
  checkGainMatrix(gains.Gamma_FS, n, 8, "Gamma_FS");
  checkGainMatrix(gains.Gamma_FD, n, 2, "Gamma_FD");
  if (gains.v_sw.rows() != n || gains.v_sw.cols() != 2 || !gains.v_sw.allFinite() ||
      !(gains.v_sw.array() > 0.0).all()) {
    std::ostringstream msg;
    msg << "v_sw must be " << n << "x2 (positive, negative per joint), finite and > 0; got "
        << gains.v_sw.rows() << "x" << gains.v_sw.cols();
    throw std::invalid_argument(msg.str());
  }
  check::step(dt, "control period dt");
  if (initial.theta_FS.rows() != n || initial.theta_FD.rows() != n) {
    throw std::invalid_argument("initial estimates must have one row per joint");
  }
  checkGain(gains.desired_feedback, "desired_feedback", false);
  if (gains.composite.composite_friction && !gains.composite.composite) {
    throw std::invalid_argument("composite_friction needs composite = true");
  }
  if (gains.gain.composite_gain == CompositeGain::kLeastSquares &&
      !gains.composite.composite_friction) {
    throw std::invalid_argument(
        "composite_gain = \"least_squares\" needs composite = true and composite_friction = true");
  }
  if (gains.gain.composite_gain == CompositeGain::kInformation &&
      !gains.composite.composite_friction) {
    throw std::invalid_argument(
        "composite_gain = \"information\" needs composite = true and composite_friction = true");
  }
  if (gains.gain.composite_forgetting_scaled &&
      gains.gain.composite_gain != CompositeGain::kInformation) {
    throw std::invalid_argument(
        "composite_forgetting_scaled needs composite_gain = \"information\"");
  }
  if (gains.gain.composite_friction_forgetting &&
      gains.gain.composite_gain != CompositeGain::kInformation) {
    throw std::invalid_argument(
        "composite_friction_forgetting needs composite_gain = \"information\"");
  }
  if (gains.gain.composite_payload_restart &&
      gains.gain.composite_gain != CompositeGain::kInformation) {
    throw std::invalid_argument("composite_payload_restart needs composite_gain = \"information\"");
  }
  if (gains.composite.composite_regression != CompositeRegression::kMeasured) {
    // phi = F[xi_FS] is free of the measured velocity only when xi_FS is at q_d'.
    const bool desired_friction = gains.regressor == Regressor::kDesired ||
                                  gains.friction_velocity == FrictionVelocity::kDesired;
    if (!gains.composite.composite) {
      throw std::invalid_argument(
          "composite_regression = \"instrument\" or \"desired\" needs composite = true");
    }
    if (gains.composite.composite_friction && !desired_friction) {
      throw std::invalid_argument(
          "composite_regression = \"instrument\" or \"desired\" with composite_friction needs "
          "regressor or friction_velocity = \"desired\"");
    }
  }
  return gains;
}

}  // namespace

AdaptiveController::AdaptiveController(std::shared_ptr<const RobotModel> robot,
                                       const AdaptiveGains& gains, double dt)
    : AdaptiveController(robot, gains, dt, AdaptiveEstimates(robot ? robot->nv() : 0)) {}

AdaptiveController::AdaptiveController(std::shared_ptr<const RobotModel> robot,
                                       const AdaptiveGains& gains, double dt,
                                       const AdaptiveEstimates& initial)
    : Controller(robot ? robot->nv() : 0),
      robot_(std::move(robot)),
      gains_(checkedGains(robot_, gains, dt, initial)),
      dt_(dt),
      initial_(initial),
      estimates_(initial),
      workspace_(*robot_),
      regressors_(robot_->nv()),
      desired_regressors_(robot_->nv()),
      error_(robot_->nv()),
      adaptation_S_(Vector::Zero(robot_->nv())),
      friction_speed_(Vector::Zero(robot_->nv())),
      xi_FS_(FrictionRows::Zero(robot_->nv(), 8)),
      dead_zone_(gains_.dead_zone, gains_.adaptation, gains_.Phi, robot_->nv()),
      box_(gains_.box, gains_.adaptation, robot_->nv()),
      leakage_(gains_.leakage),
      composite_(robot_, gains_.composite, dt),
      diagonal_gain_(gains_, dt),
      least_squares_gain_(gains_, dt, gains_.gain.composite_gain == CompositeGain::kLeastSquares),
      information_gain_(gains_, dt, gains_.gain.composite_gain == CompositeGain::kInformation) {
  // The composite filter's momentum pass reads I_k v_k and J' from the measured pass.
  workspace_.pass.keep_momentum_terms = composite_.active();
}

void AdaptiveController::observeAppliedTorque(const VectorCRef& tau_applied) {
  composite_.observeApplied(tau_applied);
}

void AdaptiveController::payloadChanged() {
  if (gains_.gain.composite_payload_restart) information_gain_.restartPayload();
  if (gains_.composite.composite_event_gate) composite_.payloadChanged();
}

void AdaptiveController::resetState() {
  estimates_ = initial_;
  composite_.reset();
  least_squares_gain_.reset();
  information_gain_.reset();
}

void AdaptiveController::computeTorque(double /*t*/, const VectorCRef& q, const VectorCRef& v,
                                       const VectorCRef& q_d, const VectorCRef& v_d,
                                       const VectorCRef& a_d, VectorRef tau) {
  error_.compute(gains_.Lambda, q, v, q_d, v_d, a_d);
  // include_C_I = false: the paper's Y_I = H_I ar, without the Jw' vr term.
  computePayloadRegressors(*robot_, workspace_, q, v, error_.vr, error_.ar, regressors_,
                           gains_.include_C_I);
  // The friction regressors (12)-(13) and (6), at the measured or the desired velocity.
  const bool desired_regressor = gains_.regressor == Regressor::kDesired;
  const bool desired = desired_regressor || gains_.friction_velocity == FrictionVelocity::kDesired;
  for (Eigen::Index i = 0; i < friction_speed_.size(); ++i) {
    friction_speed_[i] = desired ? v_d[i] : v[i];
    const DirectionalPair v_sw{gains_.v_sw(i, 0), gains_.v_sw(i, 1)};
    const FrictionRegressor xi = xiFS(friction_speed_[i], v_sw);
    xi_FS_.row(i) = Eigen::Map<const Eigen::Matrix<double, 1, 8>>(xi.data());
  }
  // The composite filter reads the measured pass (before the desired one replaces it).
  // composite_regression = "desired": the filter reads the desired pass below instead.
  const bool desired_state = composite_.desiredRegression();
  if (composite_.active() && !desired_state) composite_.update(workspace_, v, xi_FS_, estimates_);
  // Desired compensation (Sadegh & Horowitz 1990): Y_m, Y_I on (q_d, q_d', q_d', q_d'')
  // (their Y_R is not used: the pass's forces are skipped).
  const PayloadRegressors* law_regressors = &regressors_;
  const bool desired_instrument = composite_.instrumented();
  if (desired_regressor || desired_instrument || desired_state) {
    computePayloadRegressors(*robot_, workspace_, q_d, v_d, v_d, a_d, desired_regressors_,
                             gains_.include_C_I, desired_state);
    if (desired_regressor) law_regressors = &desired_regressors_;
  }
  if (desired_state) composite_.update(workspace_, v_d, xi_FS_, estimates_);
  // The instrument Z ((9.5e)): W's filter on the desired pass.
  if (desired_instrument) composite_.updateInstrument(workspace_);

  // (18) first, then (17) with the updated estimates: see the header on the discretization.
  dead_zone_.apply(error_.S, adaptation_S_);
  const PayloadRegressors& Y = *law_regressors;
  const LawInputs in{adaptation_S_,
                     Y.Y_m,
                     Y.Y_I,
                     xi_FS_,
                     friction_speed_,
                     composite_.W(),
                     composite_.instrument(),
                     composite_.eps(),
                     composite_.phi(),
                     composite_.rowWeight()};
  if (least_squares_gain_.active()) {
    least_squares_gain_.step(in, leakage_, box_, estimates_);
  } else if (information_gain_.active()) {
    information_gain_.step(in, leakage_, box_, estimates_);
  } else {
    diagonal_gain_.step(in, leakage_, estimates_);
  }
  if (box_.active()) box_.clip(estimates_);

  // (17), docs/method.md §5.
  tau = regressors_.Y_R + estimates_.m * Y.Y_m + estimates_.I * Y.Y_I -
        gains_.K_S.cwiseProduct(error_.S);
  if (desired_regressor && gains_.desired_feedback > 0.0) {
    // Sadegh & Horowitz's extra feedback -k_e |e|^2 S, which dominates (Y - Y_d) theta~.
    tau -= (gains_.desired_feedback * error_.e.squaredNorm()) * error_.S;
  }
  for (Eigen::Index i = 0; i < tau.size(); ++i) {
    const double tau_FS = estimates_.theta_FS.row(i).dot(xi_FS_.row(i));
    const double tau_FD =
        estimates_.theta_FD(i, 0) + estimates_.theta_FD(i, 1) * std::abs(friction_speed_[i]);
    tau[i] += tau_FS - (tau_FD + gains_.D_FM[i]) * sat(error_.S[i] / gains_.Phi[i]);
    if (composite_.active()) composite_.recordTorque(i, tau[i], tau_FS);
  }
  S_ = error_.S;
}

double AdaptiveController::parameterLyapunov(const AdaptiveEstimates& truth) const {
  check::estimateRows(truth.theta_FS.rows(), truth.theta_FD.rows(), nv(), "truth");
  auto term = [](double error, double gain) {
    return gain > 0.0 ? error * error / (2 * gain) : 0.0;
  };
  const bool information = information_gain_.active();
  const bool least_squares = least_squares_gain_.active() || information;
  double V = information     ? information_gain_.lyapunov(truth, estimates_)
             : least_squares ? least_squares_gain_.lyapunov(truth, estimates_)
                             : term(truth.m - estimates_.m, gains_.gamma_m) +
                                   term(truth.I - estimates_.I, gains_.gamma_I);
  for (Eigen::Index i = 0; i < estimates_.theta_FS.rows(); ++i) {
    if (!least_squares) {  // else theta_FS is in the P^-1 term above
      for (int k = 0; k < 8; ++k) {
        V += term(truth.theta_FS(i, k) - estimates_.theta_FS(i, k), gains_.Gamma_FS(i, k));
      }
    }
    for (int k = 0; k < 2; ++k) {
      V += term(truth.theta_FD(i, k) - estimates_.theta_FD(i, k), gains_.Gamma_FD(i, k));
    }
  }
  return V;
}

bool AdaptiveController::diagnose(const AdaptiveEstimates& truth, Diagnostics& out) const {
  out.V_parameters = parameterLyapunov(truth);
  return true;
}

}  // namespace apfc
