// LuGre dynamic friction of one joint (docs/method.md §2, the paper's (3)):
//
//   z'    = v - sigma0 |v| z / g(v)
//   tau_F = sigma0 z + sigma1 z' + Fv v
//   g(v)  = Fc + (Fs - Fc) exp(-|v|/vs)
//
// The static parameters (Fc, Fs, vs, Fv) may differ between the two directions of
// motion: `positive` applies for v >= 0, `negative` for v < 0. All are positive
// magnitudes.
#pragma once

#include <cmath>

#include "apfc/types.hpp"

namespace apfc {

struct DirectionalFriction {
  double Fc = 0.0;  // Coulomb level
  double Fs = 0.0;  // static (break-away) level, Fs > Fc
  double vs = 0.0;  // Stribeck velocity
  double Fv = 0.0;  // viscous coefficient
};

// Over one step of length h the velocity is frozen at the step's end value v1 (implicit in
// v), and z follows the exact solution of the frozen equation:
//   z(t+h) = z_ss + (z - z_ss) exp(-a h),  a = sigma0 |v1| / g(v1),  z_ss = v1 / a.
// The step is unconditionally stable and keeps |z| <= max g / sigma0.
//
// A plant must also know the friction torque before v1 is known. With `a` frozen at the
// start of the step, the end-of-step torque is affine in v1:
//   tau_F(v1) = c0 + c1 v1,  c1 > 0,
// which is how the plant treats the stiff friction implicitly (see TorqueLinearization).
struct TorqueLinearization {
  double c0 = 0.0;  // torque at v1 = 0
  double c1 = 0.0;  // d tau_F / d v1 > 0: an effective damping
};

// The frozen-velocity solution over a step h at velocity v: a = a(v), E = exp(-a h) and
// phi = (1 - E) / a (= h as a -> 0), so that z(t+h) = E z + phi v. A step's stepZ at its
// end velocity v1 and the next step's linearizeStep at its start velocity (the same v1)
// share them: a plant computes them once per step (LuGre::stepCoefficients).
struct StepCoefficients {
  double a = 0.0;
  double E = 1.0;
  double phi = 0.0;
};

// The continuous-time friction at (z, v) for a step that evaluates the state equation
// itself (the Rosenbrock plant step, docs/method.md §2.1): the torque, z', the rate a(v)
// and the partials of (3):
//   d z' / d z    = -a,                   d z' / d v   = G = max(1 - a'(v) z, 0),
//   d tau_F / d z = sigma0 - sigma1 a,    d tau_F / d v = sigma1 G + Fv,
// a'(v) one-sided at v = 0 (from the side of v >= 0). G is clamped at 0, where it would be
// negative (the Stribeck range near z_ss), so that the step's matrix stays positive definite.
struct LocalFriction {
  double tau = 0.0;
  double dz = 0.0;
  double a = 0.0;
  double dtau_dz = 0.0;
  double dtau_dv = 0.0;
  double ddz_dv = 0.0;
};

class LuGre {
 public:
  LuGre() = default;
  // Throws std::invalid_argument naming the first invalid parameter.
  LuGre(double sigma0, double sigma1, const DirectionalFriction& positive,
        const DirectionalFriction& negative);

  double sigma0() const { return sigma0_; }
  double sigma1() const { return sigma1_; }
  const DirectionalFriction& positive() const { return positive_; }
  const DirectionalFriction& negative() const { return negative_; }
  const DirectionalFriction& side(double v) const { return v >= 0.0 ? positive_ : negative_; }
  // Replaces the static parameters without the constructor's checks: for a drifting
  // friction (JointFriction, docs/method.md §12), whose scales are checked where they enter.
  void setStatic(const DirectionalFriction& positive, const DirectionalFriction& negative) {
    positive_ = positive;
    negative_ = negative;
  }

  double g(double v) const;
  // tau_FS(v) = g(v) sign(v) + Fv v  (docs/method.md §2, the paper's (7)).
  double staticTorque(double v) const;
  // Slope d tau_FS / dv, one-sided at 0 (from the side of sign(v), v = 0 counts as +).
  double staticTorqueSlope(double v) const;
  // z_ss = g(v) sign(v) / sigma0.
  double steadyStateZ(double v) const;
  // max g / sigma0: |z| stays below this when it starts below it.
  double zBound() const;

  // tau_F = sigma0 z + sigma1 z' + Fv v, with z' from the state equation.
  double torque(double z, double v) const;
  // z at the end of a step of length h whose end velocity is v1 (exact for frozen v1).
  double stepZ(double z, double v1, double h) const;
  // The affine end-of-step torque in v1, with a frozen at the start velocity v0.
  TorqueLinearization linearizeStep(double z, double v0, double h) const;
  // The same two, from the coefficients of stepCoefficients(v, h) (bit-identical).
  StepCoefficients stepCoefficients(double v, double h) const;
  static double advanceZ(double z, double v1, const StepCoefficients& k) {
    return k.E * z + k.phi * v1;
  }
  TorqueLinearization linearizeStep(double z, double v0, const StepCoefficients& k) const;
  // tau_F, z' and their partials at (z, v) (see LocalFriction): one exp.
  LocalFriction local(double z, double v) const { return local(z, v, stribeckFactor(v)); }
  // The same from exp(-|v|/vs) given (stribeckFactor(v) at this vs: bit for bit local's): a
  // drift that rescales Fc, Fs or Fv but not vs reuses it (JointFriction, docs/method.md §12).
  LocalFriction local(double z, double v, double stribeck) const;
  // exp(-|v|/vs) of v's side: the Stribeck factor of g(v).
  double stribeckFactor(double v) const { return std::exp(-std::abs(v) / side(v).vs); }
  // tau_F at (z, v), and z' in dz: bit for bit local's tau and dz, without the partials.
  double localTorque(double z, double v, double& dz) const {
    return localTorque(z, v, stribeckFactor(v), dz);
  }
  double localTorque(double z, double v, double stribeck, double& dz) const;

 private:
  // g of one side from its Stribeck factor: Fc + (Fs - Fc) exp(-|v|/vs), every g computed here.
  static double g(const DirectionalFriction& p, double stribeck) {
    return p.Fc + (p.Fs - p.Fc) * stribeck;
  }
  // a(v) = sigma0 |v| / g(v), the rate at which z relaxes to z_ss.
  double relaxationRate(double v) const;

  double sigma0_ = 1.0;
  double sigma1_ = 0.0;
  DirectionalFriction positive_, negative_;
};

// Friction under a prescribed velocity: v[k] sampled at strictly increasing times t[k],
// z[0] = z0, and each interval [t[k], t[k+1]] advanced with LuGre::stepZ. Fills z and
// tau_F (same size as t). Throws std::invalid_argument naming t, v or z0 when they are
// unusable (sizes, order, non-finite values).
void simulatePrescribedVelocity(const LuGre& lugre, const VectorCRef& t, const VectorCRef& v,
                                double z0, VectorRef z, VectorRef tau_F);

}  // namespace apfc
