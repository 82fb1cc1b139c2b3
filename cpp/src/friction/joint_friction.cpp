#include "apfc/friction/joint_friction.hpp"
#include "apfc/checks.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>
#include <stdexcept>

namespace apfc {

namespace {

// nv, checked before anything of its size is allocated (a count of 1e9 took 32 GB and
// was refused only then): 1 to kMaxJoints, and one model per joint or none.
int checkedJointCount(const std::vector<LuGre>& joints, int nv) {
  check::jointCount(nv, "the plant's friction");
  if (!joints.empty() && static_cast<int>(joints.size()) != nv) {
    std::ostringstream msg;
    msg << "the plant needs one friction model per joint (" << nv << "), got " << joints.size();
    throw std::invalid_argument(msg.str());
  }
  return nv;
}

// The same numbers, bit for bit (a signed zero or a NaN included).
bool sameBits(const VectorCRef& a, const Vector& b) {
  return a.size() == b.size() &&
         std::memcmp(a.data(), b.data(), static_cast<std::size_t>(b.size()) * sizeof(double)) == 0;
}

}  // namespace

JointFriction::JointFriction(std::vector<LuGre> joints, int nv, double h)
    : joints_(std::move(joints)),
      h_(h),
      z_(Vector::Zero(checkedJointCount(joints_, nv))),
      tau_F_(Vector::Zero(nv)),
      c0_(Vector::Zero(nv)),
      c1_(Vector::Zero(nv)),
      coefficients_(joints_.size()),
      at_state_(joints_.size()),
      state_v_(Vector::Zero(nv)),
      stribeck_(Vector::Zero(nv)),
      nominal_(joints_),
      vs_rescaled_(joints_.size(), 1) {}

void JointFriction::reset(const VectorCRef& z, const VectorCRef& v) {
  z_ = z;
  coefficients_valid_ = false;
  // The scales change at the coming substep end: the torque now (the heat of (12.1) is
  // that of the parameters of the substep), the partials there, with the new parameters.
  const bool defer = refreshDue();
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    stribeck_[k] = joints_[i].stribeckFactor(v[k]);
    if (defer) {
      double dz = 0.0;
      tau_F_[k] = joints_[i].localTorque(z_[k], v[k], stribeck_[k], dz);
    } else {
      at_state_[i] = joints_[i].local(z_[k], v[k], stribeck_[k]);
      tau_F_[k] = at_state_[i].tau;  // = torque(z, v), bit for bit (LuGre::local)
    }
  }
  state_v_ = v;
  at_state_valid_ = !empty() && !defer;
  partials_deferred_ = !empty() && defer;
  if (empty()) tau_F_.setZero();
}

bool JointFriction::refreshDue() const {
  // Read before the substep's T step: a guess, which only decides where the partials are
  // computed (a wrong one costs a second evaluation, never a different number).
  return drifting_ && until_refresh_ == 1 && hasContinuousDrift() && scalesMayHaveMoved();
}

bool JointFriction::scalesMayHaveMoved() const {
  const double tolerance = drift_.refresh_tolerance;
  if (tolerance == 0.0) return true;
  // The first-order change of (12.4) since the last refresh, of any scale: |beta| |dT| for
  // the temperature plus |w| dt (t in hours) for the wear (w dt / (1 + w t) to first order).
  const double worn = wear_max_ * ((time() - refreshed_time_) / 3600.0);
  for (Eigen::Index k = 0; k < temperature_.size(); ++k) {
    if (worn + beta_max_[k] * std::abs(temperature_[k] - refreshed_temperature_[k]) > tolerance) {
      return true;
    }
  }
  return worn > tolerance;
}

void JointFriction::linearize(const VectorCRef& v) {
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    if (!coefficients_valid_) coefficients_[i] = joints_[i].stepCoefficients(v[k], h_);
    const TorqueLinearization lin = joints_[i].linearizeStep(z_[k], v[k], coefficients_[i]);
    c0_[k] = lin.c0;
    c1_[k] = lin.c1;
  }
}

void JointFriction::advance(const VectorCRef& v1) {
  if (empty()) return;
  at_state_valid_ = false;  // z_ moves
  partials_deferred_ = false;
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    tau_F_[k] = c0_[k] + c1_[k] * v1[k];
    coefficients_[i] = joints_[i].stepCoefficients(v1[k], h_);
    z_[k] = LuGre::advanceZ(z_[k], v1[k], coefficients_[i]);
  }
  coefficients_valid_ = true;
}

