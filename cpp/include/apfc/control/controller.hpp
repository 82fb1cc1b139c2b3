// The interface shared by the paper's controllers (docs/method.md §7).
//
// A controller is a description (gains, options, robot), fixed at construction, and a
// state (integrators, estimates) that `step` advances. `step` allocates nothing, so a
// real-time loop can call it.
#pragma once

#include "apfc/control/adaptation/estimates.hpp"
#include "apfc/types.hpp"

namespace apfc {

enum class StepStatus {
  kOk = 0,
  // q or v held a NaN or an infinity. The controller returned its last valid torque
  // (zero before the first valid step) and left its state (integrators, estimates)
  // untouched.
  kNonFiniteMeasurement = 1,
  // q_d, q_d' or q_d'' held a NaN or an infinity: the same policy (last valid torque, state
  // untouched).
  kNonFiniteReference = 2,
  // A finite entry of q, v, q_d, q_d' or q_d'' beyond +-kMaxStepInput (apfc/checks.hpp):
  // the same policy. One wild sample (v = 1e308) would overflow the estimates for good.
  kInputOutOfRange = 3,
  // The law computed a non-finite torque from finite inputs (gains so large that a product
  // overflows): the last valid torque is returned instead, but the controller's state has
  // already been updated and may be non-finite; reset it.
  kNonFiniteTorque = 4,
};

// What a law reports about its state, beyond tau and S, for the closed loop's logs
// (Controller::diagnose). A quantity another law reports goes here, as a field.
struct Diagnostics {
  // The estimation-error part of the Lyapunov function (19) against the true parameters
  // (docs/method.md §6, §9.5): the closed loop logs V = 1/2 S^T H S + V_parameters.
  double V_parameters = 0.0;
};

// True when every entry of q and v is finite.
bool allFinite(const VectorCRef& q, const VectorCRef& v);
// The status of a step's input, before the law runs: kOk, or why it is refused (a
// non-finite measurement first, then a non-finite reference, then one out of range).
StepStatus stepInputStatus(const VectorCRef& q, const VectorCRef& v, const VectorCRef& q_d,
                           const VectorCRef& v_d, const VectorCRef& a_d);

class Controller {
 public:
  virtual ~Controller() = default;

  virtual int nv() const = 0;
  // Back to the initial state (integrators, estimates).
  void reset() {
    last_tau_.setZero();
    resetState();
  }
  // tau for the measured state (q, v) and the reference sample (q_d, v_d, a_d) at time t.
  // Sizes are those of nv(); the caller checks them once, before the loop. The policy for
  // a non-finite or out-of-range input is here, the same for every controller (see
  // StepStatus); step never throws.
  StepStatus step(double t, const VectorCRef& q, const VectorCRef& v, const VectorCRef& q_d,
                  const VectorCRef& v_d, const VectorCRef& a_d, VectorRef tau) {
    const StepStatus input = stepInputStatus(q, v, q_d, v_d, a_d);
    if (input != StepStatus::kOk) {
      tau = last_tau_;
      return input;
    }
    computeTorque(t, q, v, q_d, v_d, a_d, tau);
    if (!tau.allFinite()) {
      tau = last_tau_;
      return StepStatus::kNonFiniteTorque;
    }
    last_tau_ = tau;
    return StepStatus::kOk;
  }
  // The sliding variable S = e' + Lambda e of the last valid step (docs/method.md (15)).
  const Vector& S() const { return S_; }
  // The torque the actuators applied for this step's command (after their limits): the
  // closed loop reports it after each step, for laws that learn from the input.
  virtual void observeAppliedTorque(const VectorCRef& /*tau_applied*/) {}
  // The payload changed now (a grasp or a release that the robot program commands): the
  // time of the change, not the new payload. Nothing by default; allocates nothing.
  virtual void payloadChanged() {}
  // Adapted parameters, flattened, for logs (none by default).
  virtual int numEstimates() const { return 0; }
  virtual void writeEstimates(VectorRef /*out*/) const {}
  // Fills `out` at the current state, for the true parameters `truth` (which the closed
  // loop keeps up to date through the payload events); false, and `out` untouched, for a
  // controller with nothing to report (no estimates). Allocates nothing.
  virtual bool diagnose(const AdaptiveEstimates& /*truth*/, Diagnostics& /*out*/) const {
    return false;
  }

 protected:
  explicit Controller(int nv) : S_(Vector::Zero(nv)), last_tau_(Vector::Zero(nv)) {}
  // The control law proper, for a finite measurement; it also sets S_.
  virtual void computeTorque(double t, const VectorCRef& q, const VectorCRef& v,
                             const VectorCRef& q_d, const VectorCRef& v_d, const VectorCRef& a_d,
                             VectorRef tau) = 0;
  // Resets the controller's own state (integrators, estimates).
  virtual void resetState() {}
  Vector S_;

 private:
  Vector last_tau_;
};

// The tracking-error quantities of docs/method.md §4, in preallocated storage:
//   e = q - q_d,  S = e' + Lambda e,  qr' = q_d' - Lambda e,  qr'' = q_d'' - Lambda e'.
struct TrackingError {
  explicit TrackingError(int nv);
  void compute(const Vector& Lambda, const VectorCRef& q, const VectorCRef& v,
               const VectorCRef& q_d, const VectorCRef& v_d, const VectorCRef& a_d);
  Vector e, e_dot, S, vr, ar;
};

// Throws std::invalid_argument naming `what` unless x has n entries, each finite and
// > 0 (strict) or >= 0.
void checkGain(const Vector& x, Eigen::Index n, const char* what, bool strictly_positive);
void checkGain(double x, const char* what, bool strictly_positive);

}  // namespace apfc
