// The closed loop: a controller sampled at the control period with zero-order hold,
// driving any Plant over substeps, through the sensing and actuation stages
// (sensing.hpp), with payload events (pick-up, drop) applied to the plant. It is written
// once, for every plant. One call runs a whole experiment and fills preallocated logs;
// nothing is allocated inside the loop. For long runs (the soak, docs/method.md §9) the
// reference can repeat, the sample log can be thinned or switched off, and RunStatistics
// streams what the metrics need.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "apfc/control/adaptation/estimates.hpp"
#include "apfc/control/controller.hpp"
#include "apfc/sim/plant.hpp"
#include "apfc/sim/sensing.hpp"

namespace apfc {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// The reference sampled at the control instants t_k = k dt, one row per instant.
struct ReferenceSamples {
  RowMatrix q, v, a;
};

// At the first control instant t_k >= time, the plant's payload becomes (mass, inertia,
// offset) (Plant::setPayload). The controllers are not told.
struct PayloadEvent {
  double time = 0.0;
  double mass = 0.0;
  double inertia = 0.0;
  Vector3 offset = Vector3::Zero();  // the centre of mass in the payload frame
};

// Throws apfc::InvalidArgument naming payload_events[i] for an event with a non-finite or
// negative mass or inertia, a non-finite offset, a time outside [0, duration], or a time
// not later than the previous event's.
void checkPayloadEvents(const std::vector<PayloadEvent>& events, double duration);

// Throws apfc::InvalidArgument naming friction_events[i].t for an event after the run's end
// (duration, s), or friction_wear[k].p for a wear rate that takes 1 + w t / 3600 s to <= 0
// within the run (docs/method.md §12.3).
void checkFrictionDriftRun(const FrictionDrift& drift, double duration);

// One row per control instant t_k. q, v, tau_F, z are the true plant state at t_k;
// q_measured, v_measured what the controller saw; tau the torque it commanded at t_k;
// tau_applied the torque the plant got over [t_k, t_k+1) (delayed and limited);
// saturated / rate_limited 1 where the magnitude / rate limit changed that torque. S is
// the controller's sliding variable at t_k; V the Lyapunov function (19) at t_k when a
// truth is given (else 0), with the true payload of that instant; estimates the
// controller's adapted parameters at t_k, before that step's update. `samples` rows are
// valid: all of them, or those up to a divergence.
// Streamed at every control instant, whatever the sample log keeps: per window of
// SimulationSettings::statistics_window instants, the per-joint sums of |e| and e^2
// (e = q - q_d, the true position); the total variation sum_k |tau_k - tau_{k-1}| of the
// applied torque per joint; the largest |estimate| of each estimate (+inf once one was
// not finite). `samples` instants are counted: all of them, or those up to a divergence.
struct RunStatistics {
  RowMatrix window_abs_error, window_squared_error;  // windows x nv
  Vector window_samples;    // the instants counted in each window (the last may be short)
  Vector torque_variation;  // nv
  Vector largest_estimate;  // num_estimates
  Eigen::Index samples = 0;
  void resize(Eigen::Index windows, int nv, int num_estimates);
};

// The rows are the logged instants k = 0, log_every, 2 log_every, ... (every instant by
// default; none for log_every = 0).
struct SimulationLog {
  Vector t, V;
  RowMatrix q, v, q_measured, v_measured, q_d, tau, tau_applied, saturated, rate_limited, tau_F, S,
      estimates;
  RowMatrix z;  // the LuGre bristle states
  // The plant's drifting friction (docs/method.md §12), empty (0 x 0) without drift: each
  // joint's temperature (rows x nv, with a thermal model) and the scales of its parameters
  // (rows x 4 nv: joint k's Fc, Fs, Fv, vs at columns 4 k .. 4 k + 3; each parameter, both
  // directions, is its nominal value times its scale).
  RowMatrix temperature, friction_scales;
  Eigen::Index samples = 0;
  RunStatistics statistics;
  void resize(Eigen::Index samples, int nv, int num_estimates);
};

struct SimulationSettings {
  double control_period = 1e-3;
  int substeps = 10;            // plant steps per control period
  double runaway_speed = 1e3;   // |q'| above this (rad/s or m/s) counts as divergence
  SensingSettings sensing;      // default: ideal (the plant's exact q, q')
  ActuationSettings actuation;  // default: no limits
  std::vector<PayloadEvent> payload_events;
  // Control instants to run; 0: one per reference row. More than the reference's rows: the
  // reference repeats, row k mod (rows - 1): its last row is the next cycle's first (as
  // apfc's Reference.repeated), so it must end where it starts, at rest.
  Eigen::Index samples = 0;
  int log_every = 1;                   // the sample log keeps every log_every-th instant; 0: none
  Eigen::Index statistics_window = 0;  // instants per RunStatistics window; 0: the whole run
};

// The progress of a run: ClosedLoop::run calls `call(context, t_k)` every `every` control
// instants (k = every, 2 every, ...) and at the last one, with the simulated time t_k = k dt:
// increasing, the last call's is the run's duration. A plain function and a context, so that
// nothing is allocated; without a call (the default) it costs the loop one comparison an
// instant. An exception it throws stops the run and propagates out of run().
struct ProgressCallback {
  void (*call)(void* context, double time) = nullptr;
  void* context = nullptr;
  Eigen::Index every = 0;  // control instants between calls; > 0 with a call
};

// Thrown when the plant state stops being finite or runs away. The message names the
// time and the joint; the log holds the rows up to the divergence (SimulationLog::samples).
class SimulationDiverged : public std::runtime_error {
 public:
  SimulationDiverged(const std::string& what, double time, int joint)
      : std::runtime_error(what), time_(time), joint_(joint) {}
  double time() const { return time_; }
  int joint() const { return joint_; }

