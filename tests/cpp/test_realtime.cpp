// Real-time safety of the core, checked without Python:
//
//  1. after construction, Controller::step (PID, model-based, friction feedforward, adaptive
//     in its variants) and
//     Plant::substep perform no heap allocation: malloc and friends are replaced in this
//     program and count every call while a closed loop runs 10,000 control steps (10 plant
//     substeps each; with the Rosenbrock step's tolerance, one 2,201-step cycle of the
//     reference) on the SCARA and, when its URDF is given, the Panda; and ClosedLoop::run
//     allocates nothing with sensing, actuation limits and payload events all switched on,
//     nor on the long-run path (repeated reference, thinned log, streamed statistics);
//  2. a non-finite measurement (NaN or inf in q or q') gives StepStatus::kNonFiniteMeasurement,
//     a finite torque (the last valid one), and leaves the controller's state untouched:
//     afterwards it computes bit for bit what a twin controller that never saw the bad
//     samples computes (every controller);
//  3. the O(n) regressor pass equals the matrices of computePayloadTerms (Y_R = H_R ar +
//     C_R vr + D_R, Y_m, Y_I with and without C_I) to 1e-10, its payload part without Y_R
//     is the same bit for bit, and the O(n) momentum pass (payload_momentum.hpp) equals
//     H_x v and D_x - C_x^T v of the matrices to 1e-10.
//
// Usage: apfc_test_realtime SCARA_URDF [PANDA_URDF [scara|panda [K/N]]]: the third argument
// runs the checks of that arm only, the fourth those of every N-th controller kind from the
// K-th on (0 <= K < N; the regressor checks with K = 0), so that ctest runs the checks as
// several tests in parallel. Exit status 0 when every check passes.
#include <malloc.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "apfc/control/adaptive_controller.hpp"
#include "apfc/control/friction_feedforward_controller.hpp"
#include "apfc/control/model_based_controller.hpp"
#include "apfc/control/pid_controller.hpp"
#include "apfc/model/payload_momentum.hpp"
#include "apfc/sim/pinocchio_plant.hpp"
#include "apfc/sim/simulation.hpp"
#include "apfc/sim/trajectory.hpp"

#include "counting_allocator.hpp"

