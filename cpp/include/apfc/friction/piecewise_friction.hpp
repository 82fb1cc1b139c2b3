// The paper's piecewise-linear model of the static friction (docs/method.md §3, (8)-(13)), and the
// friction regressors used by the adaptive controller.
#pragma once

#include <array>

#include "apfc/friction/lugre.hpp"

namespace apfc {

// theta_FS = (a1+, b1+, a2+, b2+, a1-, b1-, a2-, b2-), the order of (12).
using FrictionParameters = std::array<double, 8>;
using FrictionRegressor = std::array<double, 8>;

// A pair of positive values, one for each direction of motion.
struct DirectionalPair {
  double positive = 0.0;
  double negative = 0.0;
};

struct PiecewiseLinearFriction {
  FrictionParameters theta_FS{};
  DirectionalPair v_sw;   // switching velocities (11), magnitudes
  DirectionalPair v_max;  // the tangent points of d2+ and d2-, magnitudes

  // Tangent d1 at 0 (8) and d2 at the largest expected speed (9), for each direction.
  // Throws std::invalid_argument naming v_max when it is not positive and finite.
  static PiecewiseLinearFriction fromLuGre(const LuGre& lugre, const DirectionalPair& v_max);
};

// xi_FS(v) of (12) with the switching functions (13), for a (guessed) v_sw.
FrictionRegressor xiFS(double v, const DirectionalPair& v_sw);

// theta^T xi_FS(v).
double piecewiseTorque(const FrictionParameters& theta, double v, const DirectionalPair& v_sw);

// Throws std::invalid_argument naming `what` unless both entries are positive and finite.
void checkDirectionalPair(const DirectionalPair& pair, const char* what);

}  // namespace apfc
