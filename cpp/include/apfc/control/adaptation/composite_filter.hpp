// The composite filter and the torque-prediction error of composite adaptation (Slotine &
// Li 1989, docs/method.md §9.3 and §9.5). With p_x = H_x q' and H' = C + C^T, the dynamics
// (1) read d/dt(H q') - C^T q' + D = tau - tau_F, linear in (m, I) by (4). Through the
// filter F = 1/(T_f s + 1), F[d/dt p] = (p - F[p]) / T_f needs no q'':
//   w_x = (p_x - F[p_x]) / T_f + F[-C_x^T q' + D_x],   x in {R, m, I}
//   y = F[tau - tau^_FS] - w_R = m w_m + I w_I (+ the friction-model error)
// and eps = W (m^, I^) - y with W = (w_m, w_I); with composite_friction, y = F[tau] - w_R
// and eps gets F[xi_FS,i] theta^_FS,i per joint. tau is the previous step's torque.
// With composite_filter = "second_order", F = F1 F1 with F1 = 1/(T_f s + 1), and
// F[d/dt p] = (F1[p] - F[p]) / T_f ((9.3b)): the measured q' enters W and y through two
// poles, not through the raw p (docs/method.md §9.5).
// With composite_regression = "instrument", Z is W's filter on (q_d, q_d'), so that the law
// solves Z^T R eps = 0, the instrumental-variable estimate; with "desired", update() reads
// the desired pass, and W, y are on (q_d, q_d') ((9.5e)).
#pragma once

#include <limits>
#include <memory>

#include "apfc/control/adaptation/estimates.hpp"
#include "apfc/control/adaptation/options.hpp"
#include "apfc/model/payload_dynamics.hpp"

namespace apfc {

class CompositeFilter {
 public:
  // Throws std::invalid_argument naming composite_time_constant, composite_weight or
  // composite_min_speed. Does nothing unless options.composite.
  CompositeFilter(std::shared_ptr<const RobotModel> robot, const CompositeOptions& options,
                  double dt);
  bool active() const { return options_.composite; }
  bool withFriction() const { return options_.composite_friction; }
  bool implicitStep() const { return options_.composite_step == CompositeStep::kImplicit; }
  bool desiredRegression() const {
    return options_.composite && options_.composite_regression == CompositeRegression::kDesired;
  }
  bool instrumented() const {
    return options_.composite && options_.composite_regression == CompositeRegression::kInstrument;
  }
  // One step at the measured (q, v): the filters, W and eps at the estimates x; xi_FS the
  // law's friction regressor rows (filtered as phi with composite_friction). `measured` is
  // the workspace of computePayloadRegressors at that (q, v), with Y_R (H_x v and C_x^T v
  // come from its pass, payload_momentum.hpp).
  void update(DynamicsWorkspace& measured, const VectorCRef& v, const FrictionRows& xi_FS,
              const AdaptiveEstimates& x);
  // composite_regression = "instrument", after update(): Z, W's filter on the desired state.
  // `desired` is the workspace of a computePayloadRegressors pass at (q_d, q_d').
  void updateInstrument(const DynamicsWorkspace& desired);
  const RobotModel& robot() const { return *robot_; }
  // The torque of this step's joint i and its friction part tau^_FS,i: the next input.
  void recordTorque(Eigen::Index i, double tau, double tau_FS) {
    last_input_[i] = options_.composite_friction ? tau : tau - tau_FS;
    last_friction_torque_[i] = tau_FS;
  }
  // A payload change the program reports: with composite_event_gate, the rows wait out the
  // filter's memory of it.
  void payloadChanged() { since_event_ = 0.0; }
  // composite_input = "applied": the input is the torque that acted.
  void observeApplied(const VectorCRef& tau_applied);
  void reset();

  const Matrix& W() const { return W_; }                                 // nv x 2: (w_m, w_I)
  const Matrix& instrument() const { return instrumented() ? Z_ : W_; }  // Z, nv x 2
  const Vector& eps() const { return eps_; }                             // nv, at the step's start
  const FrictionRows& phi() const {  // F[xi_FS], composite_friction
    return second_order_ ? smoothed_xi_FS_ : filtered_xi_FS_;
  }
  const Vector& rowWeight() const { return row_weight_; }  // R_i, or 0 while gated

 private:
  // One step of F on a state signal sampled as `now`: held at the sample, or with
  // composite_signal_hold = "first_order" linear from `previous`, which then becomes `now`.
  template <typename Signal>
  void filterSignal(Signal& filtered, const Signal& now, Signal& previous, bool has_previous) const;
  // One step of the second stage F1 on a first stage's output `now`, linear from `previous`
  // (a smooth signal: the ramp's error is O(dt^2)), which then becomes `now`.
  template <typename Signal>
  void smoothSignal(Signal& smoothed, const Signal& now, Signal& previous, bool has_previous) const;
  // The filter states of one regressor's signals H_x v and D_x - C_x^T v (a column per x):
  // the first stage and its last samples (first-order hold), the second stage and the
  // first stage's outputs of the last step (composite_filter = "second_order").
  struct RegressorStates {
    RegressorStates(Eigen::Index nv, Eigen::Index columns);
    void setZero();
    Matrix filtered_momentum, filtered_bias, previous_momentum, previous_bias;
    Matrix smoothed_momentum, smoothed_bias, staged_momentum, staged_bias;
  };
  // One step of the filter on the samples `momentum` and `bias`, after which `momentum`
  // holds w = F[d/dt p] + F[bias], column by column ((9.3), (9.3b)).
  void filterRegressor(RegressorStates& states, Matrix& momentum, const Matrix& bias,
                       bool has_previous) const;

  std::shared_ptr<const RobotModel> robot_;
  CompositeOptions options_;
  double dt_;
  double filter_gain_ = 0.0, filter_rate_ = 0.0;  // 1 - exp(-dt/T_f), 1/T_f
  // composite_signal_hold = "first_order": the weight of the step u_k - u_(k-1) of a signal
  // linear between its samples, 1 - (T_f/dt)(1 - exp(-dt/T_f)); 0 holds each sample
  double ramp_gain_ = 0.0;
  bool has_previous_ = false;     // a previous sample of the signals (after the first update)
  bool second_order_ = false;     // composite_filter = "second_order"
  double stage_ramp_gain_ = 0.0;  // the second stage's ramp weight (as ramp_gain_'s)
  // The measured signals (columns R, m, I: the samples, then w), their filter states, W;
  // the input's and xi_FS's states, as the regressor's (first stage, last samples, second
  // stage, the first stage's last outputs).
  Matrix momentum_, bias_, W_;
  RegressorStates measured_states_;
  Vector filtered_input_, last_input_, eps_;
  FrictionRows filtered_xi_FS_, previous_xi_FS_;
  Vector smoothed_input_, staged_input_;
  FrictionRows smoothed_xi_FS_, staged_xi_FS_;
  // composite_regression = "instrument": the payload's columns (m, I) on the desired state,
  // the same filter's states, and Z (the samples of H_x q_d', then w).
  Matrix Z_, desired_bias_;
  RegressorStates instrument_states_;
  bool instrument_has_previous_ = false;
  Vector last_friction_torque_;  // tau^_FS of the last step (composite_input = "applied")
  Vector weight_;                // R per joint
  Vector sliding_time_;  // per joint: time since |q'_i| last fell below composite_min_speed_i
  Vector row_weight_;    // R_i, or 0 while joint i's filtered signals hold a reversal
  // Time since the last reported payload change (composite_event_gate); infinite: none yet.
  double since_event_ = std::numeric_limits<double>::infinity();
};

}  // namespace apfc
