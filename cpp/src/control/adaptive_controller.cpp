#include "apfc/control/adaptive_controller.hpp"
#include "apfc/checks.hpp"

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

// A box side: an empty matrix is the constant `fill`, else it must be rows x cols.
template <class Block>
void setBox(Block& out, const Matrix& given, double fill, const char* what) {
  if (given.size() == 0) {
    out.setConstant(fill);
    return;
  }
  if (given.rows() != out.rows() || given.cols() != out.cols()) {
    std::ostringstream msg;
    msg << what << " is " << given.rows() << "x" << given.cols() << ", expected " << out.rows()
        << "x" << out.cols() << " (one row per joint)";
    throw std::invalid_argument(msg.str());
  }
  if (given.array().isNaN().any()) throw std::invalid_argument(std::string(what) + " has a NaN");
  out = given;
}

void checkBounds(double lo, double hi, const char* what) {
  if (std::isnan(lo) || std::isnan(hi) || lo > hi) {
    std::ostringstream msg;
    msg << what << ": min (" << lo << ") must be <= max (" << hi << ")";
    throw std::invalid_argument(msg.str());
  }
}

// x = (m, I, theta_FS row-major) of the least-squares gain (docs/method.md §9.5).
void flattenLinear(const AdaptiveEstimates& from, VectorRef x) {
  const Eigen::Index n = from.theta_FS.rows();
  x[0] = from.m;
  x[1] = from.I;
  x.segment(2, 8 * n) = Eigen::Map<const Vector>(from.theta_FS.data(), 8 * n);
}

