// A stand-in for the real-world sensing of the loop (issue 9), wrapped around any
// controller so that the soak of the adaptation laws can run in the C++ loop until that
// sensing lands: the controller sees quantized positions and a backward-difference velocity
// through a first-order low-pass filter, and its torque is saturated. Allocates nothing
// after construction. Replace it by the loop's own sensing when that is merged.
//
//   q_m = res round(q / res)                     (encoder of resolution res; res = 0: exact)
//   v_raw = (q_m,k - q_m,k-1) / dt               (backward difference; 0 at the first step)
//   v_m += alpha (v_raw - v_m),  alpha = 1 - exp(-2 pi f_c dt)   (f_c = 0: no filter)
//   tau = clamp(tau_inner, -tau_max, tau_max)
#pragma once

#include <cmath>
#include <stdexcept>

#include "apfc/control/controller.hpp"

namespace apfc {

class SensedController final : public Controller {
 public:
  SensedController(Controller& inner, const Vector& resolution, double filter_cutoff,
                   const Vector& tau_max, double dt)
      : Controller(inner.nv()),
        inner_(inner),
        resolution_(resolution),
        tau_max_(tau_max),
        q_m_(Vector::Zero(inner.nv())),
        q_prev_(Vector::Zero(inner.nv())),
        v_m_(Vector::Zero(inner.nv())),
        dt_(dt) {
    const Eigen::Index n = inner.nv();
    checkGain(resolution, n, "sensing resolution", false);
    checkGain(dt, "control period dt", true);
    checkGain(filter_cutoff, "velocity filter cutoff", false);
    if (tau_max.size() != n || (tau_max.array() <= 0.0).any() || tau_max.array().isNaN().any()) {
      throw std::invalid_argument("torque limit must have one entry > 0 per joint");
    }
    alpha_ = filter_cutoff > 0.0 ? -std::expm1(-2.0 * 3.14159265358979323846 * filter_cutoff * dt) : 1.0;
  }

  int nv() const override { return inner_.nv(); }
  int numEstimates() const override { return inner_.numEstimates(); }
  void writeEstimates(VectorRef out) const override { inner_.writeEstimates(out); }

 private:
  void computeTorque(double t, const VectorCRef& q, const VectorCRef& /*v*/,
                     const VectorCRef& q_d, const VectorCRef& v_d, const VectorCRef& a_d,
                     VectorRef tau) override {
    for (Eigen::Index i = 0; i < q.size(); ++i) {
      const double r = resolution_[i];
      q_m_[i] = r > 0.0 ? r * std::round(q[i] / r) : q[i];
    }
    if (first_) {
      q_prev_ = q_m_;
      first_ = false;
    }
    v_m_ += alpha_ * ((q_m_ - q_prev_) / dt_ - v_m_);
    q_prev_ = q_m_;
    inner_.step(t, q_m_, v_m_, q_d, v_d, a_d, tau);
    tau = tau.cwiseMax(-tau_max_).cwiseMin(tau_max_);
    S_ = inner_.S();
  }
  void resetState() override {
    inner_.reset();
    v_m_.setZero();
    first_ = true;
  }

  Controller& inner_;
  Vector resolution_, tau_max_, q_m_, q_prev_, v_m_;
  double dt_, alpha_ = 1.0;
  bool first_ = true;
};

}  // namespace apfc
