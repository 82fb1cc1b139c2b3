#include "apfc/sim/trajectory.hpp"

#include <cmath>
#include <stdexcept>

namespace apfc {

namespace {

struct UnitSample {
  double s, v, a;
};

// A rest-to-rest move of length 1 in time Tm (apfc.trajectory._unit_move, same formulas).
UnitSample unitMove(double tau, double Tm, double Ta) {
  const double Vc = 1.0 / (Tm - Ta);
  const double A = 2.0 * Vc / Ta;
  const double c = Ta / (2.0 * M_PI);
  const auto accel = [&](double u) {
    const double sin_half = std::sin(M_PI * u / Ta);
    return UnitSample{0.5 * A * (0.5 * u * u - 2.0 * c * c * sin_half * sin_half),
                      0.5 * A * (u - c * std::sin(2.0 * M_PI * u / Ta)),
                      A * sin_half * sin_half};
  };
  if (tau < Ta) return accel(tau);
  if (tau > Tm - Ta) {
    const UnitSample d = accel(Tm - tau);
    return {1.0 - d.s, d.v, -d.a};
  }
  return {Vc * (0.5 * Ta + (tau - Ta)), Vc, 0.0};
}

}  // namespace

ReferenceSamples backAndForth(const VectorCRef& start, const VectorCRef& amplitude,
                              double duration, double dt, double accel_fraction) {
  if (start.size() < 1 || amplitude.size() != start.size()) {
    throw std::invalid_argument("start and amplitude must have the same, non-zero size");
  }
  if (!start.allFinite() || !amplitude.allFinite()) {
    throw std::invalid_argument("start and amplitude must be finite");
  }
  if (!(std::isfinite(duration) && duration > 0.0) || !(std::isfinite(dt) && dt > 0.0)) {
    throw std::invalid_argument("duration and dt must be positive and finite");
  }
  if (!(accel_fraction > 0.0 && accel_fraction <= 0.5)) {
    throw std::invalid_argument("accel_fraction must be in (0, 0.5]");
  }
  const double ratio = duration / dt;
  const double steps = std::round(ratio);
  if (steps < 1 || std::abs(ratio - steps) > 1e-9 * ratio) {
    throw std::invalid_argument("dt must divide duration into an integer number of steps");
  }
  const Eigen::Index n = static_cast<Eigen::Index>(steps) + 1;
  const double Tm = 0.5 * duration, Ta = accel_fraction * Tm, step = duration / steps;
  ReferenceSamples out{RowMatrix(n, start.size()), RowMatrix(n, start.size()),
                       RowMatrix(n, start.size())};
  for (Eigen::Index k = 0; k < n; ++k) {
    const double t = k + 1 == n ? duration : static_cast<double>(k) * step;  // numpy.linspace
    UnitSample u;
    if (t <= Tm) {
      u = unitMove(t, Tm, Ta);
    } else {
      const UnitSample b = unitMove(t - Tm, Tm, Ta);
      u = {1.0 - b.s, -b.v, -b.a};
    }
    out.q.row(k) = (start + u.s * amplitude).transpose();
    out.v.row(k) = (u.v * amplitude).transpose();
    out.a.row(k) = (u.a * amplitude).transpose();
  }
  return out;
}

}  // namespace apfc