// The least-squares gain's unknowns x = (m, I, theta_FS) and prediction rows; 0 without it.
Eigen::Index leastSquaresUnknowns(const AdaptiveGains& g, Eigen::Index nv) {
  return g.composite_least_squares ? 2 + 8 * nv : 0;
}
Eigen::Index leastSquaresRows(const AdaptiveGains& g, Eigen::Index nv) {
  return g.composite_least_squares ? nv : 0;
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
      xi_FS_(decltype(xi_FS_)::Zero(robot_->nv(), 8)),
      desired_regressors_(robot_->nv()),
      lower_(robot_->nv()),
      upper_(robot_->nv()),
      nominal_(robot_->nv()),
      terms_(robot_->nv()),
      terms_workspace_(*robot_),
      filtered_momentum_(Matrix::Zero(robot_->nv(), 3)),
      filtered_bias_(Matrix::Zero(robot_->nv(), 3)),
      W_(Matrix::Zero(robot_->nv(), 2)),
      filtered_input_(Vector::Zero(robot_->nv())),
      last_input_(Vector::Zero(robot_->nv())),
      eps_(Vector::Zero(robot_->nv())),
      momentum_(Matrix::Zero(robot_->nv(), 3)),
      bias_(Matrix::Zero(robot_->nv(), 3)),
      weight_(Vector::Ones(robot_->nv())),
      filtered_xi_FS_(decltype(filtered_xi_FS_)::Zero(robot_->nv(), 8)),
      theta_FS_k_(decltype(theta_FS_k_)::Zero(robot_->nv(), 8)),
      composite_offset_(Vector::Zero(robot_->nv())),
      composite_damping_(Vector::Zero(robot_->nv())),
      last_friction_torque_(Vector::Zero(robot_->nv())),
      sliding_time_(Vector::Zero(robot_->nv())),
      row_weight_(Vector::Ones(robot_->nv())),
      // The least-squares gain's workspace, sized only when it is on (N unknowns, nv rows).
      gain_(Matrix::Zero(leastSquaresUnknowns(gains, robot_->nv()),
                         leastSquaresUnknowns(gains, robot_->nv()))),
      gain_start_(Vector::Zero(leastSquaresUnknowns(gains, robot_->nv()))),
      linear_(Vector::Zero(leastSquaresUnknowns(gains, robot_->nv()))),
      linear_k_(Vector::Zero(leastSquaresUnknowns(gains, robot_->nv()))),
      gradient_(Vector::Zero(leastSquaresUnknowns(gains, robot_->nv()))),
      linear_lower_(Vector::Zero(leastSquaresUnknowns(gains, robot_->nv()))),
      linear_upper_(Vector::Zero(leastSquaresUnknowns(gains, robot_->nv()))),
      rows_gain_(Matrix::Zero(leastSquaresUnknowns(gains, robot_->nv()),
                              leastSquaresRows(gains, robot_->nv()))),
      innovation_cov_(Matrix::Identity(leastSquaresRows(gains, robot_->nv()),
                                       leastSquaresRows(gains, robot_->nv()))),
      innovation_(Vector::Zero(leastSquaresRows(gains, robot_->nv()))),
      row_of_v_(Vector::Zero(leastSquaresRows(gains, robot_->nv()))),
      lyapunov_gain_(Matrix::Zero(leastSquaresUnknowns(gains, robot_->nv()),
                                  leastSquaresUnknowns(gains, robot_->nv()))),
      lyapunov_error_(Vector::Zero(leastSquaresUnknowns(gains, robot_->nv()))),
      lyapunov_solved_(Vector::Zero(leastSquaresUnknowns(gains, robot_->nv()))),
      lyapunov_llt_(leastSquaresUnknowns(gains, robot_->nv())),
      innovation_llt_(leastSquaresRows(gains, robot_->nv())) {
  check::euclidean(robot_->nq(), robot_->nv(), "AdaptiveController");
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
  check::step(dt, "control period dt");
  if (initial.theta_FS.rows() != n || initial.theta_FD.rows() != n) {
    throw std::invalid_argument("initial estimates must have one row per joint");
  }

  // The modifications (docs/method.md §9).
  checkGain(gains.desired_feedback, "desired_feedback", false);
  if (gains.dead_zone.size() != 0) checkGain(gains.dead_zone, n, "dead_zone", false);
  checkBounds(gains.m_min, gains.m_max, "m_bounds");
  checkBounds(gains.I_min, gains.I_max, "I_bounds");
  setBox(lower_.theta_FS, gains.theta_FS_min, -AdaptiveGains::kInf, "theta_FS_bounds (min)");
  setBox(upper_.theta_FS, gains.theta_FS_max, AdaptiveGains::kInf, "theta_FS_bounds (max)");
  setBox(lower_.theta_FD, gains.theta_FD_min, -AdaptiveGains::kInf, "theta_FD_bounds (min)");
  setBox(upper_.theta_FD, gains.theta_FD_max, AdaptiveGains::kInf, "theta_FD_bounds (max)");
  if ((lower_.theta_FS.array() > upper_.theta_FS.array()).any()) {
    throw std::invalid_argument("theta_FS_bounds: min must be <= max for every entry");
  }
  if ((lower_.theta_FD.array() > upper_.theta_FD.array()).any()) {
    throw std::invalid_argument("theta_FD_bounds: min must be <= max for every entry");
  }
  has_box_ = gains.adaptation == Adaptation::kRobust || std::isfinite(gains.m_min) ||
             std::isfinite(gains.m_max) || std::isfinite(gains.I_min) ||
             std::isfinite(gains.I_max) || lower_.theta_FS.array().isFinite().any() ||
             upper_.theta_FS.array().isFinite().any() ||
             lower_.theta_FD.array().isFinite().any() || upper_.theta_FD.array().isFinite().any();
  lower_.m = gains.m_min;
  upper_.m = gains.m_max;
  lower_.I = gains.I_min;
  upper_.I = gains.I_max;
  if (gains.adaptation == Adaptation::kRobust) {
    // "robust" keeps its projection onto m^, I^, theta^_FD >= 0 (docs/method.md §6 remedy).
    lower_.m = std::max(lower_.m, 0.0);
    lower_.I = std::max(lower_.I, 0.0);
    lower_.theta_FD = lower_.theta_FD.cwiseMax(0.0);
    if (lower_.m > upper_.m || lower_.I > upper_.I ||
        (lower_.theta_FD.array() > upper_.theta_FD.array()).any()) {
      throw std::invalid_argument("bounds: \"robust\" needs max >= 0 for m, I and theta_FD");
    }
  }
  if (gains.composite_least_squares) {
    flattenLinear(lower_, linear_lower_);
    flattenLinear(upper_, linear_upper_);
  }
  checkGain(gains.sigma_m, "sigma_m", false);
  checkGain(gains.sigma_I, "sigma_I", false);
  checkGain(gains.sigma_FS, "sigma_FS", false);
  checkGain(gains.sigma_FD, "sigma_FD", false);
  if (!std::isfinite(gains.m_nominal) || !std::isfinite(gains.I_nominal)) {
    throw std::invalid_argument("m_nominal and I_nominal must be finite");
  }
  nominal_.m = gains.m_nominal;
  nominal_.I = gains.I_nominal;
  setBox(nominal_.theta_FS, gains.theta_FS_nominal, 0.0, "theta_FS_nominal");
  setBox(nominal_.theta_FD, gains.theta_FD_nominal, 0.0, "theta_FD_nominal");
  if (!nominal_.theta_FS.allFinite() || !nominal_.theta_FD.allFinite()) {
    throw std::invalid_argument("theta_FS_nominal and theta_FD_nominal must be finite");
  }
  if (gains.composite_friction && !gains.composite) {
    throw std::invalid_argument("composite_friction needs composite = true");
  }
  if (gains.composite_least_squares && !gains.composite_friction) {
    throw std::invalid_argument(
        "composite_gain = \"least_squares\" needs composite = true and composite_friction = true");
  }
  checkGain(gains.composite_forgetting, "composite_forgetting", false);
  if (gains.composite_least_squares) {
    gain_start_[0] = gains.gamma_m;
    gain_start_[1] = gains.gamma_I;
    for (Eigen::Index i = 0; i < n; ++i) gain_start_.segment<8>(2 + 8 * i) = gains.Gamma_FS.row(i);
    gain_ = gain_start_.asDiagonal();
  }
  forget_share_ = -std::expm1(-gains.composite_forgetting * dt);
  if (gains.composite) {
    if (!(gains.composite_time_constant > 0.0) || !std::isfinite(gains.composite_time_constant)) {
      std::ostringstream msg;
      msg << "composite_time_constant must be positive and finite, got "
          << gains.composite_time_constant;
      throw std::invalid_argument(msg.str());
    }
    if (gains.composite_weight.size() != 0) {
      checkGain(gains.composite_weight, n, "composite_weight", false);
      weight_ = gains.composite_weight;
    }
    row_weight_ = weight_;
    if (gains.composite_min_speed.size() != 0) {
      checkGain(gains.composite_min_speed, n, "composite_min_speed", false);
    }
    // Exact discretisation of the filter 1/(T_f s + 1) for a held input.
    filter_rate_ = 1.0 / gains.composite_time_constant;
    filter_gain_ = -std::expm1(-dt / gains.composite_time_constant);
  }
}

void AdaptiveController::observeAppliedTorque(const VectorCRef& tau_applied) {
  // The same input as computeTorque set, from the applied torque: under saturation the
  // prediction error then compares the model with the torque that acted.
  if (!gains_.composite || !gains_.composite_applied_input) return;
  last_input_ = tau_applied;
  if (!gains_.composite_friction) last_input_ -= last_friction_torque_;
}

void AdaptiveController::resetState() {
  estimates_ = initial_;
  filtered_momentum_.setZero();
  filtered_bias_.setZero();
  filtered_input_.setZero();
  last_input_.setZero();
  W_.setZero();
  eps_.setZero();
  filtered_xi_FS_.setZero();
  last_friction_torque_.setZero();
  sliding_time_.setZero();
  row_weight_ = weight_;
  gain_ = gain_start_.asDiagonal();  // empty unless composite_least_squares
}

void AdaptiveController::filterComposite(const VectorCRef& q, const VectorCRef& v) {
  // Slotine & Li (1989), docs/method.md §9: with p_x = H_x q' and H' = C + C^T, the
  // dynamics (1) read d/dt(H q') - C^T q' + D = tau - tau_F, linear in (m, I) by (4).
  // Through the filter F = 1/(T_f s + 1), F[d/dt p] = (p - F[p]) / T_f needs no q'':
  //   w_x = (p_x - F[p_x]) / T_f + F[-C_x^T q' + D_x],   x in {R, m, I}
  //   y = F[tau - tau^_FS] - w_R = m w_m + I w_I (+ the friction-model error)
  // tau is the previous step's torque (it acted up to now); tau^_FS its friction part.
  if (gains_.composite_min_speed.size() != 0) {
    const double memory = 3.0 * gains_.composite_time_constant;
    for (Eigen::Index i = 0; i < v.size(); ++i) {
      sliding_time_[i] =
          std::abs(v[i]) < gains_.composite_min_speed[i] ? 0.0 : sliding_time_[i] + dt_;
      row_weight_[i] = sliding_time_[i] >= memory ? weight_[i] : 0.0;
    }
  }
  computePayloadTerms(*robot_, terms_workspace_, q, v, terms_);
  momentum_.col(0).noalias() = terms_.H_R * v;
  momentum_.col(1).noalias() = terms_.H_m * v;
  momentum_.col(2).noalias() = terms_.H_I * v;
  bias_.col(0).noalias() = terms_.C_R.transpose() * v;
  bias_.col(1).noalias() = terms_.C_m.transpose() * v;
  bias_.col(2).noalias() = terms_.C_I.transpose() * v;
  bias_.col(0) = terms_.D_R - bias_.col(0);
  bias_.col(1) = terms_.D_m - bias_.col(1);
  bias_.col(2) = -bias_.col(2);
  filtered_momentum_ += filter_gain_ * (momentum_ - filtered_momentum_);
  filtered_bias_ += filter_gain_ * (bias_ - filtered_bias_);
  filtered_input_ += filter_gain_ * (last_input_ - filtered_input_);
  // Columns R, m, I of w; W = (w_m, w_I); y = F[u] - w_R; eps = W (m^, I^) - y.
  momentum_ = filter_rate_ * (momentum_ - filtered_momentum_) + filtered_bias_;
  W_ = momentum_.rightCols<2>();
  eps_ = estimates_.m * W_.col(0) + estimates_.I * W_.col(1) - (filtered_input_ - momentum_.col(0));
  if (gains_.composite_friction) {
    // y = F[tau] - w_R = W (m, I) + F[xi_FS] theta_FS per joint, xi_FS at the velocity the
    // law's friction regressor sees (q_d' with "desired": a differentiated q' is noisiest at
    // the reversals, where xi_FS switches; docs/method.md §9.5).
    filtered_xi_FS_ += filter_gain_ * (xi_FS_ - filtered_xi_FS_);
    for (Eigen::Index i = 0; i < eps_.size(); ++i) {
      eps_[i] += filtered_xi_FS_.row(i).dot(estimates_.theta_FS.row(i));
    }
  }
}

void AdaptiveController::computeTorque(double /*t*/, const VectorCRef& q, const VectorCRef& v,
                                       const VectorCRef& q_d, const VectorCRef& v_d,
                                       const VectorCRef& a_d, VectorRef tau) {
  error_.compute(gains_.Lambda, q, v, q_d, v_d, a_d);
  // include_C_I = false: the paper's Y_I = H_I ar, without the Jw' vr term.
  computePayloadRegressors(*robot_, workspace_, q, v, error_.vr, error_.ar, regressors_,
                           gains_.include_C_I);
  // Desired compensation (Sadegh & Horowitz 1990): Y_m, Y_I on (q_d, q_d', q_d', q_d'').
  const bool desired_regressor = gains_.regressor == Regressor::kDesired;
  law_regressors_ = &regressors_;
  if (desired_regressor) {
    computePayloadRegressors(*robot_, workspace_, q_d, v_d, v_d, a_d, desired_regressors_,
                             gains_.include_C_I);
    law_regressors_ = &desired_regressors_;
  }
  // The friction regressors (12)-(13) and (6), at the measured or the desired velocity.
  const bool desired =
      desired_regressor || gains_.friction_velocity == FrictionVelocity::kDesired;
  for (Eigen::Index i = 0; i < friction_speed_.size(); ++i) {
    friction_speed_[i] = desired ? v_d[i] : v[i];
    const DirectionalPair v_sw{gains_.v_sw_positive[i], gains_.v_sw_negative[i]};
    const FrictionRegressor xi = xiFS(friction_speed_[i], v_sw);
    xi_FS_.row(i) = Eigen::Map<const Eigen::Matrix<double, 1, 8>>(xi.data());
  }

  // (18) first, then (17) with the updated estimates: see the header on the discretization.
  if (gains_.composite) filterComposite(q, v);
  adapt();
  // (17), docs/method.md §5.
  const PayloadRegressors& Y = *law_regressors_;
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
    if (gains_.composite) {
      last_input_[i] = gains_.composite_friction ? tau[i] : tau[i] - tau_FS;
      last_friction_torque_[i] = tau_FS;
    }
  }
  S_ = error_.S;
}

