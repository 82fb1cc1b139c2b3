#include "apfc/sim/trajectory.hpp"

#include "apfc/checks.hpp"

#include <charconv>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace apfc {

namespace {

struct UnitSample {
  double s, v, a;
};

// A rest-to-rest move of length 1 in time Tm (tests/trajectory_reference.py, unit_move,
// has the same formulas in numpy).
UnitSample unitMove(double tau, double Tm, double Ta) {
  const double Vc = 1.0 / (Tm - Ta);
  const double A = 2.0 * Vc / Ta;
  const double c = Ta / (2.0 * M_PI);
  const auto accel = [&](double u) {
    const double sin_half = std::sin(M_PI * u / Ta);
    return UnitSample{0.5 * A * (0.5 * u * u - 2.0 * c * c * sin_half * sin_half),
                      0.5 * A * (u - c * std::sin(2.0 * M_PI * u / Ta)), A * sin_half * sin_half};
  };
  if (tau < Ta) return accel(tau);
  if (tau > Tm - Ta) {
    const UnitSample d = accel(Tm - tau);
    return {1.0 - d.s, d.v, -d.a};
  }
  return {Vc * (0.5 * Ta + (tau - Ta)), Vc, 0.0};
}

// The shortest text that reads back as x, as Python's repr prints it.
std::string shortest(double x) {
  char text[32];
  const auto end = std::to_chars(text, text + sizeof text, x).ptr;
  std::string out(text, end);
  if (out.find_first_of(".eni") == std::string::npos) out += ".0";  // 0 -> "0.0"
  return out;
}

}  // namespace

ReferenceSamples backAndForth(const VectorCRef& start, const VectorCRef& amplitude, double duration,
                              double dt, double accel_fraction) {
  // Each message names the argument and its value: Python shows them as ValueError.
  const auto fail = [](auto&&... parts) {
    std::ostringstream msg;
    (msg << ... << parts);
    throw InvalidArgument(msg.str());
  };
  if (start.size() < 1) fail("start must have at least one joint");
  check::jointCount(start.size(), "start (one entry per joint)");
  if (amplitude.size() != start.size()) {
    fail("amplitude has ", amplitude.size(), " entries, expected ", start.size());
  }
  for (Eigen::Index i = 0; i < start.size(); ++i) {
    if (!std::isfinite(start[i])) {
      fail("start[", i, "] is not finite (", shortest(start[i]), ")");
    }
    if (!std::isfinite(amplitude[i])) {
      fail("amplitude[", i, "] is not finite (", shortest(amplitude[i]), ")");
    }
  }
  if (!(std::isfinite(duration) && duration > 0.0)) {
    fail("duration must be positive and finite, got ", shortest(duration));
  }
  if (!(std::isfinite(dt) && dt > 0.0)) fail("dt must be positive and finite, got ", shortest(dt));
  if (!(accel_fraction > 0.0 && accel_fraction <= 0.5)) {
    fail("accel_fraction must be in (0, 0.5], got ", shortest(accel_fraction));
  }
  const double ratio = duration / dt;
  const double steps = std::round(ratio);
  if (steps < 1 || std::abs(ratio - steps) > 1e-9 * ratio) {
    fail("dt = ", shortest(dt), " does not divide duration = ", shortest(duration),
         " into an integer number of steps (duration / dt = ", shortest(ratio), ")");
  }
  // Three (steps + 1) x joints arrays.
  check::memory(24.0 * (steps + 1) * static_cast<double>(start.size()),
                "the reference's samples (duration / dt + 1 rows of q, v, a)");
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
