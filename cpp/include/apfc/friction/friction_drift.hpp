// Friction that drifts (docs/method.md §12): the description of how the LuGre parameters
// of every joint change over a run. Three causes, each optional:
//   a joint thermal model (12.1): C_th T' = P - (T - T_amb) / R_th, tau_th = R_th C_th, with
//     the heat P = |tau_F v| + k_cu tau^2 (friction power and copper loss), stepped exactly
//     for P frozen over each plant substep;
//   the parameters' temperature functions (12.2): p(T) = p_ref exp(-beta_p (T - T_ref)) for
//     p in Fc, Fs, Fv, vs (both directions);
//   prescribed changes (12.3): step events (time, joint, a factor per parameter, multiplied
//     into the joint's factors at the first substep end at or after the time) and a linear
//     wear drift, p (1 + w_p t / 3600 s).
// A joint's parameter p (each direction) at time t is p_nominal * s_p with the scale
//   s_p = exp(-beta_p (T - T_ref)) * e_p * (1 + w_p t / 3600),   (12.4)
// e_p the product of the events' factors so far. JointFriction holds the workspace (the
// temperatures, factors and clock); this is the description only.
#pragma once

#include <algorithm>

#include <cmath>
#include <vector>

namespace apfc {

// One factor (or rate) per LuGre static parameter; the same for both directions.
struct FrictionScales {
  double Fc = 1.0;
  double Fs = 1.0;
  double Fv = 1.0;
  double vs = 1.0;
};

// The thermal model of one joint (docs/method.md §12.1, §12.2). Temperatures in °C (any
// unit of temperature works, if all agree), power in W.
struct JointThermal {
  double time_constant = 1200.0;  // tau_th = R_th C_th, s
  double resistance = 8.0;        // R_th, K/W
  double ambient = 20.0;          // T_amb
  double initial = 20.0;          // T at the plant's reset
  double copper_loss = 0.0;       // k_cu, W/(N m)^2: heat k_cu tau^2 of the applied torque
  double reference = 20.0;        // T_ref, where the parameters are the nominal ones
  // beta_p, 1/K: p(T) = p_ref exp(-beta_p (T - T_ref)) (12.2); 0: p does not depend on T.
  FrictionScales beta{0.0, 0.0, 0.0, 0.0};
};

// At the first plant substep end at or after `time` (s since the plant's reset), joint
// `joint`'s factors are multiplied by `factors` (docs/method.md §12.3).
struct FrictionEvent {
  double time = 0.0;
  int joint = 0;
  FrictionScales factors;
};

struct FrictionDrift {
  std::vector<JointThermal> thermal;  // empty (no thermal model) or one per joint
  std::vector<FrictionEvent> events;  // in time order
  std::vector<FrictionScales> wear;   // empty or one per joint: w_p, 1/h (12.3)
  // The scales (12.4) are refreshed at every refresh_every-th substep end (and at each
  // event); T is stepped at every substep. apfc sets it to the loop's substeps per control
  // period, so that the parameters follow T at the control instants (docs/method.md §12.4).
  int refresh_every = 1;
  // At such a substep end the scales are refreshed only once a scale may have moved by more
  // than this, relative, since the last refresh: max_p |beta_p| |T - T_last| + max_p |w_p|
  // (t - t_last) / 3600 s, the first-order change of (12.4) by the temperature and the wear
  // (docs/method.md (12.4a)).
  // 0: at every one. apfc sets 1e-5 (docs/method.md §12.4).
  double refresh_tolerance = 0.0;
  bool active() const { return !thermal.empty() || !events.empty() || !wear.empty(); }
};

// Throws apfc::InvalidArgument naming the field (friction_thermal[i].time_constant,
// friction_events[i].t, ...) for: sizes other than 0 or nv, a time constant or thermal
// resistance not > 0, a non-finite temperature, copper loss or beta, a factor not > 0 or
// not finite, an event joint outside [0, nv), an event time not finite or < 0, events out
// of order, a non-finite wear rate, refresh_every < 1, a refresh_tolerance < 0 or not finite.
void checkFrictionDrift(const FrictionDrift& drift, int nv);

// exp(-beta dT) of (12.2), dT = T - T_ref; exactly 1 for beta = 0 (no exp).
inline double thermalFactor(double beta, double dT) {
  return beta == 0.0 ? 1.0 : std::exp(-beta * dT);
}

// The range a scale is held in: a joint heated far beyond anything physical (or events
// compounded) would take exp(-beta dT) to 0 or to inf, and the LuGre model with it to a zero
// Coulomb level or Stribeck velocity (a division by zero). A million-fold change in either
// direction is far outside every published drift, so the clamp never acts on a real run.
inline constexpr double kMinFrictionScale = 1e-6;
inline constexpr double kMaxFrictionScale = 1e6;

// s_p of (12.4) for one parameter, from its thermal factor: thermal * event_factor * (1 + wear
// t_h), held in [kMinFrictionScale, kMaxFrictionScale].
inline double frictionScale(double thermal, double event_factor, double wear_per_hour,
                            double hours) {
  return std::clamp(thermal * event_factor * (1.0 + wear_per_hour * hours), kMinFrictionScale,
                    kMaxFrictionScale);
}

}  // namespace apfc
