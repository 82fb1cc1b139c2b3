// The LuGre friction of every joint of a plant, stepped with it (docs/method.md §2). Both
// plants (PinocchioPlant, MujocoPlant) use it in the same two halves of a substep:
//   linearize(v):  each joint's end-of-step friction torque made affine in the end
//                  velocity, tau_F,i = c0_i + c1_i v1_i (LuGre::linearizeStep);
//   advance(v1):   with the end velocity known, the friction torque, the LuGre
//                  coefficients at v1 (those of the next linearize, at the same velocity)
//                  and the bristle states z advanced exactly for the frozen v1.
// Without friction models every torque and coefficient stays zero. No allocation after
// construction.
//
// Friction that drifts (docs/method.md §12, friction_drift.hpp): with a FrictionDrift set,
// endSubstep (the plant calls it at the end of every substep, after the step's own
// advance or reset) steps each joint's temperature and the clock, applies the events that
// are due and the parameters' scales (12.4). Without one, endSubstep does nothing and the
// friction is bit for bit the constant one.
#pragma once

#include <vector>

#include "apfc/friction/friction_drift.hpp"
#include "apfc/friction/lugre.hpp"
#include "apfc/types.hpp"

namespace apfc {

class JointFriction {
 public:
  // One LuGre per joint (nv of them), or none for a frictionless plant; h is the substep.
  // Throws std::invalid_argument for any other number of models.
  JointFriction(std::vector<LuGre> joints, int nv, double h);

  bool empty() const { return joints_.empty(); }

  // A new state: the bristle states z and the velocities v (both nv). Sets z and the
  // friction torque there; the next linearize computes its coefficients afresh. Keeps the
  // partials there too (LuGre::local, whose torque is the one set): the next evaluate at
  // this same state, the next Rosenbrock step's first stage, reads them.
  void reset(const VectorCRef& z, const VectorCRef& v);
  // The start of a substep at the velocities v: fills c0() and c1().
  void linearize(const VectorCRef& v);
  // The end of the substep, at the end velocities v1.
  void advance(const VectorCRef& v1);

  // The continuous-time friction of every joint at (z, v), for the Rosenbrock plant step
  // (docs/method.md §2.1): the torque, z', the rate a and the partials d tau/dz, d tau/dv,
  // d z'/dv (LuGre::local). All zero without friction models. No allocation. At the state
  // of the last reset (the same z and v, and the same parameters: the values are compared)
  // it copies what reset computed there: the same numbers.
  void evaluate(const VectorCRef& z, const VectorCRef& v, VectorRef tau, VectorRef dz, VectorRef a,
                VectorRef dtau_dz, VectorRef dtau_dv, VectorRef ddz_dv) const;
  // The torque and z' alone (LuGre::localTorque: evaluate's tau and dz, bit for bit).
  void evaluateTorque(const VectorCRef& z, const VectorCRef& v, VectorRef tau, VectorRef dz) const;
  // Clamps each z_i into |z_i| <= its LuGre's zBound (the exact solution's invariant set).
  void clampToBound(VectorRef z) const;
  // Joint k's zBound (1 without friction models).
  double zBound(Eigen::Index k) const {
    return empty() ? 1.0 : joints_[static_cast<std::size_t>(k)].zBound();
  }

  // Sets the drift (checked: checkFrictionDrift, apfc::InvalidArgument naming the field)
  // and restarts it. Allocates; an empty FrictionDrift turns drift off.
  void setDrift(FrictionDrift drift);
  const FrictionDrift& drift() const { return drift_; }
  bool drifting() const { return drifting_; }
  bool thermal() const { return !drift_.thermal.empty(); }
  // The drift's state back to its start: time 0, T at the initial temperatures, the event
  // factors 1, the parameters at their scales there (and the events at t = 0 applied). The
  // torque is not recomputed: a plant calls reset(z, v) after it. No allocation.
  void restart();
  // The end of a plant substep under the applied torque tau, at the end velocity v: the
  // clock advances by h, each T by the exact step of (12.1) with P = |tau_F v| + k_cu tau^2
  // frozen over the substep, the events due at the new time are applied (the torque there
  // recomputed with the new parameters, so that tau_F changes at the event's time), and
  // every parameter follows (12.4). No allocation; nothing without drift.
  void endSubstep(const VectorCRef& tau, const VectorCRef& v);
  // The time since restart, s (substeps counted, times h).
  double time() const { return static_cast<double>(substeps_) * h_; }
  // Each joint's temperature (nv; empty without a thermal model).
  const Vector& temperature() const { return temperature_; }
  // The scales s_p of (12.4), 4 per joint in the order Fc, Fs, Fv, vs (4 nv; empty without
  // drift): joint k's parameter p, each direction, is its nominal value times
  // scales()[4 k + p], one product in double precision.
  const Vector& scales() const { return scales_; }
  // The friction models at their nominal (reference) parameters.
  const std::vector<LuGre>& nominal() const { return nominal_; }
  // The friction models as they are now.
  const std::vector<LuGre>& models() const { return joints_; }

  const Vector& z() const { return z_; }
  const Vector& torque() const { return tau_F_; }
  const Vector& c0() const { return c0_; }
  const Vector& c1() const { return c1_; }

 private:
  std::vector<LuGre> joints_;
  double h_;
  Vector z_, tau_F_, c0_, c1_;
  std::vector<StepCoefficients> coefficients_;  // at the last velocity, when valid
  bool coefficients_valid_ = false;
  // LuGre::local at the last reset's (z_, state_v_), while valid: the parameters and z_
  // unchanged since (advance, a drift's scales or events clear it).
  std::vector<LocalFriction> at_state_;
  Vector state_v_;
  bool at_state_valid_ = false;
  // exp(-|v|/vs) of each joint at (z_, state_v_), from the last reset; and whether that
  // reset left the partials to endSubstep, because the scales change there (refreshDue):
  // they are computed once, with the new parameters (reusing the factor where vs kept its
  // scale), not once before the change and again after it.
  Vector stribeck_;
  bool partials_deferred_ = false;
  bool refreshDue() const;
  // Drift (docs/method.md §12): the description, the nominal models, and the workspace.
  void applyScales();
  bool applyDueEvents();  // true when an event was applied
  bool hasContinuousDrift() const { return thermal() || !drift_.wear.empty(); }
  FrictionDrift drift_;
  std::vector<LuGre> nominal_;
  bool drifting_ = false;
  long long substeps_ = 0;
  int until_refresh_ = 1;  // substeps to the next refresh of the scales
  std::size_t next_event_ = 0;
  Vector temperature_, thermal_decay_, scales_, event_factors_;
  std::vector<char> vs_rescaled_;  // per joint: the last applyScales changed vs's scale
  // The refresh test of FrictionDrift::refresh_tolerance: T and the time at the last
  // refresh, each joint's largest |beta_p| and the largest |w_p| of any joint.
  bool scalesMayHaveMoved() const;
  Vector refreshed_temperature_, beta_max_;
  double refreshed_time_ = 0.0;
  double wear_max_ = 0.0;
};

}  // namespace apfc