void AdaptiveController::adapt() {
  // (18), docs/method.md §6, integrated over dt; then the modifications of §9.
  const bool robust = gains_.adaptation == Adaptation::kRobust;
  const bool has_dead_zone = gains_.dead_zone.size() != 0;
  for (Eigen::Index i = 0; i < adaptation_S_.size(); ++i) {
    const double S = error_.S[i];
    // Dead zone S_delta = S - delta sat(S/delta): "robust" uses delta = Phi.
    const double delta = robust ? gains_.Phi[i] : (has_dead_zone ? gains_.dead_zone[i] : 0.0);
    adaptation_S_[i] = delta > 0.0 ? S - delta * sat(S / delta) : S;
  }
  if (gains_.composite_least_squares) {
    adaptLeastSquares();
    return;
  }
  const PayloadRegressors& Y = *law_regressors_;
  const bool sigma = gains_.leakage == Leakage::kSigma;
  const bool leak = gains_.leakage != Leakage::kNone;
  // Leakage uses the estimates of step k: sigma (x^ - x_0), scaled by |S_delta| for e-mod.
  const double payload_scale = sigma ? 1.0 : adaptation_S_.norm();
  const double leak_m = leak ? gains_.sigma_m * payload_scale * (estimates_.m - nominal_.m) : 0.0;
  const double leak_I = leak ? gains_.sigma_I * payload_scale * (estimates_.I - nominal_.I) : 0.0;
  const double m_k = estimates_.m, I_k = estimates_.I;
  // composite_friction: the composite term on (m, I, theta_FS) together, after the rest.
  const bool payload_composite = gains_.composite && !gains_.composite_friction;
  if (gains_.composite_friction) theta_FS_k_ = estimates_.theta_FS;

  estimates_.m -= dt_ * gains_.gamma_m * adaptation_S_.dot(Y.Y_m);
  estimates_.I -= dt_ * gains_.gamma_I * adaptation_S_.dot(Y.Y_I);
  if (payload_composite) {
    // Slotine & Li (1989): -gamma W^T R eps, eps computed from the estimates of step k.
    estimates_.m -= dt_ * gains_.gamma_m * W_.col(0).dot(row_weight_.cwiseProduct(eps_));
    estimates_.I -= dt_ * gains_.gamma_I * W_.col(1).dot(row_weight_.cwiseProduct(eps_));
  }
  if (leak) {
    estimates_.m -= dt_ * gains_.gamma_m * leak_m;
    estimates_.I -= dt_ * gains_.gamma_I * leak_I;
  }
  if (payload_composite && gains_.composite_implicit) {
    // Backward Euler in the prediction error, eps_{k+1} = eps_k + W (x^+ - x^_k):
    // (1 + dt Gamma G) x^+ = x^_explicit + dt Gamma G x^_k, G = W^T R W (2 x 2, PSD), so the
    // determinant is >= 1 and the step contracts eps for any gain.
    const double a = W_.col(0).dot(row_weight_.cwiseProduct(W_.col(0)));
    const double b = W_.col(0).dot(row_weight_.cwiseProduct(W_.col(1)));
    const double c = W_.col(1).dot(row_weight_.cwiseProduct(W_.col(1)));
    const double gm = dt_ * gains_.gamma_m, gI = dt_ * gains_.gamma_I;
    const double rhs_m = estimates_.m + gm * (a * m_k + b * I_k);
    const double rhs_I = estimates_.I + gI * (b * m_k + c * I_k);
    const double M00 = 1.0 + gm * a, M01 = gm * b, M10 = gI * b, M11 = 1.0 + gI * c;
    const double det = M00 * M11 - M01 * M10;
    estimates_.m = (M11 * rhs_m - M01 * rhs_I) / det;
    estimates_.I = (M00 * rhs_I - M10 * rhs_m) / det;
  }
  for (Eigen::Index i = 0; i < adaptation_S_.size(); ++i) {
    const double S = adaptation_S_[i];
    const double scale = sigma ? 1.0 : std::abs(S);
    Eigen::Matrix<double, 1, 8> leak_FS = Eigen::Matrix<double, 1, 8>::Zero();
    if (leak) {
      leak_FS = (dt_ * gains_.sigma_FS * scale) *
                gains_.Gamma_FS.row(i).cwiseProduct(estimates_.theta_FS.row(i) -
                                                    nominal_.theta_FS.row(i));
    }
    estimates_.theta_FS.row(i) -=
        (dt_ * S) * gains_.Gamma_FS.row(i).cwiseProduct(xi_FS_.row(i));
    if (leak) estimates_.theta_FS.row(i) -= leak_FS;
    adaptDynamicFriction(i, leak, sigma);
  }
  if (gains_.composite_friction) compositeWithFriction(m_k, I_k);
  if (has_box_) project();
}

