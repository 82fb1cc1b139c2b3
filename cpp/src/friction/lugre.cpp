#include "apfc/friction/lugre.hpp"
#include "apfc/checks.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace apfc {

namespace {

void requirePositive(double value, const char* name, const char* side) {
  if (!(std::isfinite(value) && value > 0.0)) {
    std::ostringstream msg;
    msg << "LuGre parameter " << name << side << " must be positive and finite, got " << value;
    throw std::invalid_argument(msg.str());
  }
}

void validateSide(const DirectionalFriction& p, const char* side) {
  requirePositive(p.Fc, "Fc", side);
  requirePositive(p.Fs, "Fs", side);
  requirePositive(p.vs, "vs", side);
  requirePositive(p.Fv, "Fv", side);
  if (!std::isfinite((p.Fs - p.Fc) / p.vs)) {  // the Stribeck slope, in (8)
    check::fail(std::string("LuGre parameter vs") + side +
                " is too small: (Fs - Fc) / vs overflows");
  }
  if (!(p.Fs > p.Fc)) {
    std::ostringstream msg;
    msg << "LuGre parameter Fs" << side << " = " << p.Fs << " must exceed Fc" << side << " = "
        << p.Fc;
    throw std::invalid_argument(msg.str());
  }
}

// (1 - exp(-x)) / x, accurate near x = 0.
double expm1Ratio(double x) { return x > 1e-8 ? -std::expm1(-x) / x : 1.0 - 0.5 * x; }

}  // namespace

LuGre::LuGre(double sigma0, double sigma1, const DirectionalFriction& positive,
             const DirectionalFriction& negative)
    : sigma0_(sigma0), sigma1_(sigma1), positive_(positive), negative_(negative) {
  requirePositive(sigma0, "sigma0", "");
  requirePositive(sigma1, "sigma1", "");
  validateSide(positive, " (positive direction)");
  validateSide(negative, " (negative direction)");
}

double LuGre::g(double v) const { return g(side(v), stribeckFactor(v)); }

double LuGre::staticTorque(double v) const {
  if (v == 0.0) return 0.0;
  return std::copysign(g(v), v) + side(v).Fv * v;
}

double LuGre::staticTorqueSlope(double v) const {
  const DirectionalFriction& p = side(v);
  return p.Fv - (p.Fs - p.Fc) / p.vs * stribeckFactor(v);
}

double LuGre::steadyStateZ(double v) const {
  if (v == 0.0) return 0.0;
  return std::copysign(g(v), v) / sigma0_;
}

// max g = max(Fs, Fc): Fs for a checked LuGre (Fs > Fc), either once a drift has scaled them
// apart (JointFriction, docs/method.md §12.3).
double LuGre::zBound() const {
  return std::max({positive_.Fs, negative_.Fs, positive_.Fc, negative_.Fc}) / sigma0_;
}

double LuGre::relaxationRate(double v) const { return sigma0_ * std::abs(v) / g(v); }

double LuGre::torque(double z, double v) const {
  const double dz = v - relaxationRate(v) * z;
  return sigma0_ * z + sigma1_ * dz + side(v).Fv * v;
}

StepCoefficients LuGre::stepCoefficients(double v, double h) const {
  // z(h) = exp(-a h) z + (1 - exp(-a h))/a * v, written to stay exact as a -> 0.
  StepCoefficients k;
  k.a = relaxationRate(v);
  const double ah = k.a * h;
  k.E = std::exp(-ah);
  k.phi = expm1Ratio(ah) * h;
  return k;
}

double LuGre::stepZ(double z, double v1, double h) const {
  check::interval(h, "h");
  check::finite(z, "z");
  check::finite(v1, "v1");
  return advanceZ(z, v1, stepCoefficients(v1, h));
}

TorqueLinearization LuGre::linearizeStep(double z, double v0, double h) const {
  check::step(h, "h");
  check::finite(z, "z");
  check::finite(v0, "v0");
  return linearizeStep(z, v0, stepCoefficients(v0, h));
}

