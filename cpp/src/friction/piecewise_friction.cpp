#include "apfc/friction/piecewise_friction.hpp"

#include "apfc/checks.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace apfc {

void checkDirectionalPair(const DirectionalPair& pair, const char* what) {
  for (const double value : {pair.positive, pair.negative}) {
    if (!(std::isfinite(value) && value > 0.0)) {
      std::ostringstream msg;
      msg << what << " must be positive and finite in both directions, got (" << pair.positive
          << ", " << pair.negative << ")";
      throw InvalidArgument(msg.str());
    }
  }
}

namespace {

struct TangentLines {
  double a1, b1, a2, b2, v_sw;
};

// The two tangents of one direction. `s` = +1 or -1; `speed` is the magnitude v_max.
TangentLines tangentsOf(const LuGre& lugre, double s, double speed) {
  const DirectionalFriction& p = s > 0 ? lugre.positive() : lugre.negative();
  TangentLines line{};
  // (8): through (0, ±Fs) with the slope of the curve at 0±.
  line.a1 = s * p.Fs;
  line.b1 = p.Fv - (p.Fs - p.Fc) / p.vs;
  // (9): tangent at ±v_max.
  const double v_tangent = s * speed;
  line.b2 = lugre.staticTorqueSlope(v_tangent);
  line.a2 = lugre.staticTorque(v_tangent) - line.b2 * v_tangent;
  // (11): where they cross, as a magnitude.
  line.v_sw = std::abs((line.a1 - line.a2) / (line.b2 - line.b1));
  return line;
}

}  // namespace

PiecewiseLinearFriction PiecewiseLinearFriction::fromLuGre(const LuGre& lugre,
                                                           const DirectionalPair& v_max) {
  checkDirectionalPair(v_max, "v_max");
  const TangentLines pos = tangentsOf(lugre, +1.0, v_max.positive);
  const TangentLines neg = tangentsOf(lugre, -1.0, v_max.negative);
  PiecewiseLinearFriction model;
  model.theta_FS = {pos.a1, pos.b1, pos.a2, pos.b2, neg.a1, neg.b1, neg.a2, neg.b2};
  model.v_sw = {pos.v_sw, neg.v_sw};
  model.v_max = v_max;
  return model;
}

FrictionRegressor xiFS(double v, const DirectionalPair& v_sw) {
  // (13): exactly one switching function is 1.
  const double mu1p = (v >= 0.0 && v <= v_sw.positive) ? 1.0 : 0.0;
  const double mu2p = (v > v_sw.positive) ? 1.0 : 0.0;
  const double mu1n = (v < 0.0 && v >= -v_sw.negative) ? 1.0 : 0.0;
  const double mu2n = (v < -v_sw.negative) ? 1.0 : 0.0;
  return {mu1p, mu1p * v, mu2p, mu2p * v, mu1n, mu1n * v, mu2n, mu2n * v};
}

double piecewiseTorque(const FrictionParameters& theta, double v, const DirectionalPair& v_sw) {
  const FrictionRegressor xi = xiFS(v, v_sw);
  double torque = 0.0;
  for (std::size_t k = 0; k < xi.size(); ++k) torque += theta[k] * xi[k];
  return torque;
}

}  // namespace apfc