void JointFriction::evaluate(const VectorCRef& z, const VectorCRef& v, VectorRef tau, VectorRef dz,
                             VectorRef a, VectorRef dtau_dz, VectorRef dtau_dv,
                             VectorRef ddz_dv) const {
  if (empty()) {
    for (VectorRef* out : {&tau, &dz, &a, &dtau_dz, &dtau_dv, &ddz_dv}) out->setZero();
    return;
  }
  // At the last reset's state: its partials (the same numbers as computed afresh).
  const bool at_state = at_state_valid_ && sameBits(z, z_) && sameBits(v, state_v_);
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    const LocalFriction f = at_state ? at_state_[i] : joints_[i].local(z[k], v[k]);
    tau[k] = f.tau;
    dz[k] = f.dz;
    a[k] = f.a;
    dtau_dz[k] = f.dtau_dz;
    dtau_dv[k] = f.dtau_dv;
    ddz_dv[k] = f.ddz_dv;
  }
}

void JointFriction::evaluateTorque(const VectorCRef& z, const VectorCRef& v, VectorRef tau,
                                   VectorRef dz) const {
  if (empty()) {
    tau.setZero();
    dz.setZero();
    return;
  }
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    tau[k] = joints_[i].localTorque(z[k], v[k], dz[k]);
  }
}

void JointFriction::setDrift(FrictionDrift drift) {
  const int nv = static_cast<int>(z_.size());
  if (empty() && drift.active()) {
    check::fail("friction drift needs a friction model on every joint (the plant has none)");
  }
  checkFrictionDrift(drift, nv);
  drift_ = std::move(drift);
  drifting_ = drift_.active();
  joints_ = nominal_;
  coefficients_valid_ = false;
  at_state_valid_ = false;
  const Eigen::Index n = drifting_ ? nv : 0;
  temperature_ = Vector::Zero(thermal() ? n : 0);
  thermal_decay_ = Vector::Zero(thermal() ? n : 0);
  for (Eigen::Index k = 0; k < thermal_decay_.size(); ++k) {
    // The exact step of (12.1) over h for P frozen: T_inf + (T - T_inf) exp(-h / tau_th).
    thermal_decay_[k] = std::exp(-h_ / drift_.thermal[static_cast<std::size_t>(k)].time_constant);
  }
  scales_ = Vector::Ones(4 * n);
  event_factors_ = Vector::Ones(4 * n);
  refreshed_temperature_ = temperature_;
  beta_max_ = Vector::Zero(temperature_.size());
  for (Eigen::Index k = 0; k < beta_max_.size(); ++k) {
    const FrictionScales& b = drift_.thermal[static_cast<std::size_t>(k)].beta;
    beta_max_[k] = std::max({std::abs(b.Fc), std::abs(b.Fs), std::abs(b.Fv), std::abs(b.vs)});
  }
  wear_max_ = 0.0;
  for (const FrictionScales& w : drift_.wear) {
    wear_max_ =
        std::max({wear_max_, std::abs(w.Fc), std::abs(w.Fs), std::abs(w.Fv), std::abs(w.vs)});
  }
  restart();
}

void JointFriction::restart() {
  if (!drifting_) return;
  substeps_ = 0;
  until_refresh_ = drift_.refresh_every;
  partials_deferred_ = false;
  next_event_ = 0;
  event_factors_.setOnes();
  for (Eigen::Index k = 0; k < temperature_.size(); ++k) {
    temperature_[k] = drift_.thermal[static_cast<std::size_t>(k)].initial;
  }
  applyDueEvents();
  applyScales();
  coefficients_valid_ = false;
}

bool JointFriction::applyDueEvents() {
  const double t = time();
  bool fired = false;
  // Due at the first substep end at or after its time; the margin allows for the
  // round-off of a time given as a multiple of h.
  while (next_event_ < drift_.events.size() && drift_.events[next_event_].time <= t + 1e-9 * h_) {
    const FrictionEvent& e = drift_.events[next_event_++];
    const Eigen::Index base = 4 * static_cast<Eigen::Index>(e.joint);
    event_factors_[base + 0] *= e.factors.Fc;
    event_factors_[base + 1] *= e.factors.Fs;
    event_factors_[base + 2] *= e.factors.Fv;
    event_factors_[base + 3] *= e.factors.vs;
    fired = true;
  }
  return fired;
}