namespace {

using namespace apfc;

using apfc_test::check;
using apfc_test::CountAllocations;
using apfc_test::g_failures;

// The counter must see allocations, or a zero would prove nothing.
__attribute__((noinline)) void* allocateThroughNew() { return new double[16]; }
void checkTheCounterWorks() {
  long seen = 0;
  {
    CountAllocations counter;
    void* (*volatile allocate)(size_t) = &malloc;
    void* p = allocate(64);
    free(p);
    double* q = static_cast<double*>(allocateThroughNew());
    delete[] q;
    Eigen::VectorXd x = Eigen::VectorXd::Ones(64);
    volatile double sink = x.sum();
    (void)sink;
    seen = counter.count();
  }
  check(seen >= 3,
        "the allocation counter sees malloc, new and Eigen (" + std::to_string(seen) + ")");
}

struct Arm {
  std::string name;
  std::shared_ptr<const RobotModel> robot;
  double mass, inertia;           // the true payload
  std::vector<LuGre> friction;    // one per joint
  Vector Lambda, K_S, Phi, D_FM;  // controller gains
  ReferenceSamples reference;     // one 2.2 s back-and-forth, cycled
};

LuGre lugre(double sigma0, double sigma1, DirectionalFriction pos, DirectionalFriction neg) {
  return LuGre(sigma0, sigma1, pos, neg);
}

Vector vec(std::initializer_list<double> x) {
  Vector out(static_cast<Eigen::Index>(x.size()));
  Eigen::Index i = 0;
  for (double value : x) out[i++] = value;
  return out;
}

// The paper scenario (src/apfc/scenario/shipped/paper_scara.toml).
Arm scara(const std::string& urdf) {
  Arm arm;
  arm.name = "scara";
  arm.robot = std::make_shared<const RobotModel>(
      RobotModel::fromUrdf(urdf, "tool_flange", Vector3::Zero()));
  arm.mass = 2.34;
  arm.inertia = 0.0243;
  arm.friction = {lugre(1e4, 300, {0.60, 0.90, 0.05, 0.40}, {0.66, 0.99, 0.06, 0.44}),
                  lugre(5e3, 80, {0.30, 0.45, 0.05, 0.20}, {0.34, 0.50, 0.05, 0.22}),
                  lugre(2e5, 1500, {3.0, 4.5, 0.01, 8.0}, {3.5, 5.2, 0.01, 9.0}),
                  lugre(300, 5, {0.030, 0.045, 0.1, 0.010}, {0.034, 0.050, 0.1, 0.011})};
  arm.Lambda = Vector::Constant(4, 25.0);
  arm.K_S = vec({120, 15, 150, 1});
  arm.Phi = vec({0.015, 0.06, 0.06, 0.09});
  arm.D_FM = vec({0.9, 0.45, 4.5, 0.045});
  arm.reference = backAndForth(vec({-0.5, 0.6, 0.05, -1.0}), vec({1.0, -1.2, 0.1, 2.0}), 2.2, 1e-3);
  return arm;
}

// A Panda with its fingers locked, friction of the order identified for it (Gaz et al., RA-L 2019).
Arm panda(const std::string& urdf) {
  Arm arm;
  arm.name = "panda";
  arm.robot = std::make_shared<const RobotModel>(RobotModel::fromUrdf(
      urdf, "panda_hand_tcp", Vector3::Zero(), {"panda_finger_joint1", "panda_finger_joint2"}));
  arm.mass = 1.0;
  arm.inertia = 0.005;
  for (int i = 0; i < 7; ++i) {
    arm.friction.push_back(
        i < 4 ? lugre(1e4, 100, {0.50, 0.75, 0.05, 0.20}, {0.55, 0.80, 0.05, 0.22})
              : lugre(3e3, 10, {0.20, 0.30, 0.05, 0.05}, {0.22, 0.33, 0.05, 0.055}));
  }
  arm.Lambda = Vector::Constant(7, 25.0);
  arm.K_S = vec({30, 30, 15, 15, 2, 2, 0.5});
  arm.Phi = vec({0.05, 0.05, 0.1, 0.1, 0.3, 0.3, 1.2});
  arm.D_FM = vec({0.8, 0.8, 0.8, 0.8, 0.3, 0.3, 0.3});
  arm.reference = backAndForth(vec({0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8}),
                               vec({0.8, 0.5, 0.6, 0.6, 0.8, 0.6, 1.0}), 2.2, 1e-3);
  return arm;
}

AdaptiveGains adaptiveGains(const Arm& arm, Adaptation adaptation, FrictionVelocity velocity,
                            bool include_C_I) {
  const int n = arm.robot->nv();
  AdaptiveGains g;
  g.Lambda = arm.Lambda;
  g.K_S = arm.K_S;
  g.Phi = arm.Phi;
  g.D_FM = arm.D_FM;
  g.gamma_m = 10.0;
  g.gamma_I = 0.5;
  g.Gamma_FS = Matrix::Constant(n, 8, 10.0);
  g.Gamma_FD = Matrix::Constant(n, 2, 1.0);
  g.v_sw = Matrix::Constant(n, 2, 0.05);
  g.adaptation = adaptation;
  g.friction_velocity = velocity;
  g.include_C_I = include_C_I;
  return g;
}

std::unique_ptr<Controller> makeController(const Arm& arm, const std::string& kind) {
  if (kind == "pid") {
    PidGains g;
    g.Kp = arm.K_S.cwiseProduct(arm.Lambda);
    g.Kd = arm.K_S;
    g.Ki = 5.0 * g.Kp;
    g.integral_limit = Vector::Constant(arm.robot->nv(), 10.0);
    return std::make_unique<PidController>(g, 1e-3);
  }
  if (kind == "model_based") {
    return std::make_unique<ModelBasedController>(arm.robot, SlidingGains{arm.Lambda, arm.K_S});
  }
  if (kind == "friction_feedforward") {  // the model: the plant's own (true) friction
    return std::make_unique<FrictionFeedforwardController>(
        arm.robot, SlidingGains{arm.Lambda, arm.K_S}, arm.friction);
  }
  if (kind == "adaptive") {
    return std::make_unique<AdaptiveController>(
        arm.robot, adaptiveGains(arm, Adaptation::kPaper, FrictionVelocity::kMeasured, true), 1e-3);
  }
  if (kind == "adaptive_least_squares" || kind == "adaptive_information" ||
      kind == "adaptive_separated") {
    // The recommended variant's options (docs/method.md §9.5): desired regressor, a box,
    // composite adaptation of (m, I, theta_FS) with the least-squares gain and forgetting
    // (the information form with the scaled forgetting is the default law),
    // plus the gate after reversals and the e-modification, so that every branch runs.
    AdaptiveGains g = adaptiveGains(arm, Adaptation::kPaper, FrictionVelocity::kMeasured, true);
    const int n = arm.robot->nv();
    g.regressor = Regressor::kDesired;
    g.box.m_bounds.min = 0.0;
    g.box.m_bounds.max = 2.0 * arm.mass;
    g.box.I_bounds.min = 0.0;
    g.box.I_bounds.max = 2.0 * arm.inertia;
    g.box.theta_FS_bounds.min = Matrix::Constant(n, 8, -5.0);
    g.box.theta_FS_bounds.max = Matrix::Constant(n, 8, 5.0);
    g.leakage.leakage = Leakage::kE;
    g.leakage.sigma_m = g.leakage.sigma_I = g.leakage.sigma_FS = g.leakage.sigma_FD = 1e-3;
    g.composite.composite = true;
    g.composite.composite_time_constant = 0.05;
    g.composite.composite_weight = arm.K_S.cwiseInverse();
    g.composite.composite_friction = true;
    const bool information = kind != "adaptive_least_squares";
    g.gain.composite_gain =
        information ? CompositeGain::kInformation : CompositeGain::kLeastSquares;
    g.gain.composite_forgetting = 0.1;
    // the default law's forgetting in information form (docs/method.md (9.5b)); separated:
    g.gain.composite_forgetting_scaled = information;
    // theta_FS's blocks forget 100 times slower ((9.5c)), the filter's signals are linear
    // between samples ((9.3a)) and through the second-order filter ((9.3b)), and the loops'
    // payload events restart m^, I^ ((9.5d)) and hold the rows off for the filter's memory;
    // the instrument Z on the desired state ((9.5e))
    if (kind == "adaptive_separated") {
      g.gain.composite_friction_forgetting = 1e-3;
      g.composite.composite_signal_hold = CompositeHold::kFirstOrder;
      g.composite.composite_filter = CompositeFilterOrder::kSecondOrder;
      g.composite.composite_event_gate = true;
      g.composite.composite_regression = CompositeRegression::kInstrument;
      g.gain.composite_payload_restart = true;
    }
    // the covariance form with W and y on the desired state ((9.5e))
    if (kind == "adaptive_least_squares") {
      g.composite.composite_regression = CompositeRegression::kDesired;
    }
    g.composite.composite_min_speed = Vector::Constant(n, 0.02);
    g.composite.composite_input =
        CompositeInput::kApplied;  // the loops that clip report the applied torque
    return std::make_unique<AdaptiveController>(arm.robot, g, 1e-3);
  }
  // robust adaptation, friction at the desired velocity, the paper's Y_I without C_I
  return std::make_unique<AdaptiveController>(
      arm.robot, adaptiveGains(arm, Adaptation::kRobust, FrictionVelocity::kDesired, false), 1e-3);
}

// A drifting friction with everything on (docs/method.md §12): the thermal model with
// copper loss on every joint, two step events and a wear drift, under the refresh tolerance.
FrictionDrift everyDrift(int n) {
  FrictionDrift drift;
  for (int k = 0; k < n; ++k) {
    JointThermal j;
    j.time_constant = 2.0;  // fast, so that T moves within the test
    j.resistance = 5.0;
    j.copper_loss = 0.01;
    j.beta = {0.0112, 0.0112, 0.0347, 0.0};
    drift.thermal.push_back(j);
    drift.wear.push_back({0.01, 0.01, -0.02, 0.0});
  }
  drift.events = {{0.25, 0, {0.9, 0.9, 0.8, 1.0}}, {0.9, n - 1, {1.1, 1.1, 1.2, 1.0}}};
  drift.refresh_tolerance = 1e-5;  // apfc's (docs/method.md (12.4a)): refreshes skipped too
  return drift;
}

// 10,000 control steps at 1 kHz, 10 plant substeps each (2 with the Rosenbrock step), every
// allocation counted from the first step on (construction excepted). With a tolerance (the
// Rosenbrock step split into 2^k pieces and retried), one cycle of the reference and the
// wrap back to its start (2,201 steps): every phase of the profile, the drift's events at
// 0.25 and 0.9 s, and the split path, which must have run (a substep of more than one
// piece). The split step's code allocates by no piece count (Rosenbrock2Step::advance:
// the saved state and the 2^k steps reuse the step's own vectors), and at 10,000 steps it
// was most of the program's time (docs/build.md, "Build and test times").
void checkNoAllocation(const Arm& arm, const std::string& kind,
                       PlantMethod method = PlantMethod::kSemiImplicitEuler, double tolerance = 0.0,
                       bool drift = false) {
  const int n = arm.robot->nv();
  const ReferenceSamples& ref = arm.reference;
  const Eigen::Index samples = ref.q.rows();
  const int kSteps = tolerance > 0.0 ? static_cast<int>(samples) : 10000;
  const int kSubsteps = method == PlantMethod::kRosenbrock2 ? 2 : 10;
  PinocchioPlant plant(*arm.robot, arm.mass, arm.inertia, arm.friction, 1e-3 / kSubsteps, method);
  plant.setTolerance(tolerance);  // with a tolerance, steps are split and retried
  if (drift) plant.setFrictionDrift(everyDrift(n));
  std::unique_ptr<Controller> controller = makeController(arm, kind);
  plant.reset(ref.q.row(0).transpose(), Vector::Zero(n));
  Vector q_d(n), v_d(n), a_d(n), tau(n);
  double max_error = 0.0;
  bool ok = true;
  long allocations = 0;
  int most_pieces = 1;
  {
    CountAllocations counter;
    for (int k = 0; k < kSteps; ++k) {
      const Eigen::Index row = k % (samples - 1);  // the profile starts and ends at rest
      q_d = ref.q.row(row).transpose();
      v_d = ref.v.row(row).transpose();
      a_d = ref.a.row(row).transpose();
      ok = ok &&
           controller->step(1e-3 * k, plant.q(), plant.v(), q_d, v_d, a_d, tau) == StepStatus::kOk;
      for (int s = 0; s < kSubsteps; ++s) {
        plant.substep(tau);
        most_pieces = std::max(most_pieces, plant.lastPieces());
      }
      max_error = std::max(max_error, (plant.q() - q_d).cwiseAbs().maxCoeff());
    }
    allocations = counter.count();
  }
  const std::string name = arm.name + " " + kind + " (" + plantMethodName(method) +
                           (tolerance > 0.0 ? ", tolerance " + std::to_string(tolerance) : "") +
                           (drift ? ", drifting friction" : "") + ")";
  check(allocations == 0, name + ": " + std::to_string(kSteps) + " control steps, " +
                              std::to_string(kSteps * kSubsteps) + " plant substeps, " +
                              std::to_string(allocations) + " allocations");
  check(ok && std::isfinite(max_error) && max_error < 0.2,
        name + ": the loop tracks (max |e| = " + std::to_string(max_error) + ")");
  if (tolerance > 0.0) {
    check(most_pieces > 1, name + ": the tolerance split substeps (at most " +
                               std::to_string(most_pieces) + " pieces)");
  }
}

// The allocations of one ClosedLoop::run. A divergence is reported through `diverged`
// (its message allocates, so such a run is never counted as a pass).
long allocationsOfRun(ClosedLoop& loop, bool& diverged, const ProgressCallback& progress = {}) {
  CountAllocations counter;
  try {
    loop.run(progress);
  } catch (const SimulationDiverged&) {
    diverged = true;
  }
  return counter.count();
}

// The closed loop itself (ClosedLoop::run) with everything switched on: quantized, noisy
// position, difference velocity through the low-pass, a delay, torque and rate limits, and
// payload events (a swap and a pick-up). Built once (allocations allowed), then run with
// every allocation counted.
void checkNoAllocationInTheRealWorldLoop(const Arm& arm, const std::string& kind,
                                         bool drift = false) {
  const int n = arm.robot->nv();
  PinocchioPlant plant(*arm.robot, arm.mass, arm.inertia, arm.friction, 1e-4);
  if (drift) plant.setFrictionDrift(everyDrift(n));
  std::unique_ptr<Controller> controller = makeController(arm, kind);
  SimulationSettings settings;
  settings.control_period = 1e-3;
  settings.substeps = 10;
  settings.sensing.encoder_resolution = Vector::Constant(n, 2 * M_PI / (1 << 17) / 50);
  settings.sensing.position_noise = Vector::Constant(n, 1e-7);
  settings.sensing.seed = 3;
  settings.sensing.velocity = VelocityEstimate::kDifference;
  settings.sensing.velocity_filter = Vector::Constant(n, 200.0);
  // A one-period delay on the SCARA. The Panda's adaptive law diverges with it (at
  // t = 0.17 s with this sensing, at 2.0 s even with exact sensing: a measured result,
  // apfc.studies.sensing_study), and a diverging run is no allocation test.
  settings.sensing.delay = arm.name == "scara" ? 1 : 0;
  settings.actuation.torque_limit = Vector::Constant(n, 500.0);
  settings.actuation.torque_rate_limit = Vector::Constant(n, 1e5);
  settings.payload_events = {{0.7, 0.5 * arm.mass, 0.5 * arm.inertia, Vector3::Zero()},
                             {1.5, arm.mass, arm.inertia, Vector3::Zero()}};
  SimulationLog log;
  plant.reset(arm.reference.q.row(0).transpose(), Vector::Zero(n));
  ClosedLoop loop(plant, *controller, arm.reference, settings, log);
  bool diverged = false;
  const long allocations = allocationsOfRun(loop, diverged);
  check(!diverged && allocations == 0,
        arm.name + " " + kind + ": the closed loop with sensing, actuation and payload events" +
            (drift ? ", drifting friction, " : ", ") + std::to_string(log.samples) +
            " control steps, " + std::to_string(allocations) + " allocations" +
            (diverged ? " (diverged)" : ""));
  if (drift) {
    // The drift ran: the joints warmed (friction power and copper loss) and the event at
    // 0.25 s scaled joint 0's Fv by 0.8 (its log column 2).
    const Eigen::Index last = log.samples - 1;
    const bool logged =
        log.temperature.rows() == log.samples && log.friction_scales.rows() == log.samples;
    check(logged && log.temperature.row(last).minCoeff() > 20.0 &&
              log.friction_scales(last, 2) < 0.9 * log.friction_scales(0, 2),
          arm.name + " " + kind + ": the drift is in the log (T at the end " +
              (logged ? std::to_string(log.temperature.row(last).minCoeff()) : "?") + ")");
  }
  const double applied_max = log.tau_applied.cwiseAbs().maxCoeff();
  check(applied_max <= 500.0 && !log.q_measured.isApprox(log.q),
        arm.name + " " + kind + ": the loop measured and limited (max |tau| " +
            std::to_string(applied_max) + ")");
}

// The long-run path of the same loop: the reference repeated to three cycles, the sample
// log thinned to every 100th instant, and the statistics streamed per 500-instant window.
void checkNoAllocationInTheStreamingLoop(const Arm& arm, const std::string& kind) {
  const int n = arm.robot->nv();
  PinocchioPlant plant(*arm.robot, arm.mass, arm.inertia, arm.friction, 1e-4);
  std::unique_ptr<Controller> controller = makeController(arm, kind);
  SimulationSettings settings;
  settings.sensing.encoder_resolution = Vector::Constant(n, 2 * M_PI / (1 << 17) / 50);
  settings.sensing.velocity = VelocityEstimate::kDifference;
  settings.sensing.velocity_filter = Vector::Constant(n, 200.0);
  settings.sensing.velocity_lag_compensation = true;  // v^ + delta a_d (docs/method.md §9.2)
  settings.sensing.velocity_lag_order = 2;            // ... - delta_2 j_d (4c)
  settings.actuation.torque_limit = Vector::Constant(n, 500.0);
  const Eigen::Index rows = arm.reference.q.rows();
  settings.samples = 3 * (rows - 1) + 1;
  settings.log_every = 100;
  settings.statistics_window = 500;
  settings.payload_events = {{2.0, 0.5 * arm.mass, 0.5 * arm.inertia, Vector3::Zero()},
                             {4.0, arm.mass, arm.inertia, Vector3::Zero()}};
  SimulationLog log;
  plant.reset(arm.reference.q.row(0).transpose(), Vector::Zero(n));
  ClosedLoop loop(plant, *controller, arm.reference, settings, log);
  bool diverged = false;
  const long allocations = allocationsOfRun(loop, diverged);
  const Eigen::Index expected_rows = (settings.samples - 1) / 100 + 1;
  check(!diverged && allocations == 0 && log.statistics.samples == settings.samples &&
            log.samples == expected_rows &&
            log.statistics.window_samples.sum() == static_cast<double>(settings.samples),
        arm.name + " " + kind + ": the streaming loop (repeated reference, log every 100th, " +
            std::to_string(log.statistics.samples) + " instants, " + std::to_string(log.samples) +
            " rows), " + std::to_string(allocations) + " allocations" +
            (diverged ? " (diverged)" : ""));
}

// A progress call that writes into storage made before the run: the calls, the last time
// and whether the times only increased.
struct ProgressRecord {
  long calls = 0;
  double last = -1.0;
  bool increasing = true;
};

void recordProgress(void* context, double time) {
  auto& record = *static_cast<ProgressRecord*>(context);
  record.increasing = record.increasing && time > record.last;
  record.last = time;
  ++record.calls;
}

// The streaming loop again, with a progress call every 250 instants (the soak's bar): no
// allocation, a call at 250, 500, ... and at the last instant with t_k = k dt, and the run
// bit for bit the one without a progress call.
void checkProgressCall(const Arm& arm, const std::string& kind) {
  const int n = arm.robot->nv();
  SimulationSettings settings;
  settings.sensing.encoder_resolution = Vector::Constant(n, 2 * M_PI / (1 << 17) / 50);
  settings.actuation.torque_limit = Vector::Constant(n, 500.0);
  settings.samples = 2 * (arm.reference.q.rows() - 1) + 1;
  settings.log_every = 100;
  settings.statistics_window = 500;
  settings.payload_events = {{2.0, 0.5 * arm.mass, 0.5 * arm.inertia, Vector3::Zero()}};
  SimulationLog logs[2];
  ProgressRecord record;
  long allocations[2] = {0, 0};
  bool diverged = false;
  for (int with_progress = 0; with_progress < 2; ++with_progress) {
    PinocchioPlant plant(*arm.robot, arm.mass, arm.inertia, arm.friction, 1e-4);
    std::unique_ptr<Controller> controller = makeController(arm, kind);
    plant.reset(arm.reference.q.row(0).transpose(), Vector::Zero(n));
    ClosedLoop loop(plant, *controller, arm.reference, settings, logs[with_progress]);
    const ProgressCallback progress{with_progress ? &recordProgress : nullptr, &record, 250};
    allocations[with_progress] = allocationsOfRun(loop, diverged, progress);
  }
  const Eigen::Index last = settings.samples - 1;
  const long expected_calls = static_cast<long>(last / 250 + (last % 250 != 0 ? 1 : 0));
  const SimulationLog& a = logs[0];
  const SimulationLog& b = logs[1];
  const bool same = a.q == b.q && a.tau_applied == b.tau_applied && a.estimates == b.estimates &&
                    a.statistics.window_abs_error == b.statistics.window_abs_error &&
                    a.statistics.torque_variation == b.statistics.torque_variation;
  check(!diverged && allocations[1] == 0 && record.calls == expected_calls && record.increasing &&
            record.last == static_cast<double>(last) * settings.control_period && same,
        arm.name + " " + kind + ": the progress call (" + std::to_string(record.calls) + " of " +
            std::to_string(expected_calls) + " calls, last at " + std::to_string(record.last) +
            " s, " + std::to_string(allocations[1]) + " allocations, " +
            (same ? "the same run" : "a different run") + ")");
}

bool sameBits(const Vector& a, const Vector& b) {
  return a.size() == b.size() && std::equal(a.data(), a.data() + a.size(), b.data(),
                                            [](double x, double y) { return x == y; });
}

// Non-finite measurements: status, a finite (the last valid) torque, untouched state.
void checkNonFiniteMeasurement(const Arm& arm, const std::string& kind) {
  const int n = arm.robot->nv();
  const std::unique_ptr<Controller> seen_ptr = makeController(arm, kind);
  const std::unique_ptr<Controller> twin_ptr = makeController(arm, kind);
  Controller& seen = *seen_ptr;
  Controller& twin = *twin_ptr;
  PinocchioPlant plant(*arm.robot, arm.mass, arm.inertia, arm.friction, 1e-4);
  const ReferenceSamples& ref = arm.reference;
  plant.reset(ref.q.row(0).transpose(), Vector::Zero(n));
  Vector q_d(n), v_d(n), a_d(n), tau(n), tau_twin(n), bad_tau(n), q_bad(n), v_bad(n);
  Vector estimates(seen.numEstimates()), estimates_after(seen.numEstimates());
  Vector estimates_twin(seen.numEstimates()), S_before(n);
  const double nan = std::nan(""), inf = HUGE_VAL;
  bool statuses = true, torques = true, untouched = true, identical = true;
  long allocations = 0;
  {
    CountAllocations counter;
    for (int k = 0; k < 1500; ++k) {
      q_d = ref.q.row(k).transpose();
      v_d = ref.v.row(k).transpose();
      a_d = ref.a.row(k).transpose();
      if (k >= 500 && k % 100 == 0) {  // a burst of bad samples before this step's good one
        seen.writeEstimates(estimates);
        S_before = seen.S();
        const double bad_values[] = {nan, inf, -inf};
        for (int b = 0; b < 3; ++b) {
          q_bad = plant.q();
          v_bad = plant.v();
          (b % 2 == 0 ? q_bad : v_bad)[(k / 100 + b) % n] = bad_values[b];
          const StepStatus status = seen.step(1e-3 * k, q_bad, v_bad, q_d, v_d, a_d, bad_tau);
          statuses = statuses && status == StepStatus::kNonFiniteMeasurement;
          torques = torques && bad_tau.allFinite() && sameBits(bad_tau, tau);
        }
        seen.writeEstimates(estimates_after);
        untouched =
            untouched && sameBits(estimates, estimates_after) && sameBits(S_before, seen.S());
      }
      seen.step(1e-3 * k, plant.q(), plant.v(), q_d, v_d, a_d, tau);
      twin.step(1e-3 * k, plant.q(), plant.v(), q_d, v_d, a_d, tau_twin);
      seen.writeEstimates(estimates);
      twin.writeEstimates(estimates_twin);
      identical = identical && sameBits(tau, tau_twin) && sameBits(estimates, estimates_twin);
      for (int s = 0; s < 10; ++s) plant.substep(tau);
    }
    allocations = counter.count();
  }
  // Before the first valid step the safe output is zero.
  const std::unique_ptr<Controller> fresh = makeController(arm, kind);
  q_bad = plant.q();
  q_bad[0] = nan;
  bad_tau.setConstant(1.0);
  const StepStatus first = fresh->step(0.0, q_bad, plant.v(), q_d, v_d, a_d, bad_tau);
  const std::string what = arm.name + " " + kind + ": ";
  check(statuses && first == StepStatus::kNonFiniteMeasurement,
        what + "NaN/inf in q or q' returns kNonFiniteMeasurement");
  check(torques && bad_tau.isZero(0.0),
        what + "the torque stays finite (the last valid one; zero before any)");
  check(untouched, what + "estimates and S are untouched by bad samples");
  check(identical, what + "afterwards it matches a controller that never saw them, bit for bit");
  check(allocations == 0,
        what + "no allocation on bad samples either (" + std::to_string(allocations) + ")");
}

double relativeError(const Vector& a, const Vector& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1.0, b.cwiseAbs().maxCoeff());
}