void AdaptiveController::adaptDynamicFriction(Eigen::Index i, bool leak, bool sigma) {
  // (18) for theta^_FD,i (sign-definite), and its leakage on the step's start value.
  const double S = adaptation_S_[i];
  Eigen::Matrix<double, 1, 2> leak_FD = Eigen::Matrix<double, 1, 2>::Zero();
  if (leak) {
    leak_FD = (dt_ * gains_.sigma_FD * (sigma ? 1.0 : std::abs(S))) *
              gains_.Gamma_FD.row(i).cwiseProduct(estimates_.theta_FD.row(i) -
                                                  nominal_.theta_FD.row(i));
  }
  estimates_.theta_FD(i, 0) += dt_ * gains_.Gamma_FD(i, 0) * std::abs(S);
  estimates_.theta_FD(i, 1) +=
      dt_ * gains_.Gamma_FD(i, 1) * std::abs(friction_speed_[i]) * std::abs(S);
  if (leak) estimates_.theta_FD.row(i) -= leak_FD;
}

void AdaptiveController::scatterLinear(const VectorCRef& x) {
  const Eigen::Index n = estimates_.theta_FS.rows();
  estimates_.m = x[0];
  estimates_.I = x[1];
  Eigen::Map<Vector>(estimates_.theta_FS.data(), 8 * n) = x.segment(2, 8 * n);
}