void JointFriction::applyScales() {
  at_state_valid_ = false;                // the parameters change
  refreshed_temperature_ = temperature_;  // the same size: no allocation
  refreshed_time_ = time();
  const double hours = time() / 3600.0;
  const bool has_thermal = thermal();
  const bool has_wear = !drift_.wear.empty();
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    const FrictionScales none{0.0, 0.0, 0.0, 0.0};
    const FrictionScales& beta = has_thermal ? drift_.thermal[i].beta : none;
    const FrictionScales& wear = has_wear ? drift_.wear[i] : none;
    const double dT = has_thermal ? temperature_[k] - drift_.thermal[i].reference : 0.0;
    double* s = scales_.data() + 4 * k;
    const double* e = event_factors_.data() + 4 * k;
    // (12.2): Fs usually shares Fc's beta, and then its exp (the same number).
    const double thermal_Fc = thermalFactor(beta.Fc, dT);
    const double thermal_Fs = beta.Fs == beta.Fc ? thermal_Fc : thermalFactor(beta.Fs, dT);
    s[0] = frictionScale(thermal_Fc, e[0], wear.Fc, hours);  // (12.4)
    s[1] = frictionScale(thermal_Fs, e[1], wear.Fs, hours);
    s[2] = frictionScale(thermalFactor(beta.Fv, dT), e[2], wear.Fv, hours);
    const double vs_scale = s[3];
    s[3] = frictionScale(thermalFactor(beta.vs, dT), e[3], wear.vs, hours);
    vs_rescaled_[i] = s[3] != vs_scale;
    DirectionalFriction positive = nominal_[i].positive();
    DirectionalFriction negative = nominal_[i].negative();
    for (DirectionalFriction* p : {&positive, &negative}) {
      p->Fc *= s[0];
      p->Fs *= s[1];
      p->Fv *= s[2];
      p->vs *= s[3];
    }
    joints_[i].setStatic(positive, negative);
  }
}

void JointFriction::endSubstep(const VectorCRef& tau, const VectorCRef& v) {
  if (!drifting_) return;
  ++substeps_;
  for (Eigen::Index k = 0; k < temperature_.size(); ++k) {
    const JointThermal& j = drift_.thermal[static_cast<std::size_t>(k)];
    // (12.1): the heat of the substep, frozen at its end state.
    const double power = std::abs(tau_F_[k] * v[k]) + j.copper_loss * tau[k] * tau[k];
    const double settled = j.ambient + j.resistance * power;
    temperature_[k] = settled + (temperature_[k] - settled) * thermal_decay_[k];
  }
  const bool fired = applyDueEvents();
  // The scales at every refresh_every-th substep (12.4) that finds one may have moved by
  // more than refresh_tolerance: their exp is most of the drift's cost, and T moves by
  // ~1e-6 K per substep.
  const bool check = --until_refresh_ == 0;
  if (check) until_refresh_ = drift_.refresh_every;
  const bool rescaled = fired || (check && hasContinuousDrift() && scalesMayHaveMoved());
  if (rescaled) applyScales();
  if (partials_deferred_ && rescaled && !fired) {
    // The partials that reset left (refreshDue), at its state with the new parameters:
    // what the next step's first evaluate would compute (the same numbers).
    for (std::size_t i = 0; i < joints_.size(); ++i) {
      const Eigen::Index k = static_cast<Eigen::Index>(i);
      const double stribeck =
          vs_rescaled_[i] ? joints_[i].stribeckFactor(state_v_[k]) : stribeck_[k];
      at_state_[i] = joints_[i].local(z_[k], state_v_[k], stribeck);
    }
    at_state_valid_ = true;
  }
  partials_deferred_ = false;
  if (fired) {
    // The torque at the event's time is that of the new parameters (z and v are kept).
    coefficients_valid_ = false;
    at_state_valid_ = false;
    for (std::size_t i = 0; i < joints_.size(); ++i) {
      const Eigen::Index k = static_cast<Eigen::Index>(i);
      tau_F_[k] = joints_[i].torque(z_[k], v[k]);
    }
  }
}

void JointFriction::clampToBound(VectorRef z) const {
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    const double bound = joints_[i].zBound();
    z[k] = std::clamp(z[k], -bound, bound);
  }
}

}  // namespace apfc