// The O(n) regressors against the matrices of (4), at random states.
void checkRegressors(const Arm& arm) {
  const int n = arm.robot->nv();
  DynamicsWorkspace ws(*arm.robot);
  ws.pass.keep_momentum_terms = true;  // the momentum pass reads I_k v_k and J' from the pass
  PayloadTerms terms(n);
  PayloadRegressors Y(n), Y_paper(n), Y_payload(n);
  Matrix momentum(n, 3), bias(n, 3);
  std::srand(7);
  double worst = 0.0, worst_momentum = 0.0;
  bool payload_alone_same = true;
  for (int trial = 0; trial < 20; ++trial) {
    const Vector q = arm.reference.q.row(trial * 100).transpose() + 0.3 * Vector::Random(n);
    const Vector v = 2.0 * Vector::Random(n), vr = 2.0 * Vector::Random(n),
                 ar = 5.0 * Vector::Random(n);
    computePayloadTerms(*arm.robot, ws, q, v, terms);
    computePayloadRegressors(*arm.robot, ws, q, v, vr, ar, Y);
    computePayloadRegressors(*arm.robot, ws, q, v, vr, ar, Y_paper, false);
    worst = std::max({worst, relativeError(Y.Y_R, terms.H_R * ar + terms.C_R * vr + terms.D_R),
                      relativeError(Y.Y_m, terms.H_m * ar + terms.C_m * vr + terms.D_m),
                      relativeError(Y.Y_I, terms.H_I * ar + terms.C_I * vr),
                      relativeError(Y_paper.Y_I, terms.H_I * ar), relativeError(Y_paper.Y_R, Y.Y_R),
                      relativeError(Y_paper.Y_m, Y.Y_m)});
    computePayloadRegressors(*arm.robot, ws, q, v, vr, ar, Y_payload, true, false);
    payload_alone_same = payload_alone_same && (Y_payload.Y_m.array() == Y.Y_m.array()).all() &&
                         (Y_payload.Y_I.array() == Y.Y_I.array()).all();
    computePayloadRegressors(*arm.robot, ws, q, v, vr, ar, Y);
    computePayloadMomentum(*arm.robot, ws, v, momentum, bias);
    const Vector D_I = Vector::Zero(n);
    worst_momentum = std::max({worst_momentum, relativeError(momentum.col(0), terms.H_R * v),
                               relativeError(momentum.col(1), terms.H_m * v),
                               relativeError(momentum.col(2), terms.H_I * v),
                               relativeError(bias.col(0), terms.D_R - terms.C_R.transpose() * v),
                               relativeError(bias.col(1), terms.D_m - terms.C_m.transpose() * v),
                               relativeError(bias.col(2), D_I - terms.C_I.transpose() * v)});
  }
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.1e", worst);
  check(worst < 1e-10,
        arm.name + ": regressors equal H ar + C vr + D of the terms (" + buffer + ")");
  check(payload_alone_same, arm.name + ": Y_m, Y_I without Y_R are the same bit for bit");
  std::snprintf(buffer, sizeof buffer, "%.1e", worst_momentum);
  check(worst_momentum < 1e-10,
        arm.name + ": the momentum pass equals H v and D - C^T v of the terms (" + buffer + ")");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s SCARA_URDF [PANDA_URDF [scara|panda]]\n", argv[0]);
    return 2;
  }
  const std::string only = argc > 3 ? argv[3] : "";
  if (!only.empty() && only != "scara" && only != "panda") {
    std::fprintf(stderr, "error: the arm must be scara or panda, not '%s'\n", only.c_str());
    return 2;
  }
  int part = 0, parts = 1;
  char rest = 0;
  if (argc > 4 && (std::sscanf(argv[4], "%d/%d%c", &part, &parts, &rest) != 2 || parts < 1 ||
                   part < 0 || part >= parts)) {
    std::fprintf(stderr, "error: the part must be K/N with 0 <= K < N, not '%s'\n", argv[4]);
    return 2;
  }
  try {
    checkTheCounterWorks();
    std::vector<Arm> arms;
    if (only != "panda") arms.push_back(scara(argv[1]));
    if (argc > 2 && only != "scara") arms.push_back(panda(argv[2]));
    for (const Arm& arm : arms) {
      int index = -1;
      for (const char* kind : {"pid", "model_based", "friction_feedforward", "adaptive",
                               "adaptive_robust_desired_noCI", "adaptive_least_squares",
                               "adaptive_information", "adaptive_separated"}) {
        if (++index % parts != part) continue;
        checkNoAllocation(arm, kind);
        checkNoAllocation(arm, kind, PlantMethod::kRosenbrock2);
        checkNoAllocation(arm, kind, PlantMethod::kRosenbrock2, 1e-6);
        checkNoAllocationInTheRealWorldLoop(arm, kind);
        checkNoAllocation(arm, kind, PlantMethod::kSemiImplicitEuler, 0.0, true);
        checkNoAllocation(arm, kind, PlantMethod::kRosenbrock2, 1e-6, true);
        checkNoAllocationInTheRealWorldLoop(arm, kind, true);
        checkNoAllocationInTheStreamingLoop(arm, kind);
        checkProgressCall(arm, kind);
        checkNonFiniteMeasurement(arm, kind);
      }
      if (part == 0) checkRegressors(arm);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  std::printf("%s\n", g_failures ? "FAILED" : "all checks passed");
  return g_failures ? 1 : 0;
}