TorqueLinearization LuGre::linearizeStep(double z, double v0, const StepCoefficients& k) const {
  // With a frozen at v0: z1 = E z + phi v1, tau_F = (sigma0 - sigma1 a) z1 + (sigma1 + Fv) v1.
  const double stiffness = sigma0_ - sigma1_ * k.a;
  TorqueLinearization lin;
  lin.c0 = stiffness * k.E * z;
  // = sigma0 phi + sigma1 E + Fv > 0 for any a >= 0.
  lin.c1 = sigma0_ * k.phi + sigma1_ * k.E + side(v0).Fv;
  return lin;
}

LocalFriction LuGre::local(double z, double v, double stribeck) const {
  // One exp(-|v|/vs) for g, a and g' (the same argument each time, so the same number:
  // bit for bit the three calls of g, relaxationRate and the slope it replaces).
  const DirectionalFriction& p = side(v);
  const double g_v = g(p, stribeck);
  LocalFriction f;
  f.a = sigma0_ * std::abs(v) / g_v;  // as relaxationRate(v)
  f.dz = v - f.a * z;
  const double Fv = p.Fv;
  f.tau = sigma0_ * z + sigma1_ * f.dz + Fv * v;  // as torque(z, v)
  // docs/method.md §2.1: a'(v) = sigma0 (sign(v) g - |v| g') / g^2,
  // g' = -sign(v) (Fs - Fc)/vs exp(-|v|/vs); G = max(1 - a' z, 0).
  const double sign = v >= 0.0 ? 1.0 : -1.0;
  const double g_slope = -sign * (p.Fs - p.Fc) / p.vs * stribeck;
  const double a_slope = sigma0_ * (sign * g_v - std::abs(v) * g_slope) / (g_v * g_v);
  f.ddz_dv = std::max(1.0 - a_slope * z, 0.0);
  f.dtau_dz = sigma0_ - sigma1_ * f.a;
  f.dtau_dv = sigma1_ * f.ddz_dv + Fv;
  return f;
}

double LuGre::localTorque(double z, double v, double stribeck, double& dz) const {
  const DirectionalFriction& p = side(v);
  const double g_v = g(p, stribeck);
  dz = v - sigma0_ * std::abs(v) / g_v * z;  // as torque(z, v)
  return sigma0_ * z + sigma1_ * dz + p.Fv * v;
}

void simulatePrescribedVelocity(const LuGre& lugre, const VectorCRef& t, const VectorCRef& v,
                                double z0, VectorRef z, VectorRef tau_F) {
  const Eigen::Index n = t.size();
  if (n < 1) throw std::invalid_argument("t must hold at least one time");
  if (v.size() != n) {
    std::ostringstream msg;
    msg << "v has " << v.size() << " samples but t has " << n;
    throw std::invalid_argument(msg.str());
  }
  if (z.size() != n || tau_F.size() != n) {
    throw std::invalid_argument("z and tau_F outputs must have the size of t");
  }
  if (!std::isfinite(z0)) throw std::invalid_argument("z0 must be finite");
  for (Eigen::Index k = 0; k < n; ++k) {
    if (!std::isfinite(t[k])) throw std::invalid_argument("t contains a non-finite time");
    if (!std::isfinite(v[k])) throw std::invalid_argument("v contains a non-finite velocity");
    if (k > 0 && !(t[k] > t[k - 1])) {
      std::ostringstream msg;
      msg << "t must be strictly increasing, but t[" << k << "] = " << t[k] << " <= t[" << k - 1
          << "] = " << t[k - 1];
      throw std::invalid_argument(msg.str());
    }
  }
  z[0] = z0;
  tau_F[0] = lugre.torque(z0, v[0]);
  for (Eigen::Index k = 0; k + 1 < n; ++k) {
    z[k + 1] = lugre.stepZ(z[k], v[k + 1], t[k + 1] - t[k]);
    tau_F[k + 1] = lugre.torque(z[k + 1], v[k + 1]);
  }
}

}  // namespace apfc
