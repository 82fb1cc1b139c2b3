#include "apfc/control/adaptation/composite_filter.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "apfc/control/controller.hpp"
#include "apfc/model/payload_momentum.hpp"

namespace apfc {

CompositeFilter::CompositeFilter(std::shared_ptr<const RobotModel> robot,
                                 const CompositeOptions& options, double dt)
    : robot_(std::move(robot)),
      options_(options),
      dt_(dt),
      momentum_(Matrix::Zero(robot_->nv(), 3)),
      bias_(Matrix::Zero(robot_->nv(), 3)),
      W_(Matrix::Zero(robot_->nv(), 2)),
      measured_states_(robot_->nv(), 3),
      filtered_input_(Vector::Zero(robot_->nv())),
      last_input_(Vector::Zero(robot_->nv())),
      eps_(Vector::Zero(robot_->nv())),
      filtered_xi_FS_(FrictionRows::Zero(robot_->nv(), 8)),
      previous_xi_FS_(FrictionRows::Zero(robot_->nv(), 8)),
      smoothed_input_(Vector::Zero(robot_->nv())),
      staged_input_(Vector::Zero(robot_->nv())),
      smoothed_xi_FS_(FrictionRows::Zero(robot_->nv(), 8)),
      staged_xi_FS_(FrictionRows::Zero(robot_->nv(), 8)),
      Z_(Matrix::Zero(robot_->nv(), 2)),
      desired_bias_(Matrix::Zero(robot_->nv(), 2)),
      instrument_states_(robot_->nv(), 2),
      last_friction_torque_(Vector::Zero(robot_->nv())),
      weight_(Vector::Ones(robot_->nv())),
      sliding_time_(Vector::Zero(robot_->nv())),
      row_weight_(Vector::Ones(robot_->nv())) {
  if (!options.composite) return;
  const Eigen::Index n = robot_->nv();
  const double T_f = options.composite_time_constant;
  if (!(T_f > 0.0) || !std::isfinite(T_f)) {
    std::ostringstream msg;
    msg << "composite_time_constant must be positive and finite, got " << T_f;
    throw std::invalid_argument(msg.str());
  }
  if (options.composite_weight.size() != 0) {
    checkGain(options.composite_weight, n, "composite_weight", false);
    weight_ = options.composite_weight;
  }
  row_weight_ = weight_;
  if (options.composite_min_speed.size() != 0 || options.composite_event_gate)
    checkGain(options.composite_gate_memory, "composite_gate_memory", true);
  if (options.composite_min_speed.size() != 0)
    checkGain(options.composite_min_speed, n, "composite_min_speed", false);
  // Exact discretisation of the filter 1/(T_f s + 1) for a held input.
  filter_rate_ = 1.0 / T_f;
  filter_gain_ = -std::expm1(-dt / T_f);
  // Exact for an input linear between the samples (first-order hold): y_k = y_(k-1) +
  // g (u_(k-1) - y_(k-1)) + r (u_k - u_(k-1)), r = 1 - (T_f/dt) g (docs/method.md (9.3a)).
  // The second stage always ramps its input; the first with composite_signal_hold.
  stage_ramp_gain_ = 1.0 - (T_f / dt) * filter_gain_;
  if (options.composite_signal_hold == CompositeHold::kFirstOrder) ramp_gain_ = stage_ramp_gain_;
  second_order_ = options.composite_filter == CompositeFilterOrder::kSecondOrder;
}

CompositeFilter::RegressorStates::RegressorStates(Eigen::Index nv, Eigen::Index columns)
    : filtered_momentum(Matrix::Zero(nv, columns)),
      filtered_bias(Matrix::Zero(nv, columns)),
      previous_momentum(Matrix::Zero(nv, columns)),
      previous_bias(Matrix::Zero(nv, columns)),
      smoothed_momentum(Matrix::Zero(nv, columns)),
      smoothed_bias(Matrix::Zero(nv, columns)),
      staged_momentum(Matrix::Zero(nv, columns)),
      staged_bias(Matrix::Zero(nv, columns)) {}

void CompositeFilter::RegressorStates::setZero() {
  for (Matrix* state : {&filtered_momentum, &filtered_bias, &previous_momentum, &previous_bias,
                        &smoothed_momentum, &smoothed_bias, &staged_momentum, &staged_bias}) {
    state->setZero();
  }
}

void CompositeFilter::observeApplied(const VectorCRef& tau_applied) {
  // The same input as recordTorque set, from the applied torque: under saturation the
  // prediction error then compares the model with the torque that acted.
  if (!options_.composite || options_.composite_input != CompositeInput::kApplied) return;
  last_input_ = tau_applied;
  if (!options_.composite_friction) last_input_ -= last_friction_torque_;
}

void CompositeFilter::reset() {
  measured_states_.setZero();
  instrument_states_.setZero();
  filtered_input_.setZero();
  last_input_.setZero();
  W_.setZero();
  Z_.setZero();
  desired_bias_.setZero();
  previous_xi_FS_.setZero();
  has_previous_ = false;
  instrument_has_previous_ = false;
  eps_.setZero();
  filtered_xi_FS_.setZero();
  smoothed_input_.setZero();
  staged_input_.setZero();
  smoothed_xi_FS_.setZero();
  staged_xi_FS_.setZero();
  last_friction_torque_.setZero();
  sliding_time_.setZero();
  row_weight_ = weight_;
  since_event_ = std::numeric_limits<double>::infinity();
}

template <typename Signal>
void CompositeFilter::filterSignal(Signal& filtered, const Signal& now, Signal& previous,
                                   bool has_previous) const {
  if (ramp_gain_ != 0.0 && has_previous) {  // linear from the last sample ((9.3a))
    filtered += filter_gain_ * (previous - filtered) + ramp_gain_ * (now - previous);
  } else {  // held at this sample
    filtered += filter_gain_ * (now - filtered);
  }
  if (ramp_gain_ != 0.0) previous = now;
}

template <typename Signal>
void CompositeFilter::smoothSignal(Signal& smoothed, const Signal& now, Signal& previous,
                                   bool has_previous) const {
  if (has_previous) {
    smoothed += filter_gain_ * (previous - smoothed) + stage_ramp_gain_ * (now - previous);
  } else {
    smoothed += filter_gain_ * (now - smoothed);
  }
  previous = now;
}

void CompositeFilter::update(DynamicsWorkspace& measured, const VectorCRef& v,
                             const FrictionRows& xi_FS, const AdaptiveEstimates& x) {
  if (options_.composite_min_speed.size() != 0) {
    // Data selection (docs/method.md §9.5): a row counts once the filter's memory
    // (composite_gate_memory T_f) holds no reversal of its joint.
    const double memory = options_.composite_gate_memory * options_.composite_time_constant;
    for (Eigen::Index i = 0; i < v.size(); ++i) {
      sliding_time_[i] =
          std::abs(v[i]) < options_.composite_min_speed[i] ? 0.0 : sliding_time_[i] + dt_;
      row_weight_[i] = sliding_time_[i] >= memory ? weight_[i] : 0.0;
    }
  }
  if (options_.composite_event_gate) {
    // Event gate: no row while the filter's memory holds the reported payload change.
    const double memory = options_.composite_gate_memory * options_.composite_time_constant;
    if (since_event_ < memory) {
      row_weight_.setZero();
    } else if (options_.composite_min_speed.size() == 0) {
      row_weight_ = weight_;
    }
    since_event_ += dt_;
  }
  // H_x v and D_x - C_x^T v, x = R, m, I, from the measured pass (O(n), no matrix), then
  // columns R, m, I of w; W = (w_m, w_I); y = F[u] - w_R; eps = W (m^, I^) - y.
  computePayloadMomentum(*robot_, measured, v, momentum_, bias_);
  filterRegressor(measured_states_, momentum_, bias_, has_previous_);
  filtered_input_ += filter_gain_ * (last_input_ - filtered_input_);
  if (second_order_) smoothSignal(smoothed_input_, filtered_input_, staged_input_, has_previous_);
  W_ = momentum_.rightCols<2>();
  const Vector& input = second_order_ ? smoothed_input_ : filtered_input_;
  eps_ = x.m * W_.col(0) + x.I * W_.col(1) - (input - momentum_.col(0));
  if (options_.composite_friction) {
    // y = F[tau] - w_R = W (m, I) + F[xi_FS] theta_FS per joint, xi_FS at the velocity the
    // law's friction regressor sees (q_d' with "desired": a differentiated q' is noisiest at
    // the reversals, where xi_FS switches; docs/method.md §9.5).
    filterSignal(filtered_xi_FS_, xi_FS, previous_xi_FS_, has_previous_);
    if (second_order_) {
      smoothSignal(smoothed_xi_FS_, filtered_xi_FS_, staged_xi_FS_, has_previous_);
    }
    const FrictionRows& phi = second_order_ ? smoothed_xi_FS_ : filtered_xi_FS_;
    for (Eigen::Index i = 0; i < eps_.size(); ++i) {
      eps_[i] += phi.row(i).dot(x.theta_FS.row(i));
    }
  }
  has_previous_ = true;
}

void CompositeFilter::filterRegressor(RegressorStates& states, Matrix& momentum, const Matrix& bias,
                                      bool has_previous) const {
  filterSignal(states.filtered_momentum, momentum, states.previous_momentum, has_previous);
  filterSignal(states.filtered_bias, bias, states.previous_bias, has_previous);
  if (second_order_) {  // F = F1 F1: w = (F1[p] - F[p]) / T_f + F[bias] ((9.3b))
    smoothSignal(states.smoothed_momentum, states.filtered_momentum, states.staged_momentum,
                 has_previous);
    smoothSignal(states.smoothed_bias, states.filtered_bias, states.staged_bias, has_previous);
    momentum =
        filter_rate_ * (states.filtered_momentum - states.smoothed_momentum) + states.smoothed_bias;
  } else {  // w = (p - F[p]) / T_f + F[bias] ((9.3))
    momentum = filter_rate_ * (momentum - states.filtered_momentum) + states.filtered_bias;
  }
}

void CompositeFilter::updateInstrument(const DynamicsWorkspace& desired) {
  // Z = (w_m, w_I) of (9.3)/(9.3b) on (q_d, q_d'), through the same filter as W: the
  // reference carries none of the measured velocity's noise, so E[Z^T n] = 0 for the noise n
  // that W and y share, and the fixed point Z^T R eps = 0 is unbiased by it ((9.5e)).
  computePayloadColumns(*robot_, desired, Z_, desired_bias_);
  filterRegressor(instrument_states_, Z_, desired_bias_, instrument_has_previous_);
  instrument_has_previous_ = true;
}

}  // namespace apfc
