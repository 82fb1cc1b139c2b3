#include "apfc/friction/friction_drift.hpp"

#include <cmath>
#include <sstream>
#include <string>

#include "apfc/checks.hpp"

namespace apfc {

namespace {

std::string field(const char* table, std::size_t i, const char* name) {
  std::ostringstream out;
  out << table << "[" << i << "]." << name;
  return out.str();
}

void requireFinite(double value, const std::string& name) {
  if (!std::isfinite(value)) check::fail(name + " must be finite, got " + check::number(value));
}

void requirePositive(double value, const std::string& name) {
  if (!(std::isfinite(value) && value > 0.0)) {
    check::fail(name + " must be finite and > 0, got " + check::number(value));
  }
}

void checkScales(const FrictionScales& s, const std::string& prefix, bool factors) {
  const double values[] = {s.Fc, s.Fs, s.Fv, s.vs};
  const char* names[] = {"Fc", "Fs", "Fv", "vs"};
  for (int p = 0; p < 4; ++p) {
    if (factors) {
      requirePositive(values[p], prefix + names[p]);
    } else {
      requireFinite(values[p], prefix + names[p]);
    }
  }
}

void checkCount(std::size_t count, int nv, const char* table) {
  if (count != 0 && count != static_cast<std::size_t>(nv)) {
    std::ostringstream msg;
    msg << table << " needs one entry per joint (" << nv << "), got " << count;
    check::fail(msg.str());
  }
}

}  // namespace

void checkFrictionDrift(const FrictionDrift& drift, int nv) {
  checkCount(drift.thermal.size(), nv, "friction_thermal");
  checkCount(drift.wear.size(), nv, "friction_wear");
  if (drift.refresh_every < 1) {
    check::fail("friction drift refresh_every = " + std::to_string(drift.refresh_every) +
                ": must be >= 1 (substeps)");
  }
  if (!(std::isfinite(drift.refresh_tolerance) && drift.refresh_tolerance >= 0.0)) {
    check::fail("friction drift refresh_tolerance must be finite and >= 0, got " +
                check::number(drift.refresh_tolerance));
  }
  for (std::size_t i = 0; i < drift.thermal.size(); ++i) {
    const JointThermal& j = drift.thermal[i];
    requirePositive(j.time_constant, field("friction_thermal", i, "time_constant"));
    requirePositive(j.resistance, field("friction_thermal", i, "resistance"));
    requireFinite(j.ambient, field("friction_thermal", i, "ambient"));
    requireFinite(j.initial, field("friction_thermal", i, "initial"));
    requireFinite(j.reference, field("friction_thermal", i, "reference"));
    if (!(std::isfinite(j.copper_loss) && j.copper_loss >= 0.0)) {
      check::fail(field("friction_thermal", i, "copper_loss") + " must be finite and >= 0, got " +
                  check::number(j.copper_loss));
    }
    checkScales(j.beta, field("friction_thermal", i, "beta_"), false);
  }
  for (std::size_t i = 0; i < drift.wear.size(); ++i) {
    checkScales(drift.wear[i], field("friction_wear", i, ""), false);
  }
  for (std::size_t i = 0; i < drift.events.size(); ++i) {
    const FrictionEvent& e = drift.events[i];
    if (!(std::isfinite(e.time) && e.time >= 0.0)) {
      check::fail(field("friction_events", i, "t") + " must be finite and >= 0, got " +
                  check::number(e.time));
    }
    if (i > 0 && !(e.time >= drift.events[i - 1].time)) {
      check::fail(field("friction_events", i, "t") + " = " + check::number(e.time) +
                  " s is before friction_events[" + std::to_string(i - 1) +
                  "].t (events in time order)");
    }
    if (e.joint < 0 || e.joint >= nv) {
      check::fail(field("friction_events", i, "joint") + " = " + std::to_string(e.joint) +
                  ": the plant has joints 0 to " + std::to_string(nv - 1));
    }
    checkScales(e.factors, field("friction_events", i, ""), true);
  }
}

}  // namespace apfc