 private:
  double time_;
  int joint_;
};

// The loop with everything it needs allocated at construction: run() allocates nothing.
// Throws apfc::InvalidArgument for inconsistent sizes or settings (naming the field).
class ClosedLoop {
 public:
  // `truth` (optional) gives the true parameters for V; the controller must then report
  // V's parameter part (Controller::diagnose: the adaptive controller does). The references must
  // outlive the loop.
  ClosedLoop(Plant& plant, Controller& controller, const ReferenceSamples& reference,
             const SimulationSettings& settings, SimulationLog& log,
             const AdaptiveEstimates* truth = nullptr);
  // Runs from the plant's current state, with the payload it has at that moment (after a
  // run with events, the last event's: reset the plant's payload to repeat a run). Throws
  // SimulationDiverged on divergence (the log is valid up to it), apfc::InvalidArgument for
  // a progress call without progress.every > 0, and whatever the progress call throws.
  void run(const ProgressCallback& progress = {});

 private:
  Plant& plant_;
  Controller& controller_;
  const ReferenceSamples& reference_;
  const SimulationSettings& settings_;
  SimulationLog& log_;
  Diagnostics diagnostics_;  // the controller's report at the logged instants
  bool has_truth_;
  AdaptiveEstimates truth_;            // its m, I follow the payload events
  double truth_mass_, truth_inertia_;  // those given, restored at each run
  Sensing sensing_;
  Actuation actuation_;
  bool ideal_sensing_;
  Eigen::Index samples_, window_;  // the run's length and the statistics' window, instants
  Vector q_d_, v_d_, a_d_, tau_, HS_, estimates_, previous_applied_;
};

// ClosedLoop(...).run(progress): runs from the plant's current state. Throws
// apfc::InvalidArgument for inconsistent sizes, SimulationDiverged on divergence.
void runClosedLoop(Plant& plant, Controller& controller, const ReferenceSamples& reference,
                   const SimulationSettings& settings, SimulationLog& log,
                   const AdaptiveEstimates* truth = nullptr, const ProgressCallback& progress = {});

}  // namespace apfc