void AdaptiveController::adaptLeastSquares() {
  // Slotine & Li (1989) with the least-squares gain P on x = (m, I, theta_FS), docs/method.md
  // §9.5; theta_FD keeps its diagonal law. Over one step: the tracking term x -= dt P g, the
  // leakage (diagonal gains, as without P), then the prediction error of all joints' rows
  // as one recursive-least-squares update with weights r_i dt, which is the backward-Euler
  // step of -P X^T R eps (it never overshoots), then the forgetting and the projection.
  const Eigen::Index n = adaptation_S_.size();
  const PayloadRegressors& Y = *law_regressors_;
  const bool sigma = gains_.leakage == Leakage::kSigma;
  const bool leak = gains_.leakage != Leakage::kNone;
  flattenLinear(estimates_, linear_);
  linear_k_ = linear_;
  gradient_[0] = adaptation_S_.dot(Y.Y_m);
  gradient_[1] = adaptation_S_.dot(Y.Y_I);
  for (Eigen::Index i = 0; i < n; ++i) {
    gradient_.segment<8>(2 + 8 * i) = adaptation_S_[i] * xi_FS_.row(i).transpose();
  }
  linear_.noalias() -= dt_ * (gain_ * gradient_);
  if (leak) {  // -sigma gamma (x_k - x_0), scaled by |S_delta| (e-modification)
    const double payload_scale = sigma ? 1.0 : adaptation_S_.norm();
    linear_[0] -= dt_ * gains_.gamma_m * gains_.sigma_m * payload_scale * (linear_k_[0] - nominal_.m);
    linear_[1] -= dt_ * gains_.gamma_I * gains_.sigma_I * payload_scale * (linear_k_[1] - nominal_.I);
    for (Eigen::Index i = 0; i < n; ++i) {
      const double scale = sigma ? 1.0 : std::abs(adaptation_S_[i]);
      linear_.segment<8>(2 + 8 * i) -=
          (dt_ * gains_.sigma_FS * scale) *
          gains_.Gamma_FS.row(i).transpose().cwiseProduct(
              linear_k_.segment<8>(2 + 8 * i) - nominal_.theta_FS.row(i).transpose());
    }
  }
  for (Eigen::Index i = 0; i < n; ++i) adaptDynamicFriction(i, leak, sigma);
  // The prediction error as one recursive-least-squares update of all joints' rows
  // X_i = (w_i, 0.., phi_i at joint i's block, ..0), weight r_i dt, at the current x:
  //   e = eps + X (x - x_k),  U = P X^T,  S = diag(1 / (r_i dt)) + X U = L L^T,
  //   x -= U S^-1 e,  P -= U S^-1 U^T = V V^T with V^T = L^-1 U^T (exactly symmetric).
  // A gated row (r_i = 0) is left out: its U column is 0 and its S row the identity's.
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Index block = 2 + 8 * i;
    const auto phi = filtered_xi_FS_.row(i);
    if (!(row_weight_[i] > 0.0)) {
      rows_gain_.col(i).setZero();
      innovation_[i] = 0.0;
      continue;
    }
    rows_gain_.col(i).noalias() = gain_.col(0) * W_(i, 0) + gain_.col(1) * W_(i, 1);
    rows_gain_.col(i).noalias() += gain_.middleCols<8>(block) * phi.transpose();
    innovation_[i] = eps_[i] + W_(i, 0) * (linear_[0] - linear_k_[0]) +
                     W_(i, 1) * (linear_[1] - linear_k_[1]) +
                     phi.dot((linear_.segment<8>(block) - linear_k_.segment<8>(block)).transpose());
  }
  for (Eigen::Index j = 0; j < n; ++j) {
    const Eigen::Index block = 2 + 8 * j;
    const auto phi = filtered_xi_FS_.row(j);
    const bool gated = !(row_weight_[j] > 0.0);
    for (Eigen::Index i = j; i < n; ++i) {  // S = X U, lower triangle
      innovation_cov_(i, j) =
          gated ? 0.0
                : W_(j, 0) * rows_gain_(0, i) + W_(j, 1) * rows_gain_(1, i) +
                      phi.dot(rows_gain_.col(i).segment<8>(block).transpose());
    }
    innovation_cov_(j, j) += row_weight_[j] > 0.0 ? 1.0 / (row_weight_[j] * dt_) : 1.0;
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
  // P -= V V^T, one column at a time (a gemv); the forgetting below scales the same pass.
  const double keep = 1.0 - forget_share_;
  for (Eigen::Index c = 0; c < gain_.cols(); ++c) {
    for (Eigen::Index k = 0; k < n; ++k) row_of_v_[k] = rows_gain_(c, k);
    gain_.col(c).noalias() -= rows_gain_ * row_of_v_;
    if (forget_share_ > 0.0) gain_.col(c) *= keep;
  }
  // Forgetting toward the start: P += (1 - exp(-lambda_0 dt)) (P_0 - P) (its scaling is in
  // the pass above), so that P stays between 0 and P_0 and recovers in the directions the
  // data stop exciting (after a payload event); V' <= 0 holds since P <= P_0 (§9.5).
  if (forget_share_ > 0.0) gain_.diagonal() += forget_share_ * gain_start_;
  // Projection in P^-1's metric: onto a violated face x_j = b, x -= P e_j (x_j - b) / P_jj,
  // which does not increase the P^-1 distance to any point inside that face's half-space
  // (the truth). Two sweeps over the faces, then the clip of project() for what is left.
  if (has_box_) {
    for (int sweep = 0; sweep < 2; ++sweep) {
      for (Eigen::Index j = 0; j < linear_.size(); ++j) {
        const double lo = linear_lower_[j], hi = linear_upper_[j];
        const double excess = linear_[j] > hi ? linear_[j] - hi
                              : linear_[j] < lo ? linear_[j] - lo : 0.0;
        if (excess == 0.0 || !(gain_(j, j) > 0.0)) continue;
        linear_ -= gain_.col(j) * (excess / gain_(j, j));
      }
    }
  }
  scatterLinear(linear_);
  if (has_box_) project();
}

void AdaptiveController::compositeWithFriction(double m_k, double I_k) {
  // Slotine & Li (1989) on x = (m, I, theta_FS): x^' gets -Gamma W_x^T R eps, with
  // eps_i = w_i (m^, I^) + phi_i theta^_FS,i - y_i and phi_i = F[xi_FS,i] (docs/method.md §9.5).
  // The estimates hold x~, the step without this term; x_k is the step's start.
  const double gm = dt_ * gains_.gamma_m, gI = dt_ * gains_.gamma_I;
  const Eigen::Index n = eps_.size();
  if (!gains_.composite_implicit) {
    for (Eigen::Index i = 0; i < n; ++i) {
      const double e = row_weight_[i] * eps_[i];
      estimates_.m -= gm * W_(i, 0) * e;
      estimates_.I -= gI * W_(i, 1) * e;
      estimates_.theta_FS.row(i) -=
          (dt_ * e) * gains_.Gamma_FS.row(i).cwiseProduct(filtered_xi_FS_.row(i));
    }
    return;
  }
  // Backward Euler, eps taken at x^+. Substituting theta^+_FS,i = theta~_FS,i - dt r_i e_i
  // Gamma_FS,i phi_i makes e_i = eps_i(x^+) affine in p^+ = (m^+, I^+):
  //   (1 + c_i) e_i = b_i + w_i (p^+ - p_k),  c_i = dt r_i phi_i^T Gamma_FS,i phi_i >= 0,
  //   b_i = eps_i + phi_i (theta~_FS,i - theta_FS,k,i),
  // and p^+ solves (1 + dt Gamma_p G') p^+ = p~ - dt Gamma_p sum_i r'_i w_i^T (b_i - w_i p_k),
  // G' = sum_i r'_i w_i^T w_i with r'_i = r_i / (1 + c_i): a 2 x 2 system of determinant >= 1.
  double a = 0.0, b = 0.0, c = 0.0, pull_m = 0.0, pull_I = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto phi = filtered_xi_FS_.row(i);
    composite_damping_[i] =
        dt_ * row_weight_[i] * gains_.Gamma_FS.row(i).cwiseProduct(phi).dot(phi);
    composite_offset_[i] =
        eps_[i] + phi.dot(estimates_.theta_FS.row(i) - theta_FS_k_.row(i));
    const double r = row_weight_[i] / (1.0 + composite_damping_[i]);
    const double w0 = W_(i, 0), w1 = W_(i, 1);
    a += r * w0 * w0;
    b += r * w0 * w1;
    c += r * w1 * w1;
    const double offset = composite_offset_[i] - w0 * m_k - w1 * I_k;
    pull_m += r * w0 * offset;
    pull_I += r * w1 * offset;
  }
  const double rhs_m = estimates_.m - gm * pull_m, rhs_I = estimates_.I - gI * pull_I;
  const double M00 = 1.0 + gm * a, M01 = gm * b, M10 = gI * b, M11 = 1.0 + gI * c;
  const double det = M00 * M11 - M01 * M10;
  estimates_.m = (M11 * rhs_m - M01 * rhs_I) / det;
  estimates_.I = (M00 * rhs_I - M10 * rhs_m) / det;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double e = (composite_offset_[i] + W_(i, 0) * (estimates_.m - m_k) +
                      W_(i, 1) * (estimates_.I - I_k)) /
                     (1.0 + composite_damping_[i]);
    estimates_.theta_FS.row(i) -= (dt_ * row_weight_[i] * e) *
        gains_.Gamma_FS.row(i).cwiseProduct(filtered_xi_FS_.row(i));
  }
}

void AdaptiveController::project() {
  // Component-wise projection onto the box (docs/method.md §9). With diagonal gains, the
  // clip of an Euler step at a face is the projection of the derivative's component that
  // points out of the box; for a truth inside the box it can only shrink |x~_j|, so V'
  // never exceeds the unprojected law's. Infinite faces leave the paper's law bit-for-bit.
  estimates_.m = std::clamp(estimates_.m, lower_.m, upper_.m);
  estimates_.I = std::clamp(estimates_.I, lower_.I, upper_.I);
  estimates_.theta_FS =
      estimates_.theta_FS.cwiseMax(lower_.theta_FS).cwiseMin(upper_.theta_FS);
  estimates_.theta_FD =
      estimates_.theta_FD.cwiseMax(lower_.theta_FD).cwiseMin(upper_.theta_FD);
}

double AdaptiveController::parameterLyapunov(const AdaptiveEstimates& truth) const {
  check::estimateRows(truth.theta_FS.rows(), truth.theta_FD.rows(), nv(), "truth");
  auto term = [](double error, double gain) { return gain > 0.0 ? error * error / (2 * gain) : 0.0; };
  double V = 0.0;
  if (gains_.composite_least_squares) {
    // 1/2 x~^T P^-1 x~ on the adapted entries of x = (m, I, theta_FS) (those with P_0 > 0;
    // a frozen entry's row and column of P stay 0, so P + 1 there leaves them out).
    flattenLinear(truth, lyapunov_error_);
    flattenLinear(estimates_, lyapunov_solved_);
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
    V = 0.5 * lyapunov_error_.dot(lyapunov_solved_);
  } else {
    V = term(truth.m - estimates_.m, gains_.gamma_m) + term(truth.I - estimates_.I, gains_.gamma_I);
  }
  for (Eigen::Index i = 0; i < estimates_.theta_FS.rows(); ++i) {
    if (!gains_.composite_least_squares) {  // else theta_FS is in the P^-1 term above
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

}  // namespace apfc
