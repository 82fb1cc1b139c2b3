// The C++ API's input checks (issue 18), without Python: each reproducer of a crash or of
// a silent wrong result throws apfc::InvalidArgument (or gives the StepStatus that names
// it), and the same call with good input still works. Under `make test-asan` this program
// runs with AddressSanitizer and UndefinedBehaviorSanitizer, which turn any read past a
// buffer into a failure.
//
// Usage: apfc_test_input_checks SCARA_URDF. Exit status 0 when every check passes.
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <memory>
#include <string>

#include "apfc/checks.hpp"
#include "apfc/control/adaptive_controller.hpp"
#include "apfc/control/pid_controller.hpp"
#include "apfc/sim/pinocchio_plant.hpp"
#include "apfc/sim/sensing.hpp"
#include "apfc/sim/simulation.hpp"
#include "apfc/sim/trajectory.hpp"

namespace {

using namespace apfc;

int g_failures = 0;

void expect(bool ok, const std::string& what) {
  std::printf("%s %s\n", ok ? "ok  " : "FAIL", what.c_str());
  if (!ok) ++g_failures;
}

// True when `call` throws apfc::InvalidArgument whose message holds `name` and no newline.
bool throwsNaming(const std::function<void()>& call, const std::string& name) {
  try {
    call();
  } catch (const InvalidArgument& error) {
    const std::string message = error.what();
    const bool ok =
        message.find(name) != std::string::npos && message.find('\n') == std::string::npos;
    if (!ok) std::printf("     message: %s\n", message.c_str());
    return ok;
  } catch (const std::exception& error) {
    std::printf("     another exception: %s\n", error.what());
    return false;
  }
  return false;
}

AdaptiveGains unitGains(int n, bool least_squares) {
  AdaptiveGains g;
  g.Lambda = Vector::Constant(n, 5.0);
  g.K_S = Vector::Constant(n, 10.0);
  g.Phi = Vector::Constant(n, 0.05);
  g.D_FM = Vector::Constant(n, 0.1);
  g.gamma_m = 2.0;
  g.gamma_I = 3.0;
  g.Gamma_FS = Matrix::Constant(n, 8, 1.5);
  g.Gamma_FD = Matrix::Constant(n, 2, 0.5);
  g.v_sw = Matrix::Constant(n, 2, 0.05);
  if (least_squares) {
    g.composite.composite = true;
    g.composite.composite_time_constant = 0.05;
    g.composite.composite_friction = true;
    g.gain.composite_gain = CompositeGain::kLeastSquares;
  }
  return g;
}

AdaptiveEstimates estimatesWithRows(int rows) {
  AdaptiveEstimates e(rows);
  e.m = 1.0;
  e.I = 0.1;
  e.theta_FS.setOnes();
  e.theta_FD.setOnes();
  return e;
}

void checkEstimateRows(const std::shared_ptr<const RobotModel>& robot) {
  const int n = robot->nv();
  for (const bool least_squares : {false, true}) {
    const AdaptiveController c(robot, unitGains(n, least_squares), 1e-3);
    const std::string law = least_squares ? "least-squares" : "gradient";
    for (const int rows : {0, 1, n - 1, n + 1, 1000}) {
      expect(throwsNaming([&] { (void)c.parameterLyapunov(estimatesWithRows(rows)); }, "truth"),
             law + " parameterLyapunov refuses a truth with " + std::to_string(rows) + " rows");
    }
    // At the zero start: m^2/(2 gamma_m) + I^2/(2 gamma_I) + 1/2 sum theta^2 / Gamma.
    const double expected = 1.0 / 4.0 + 0.01 / 6.0 + 0.5 * n * (8 / 1.5 + 2 / 0.5);
    const double V = c.parameterLyapunov(estimatesWithRows(n));
    expect(std::abs(V - expected) <= 1e-9 * expected,
           law + " parameterLyapunov with nv rows: " + std::to_string(V));
  }
}

void checkClosedLoopTruth(const std::shared_ptr<const RobotModel>& robot) {
  const int n = robot->nv();
  PinocchioPlant plant(*robot, 1.0, 0.01, {}, 1e-4);
  AdaptiveController c(robot, unitGains(n, false), 1e-3);
  ReferenceSamples reference{RowMatrix::Zero(5, n), RowMatrix::Zero(5, n), RowMatrix::Zero(5, n)};
  SimulationSettings settings;
  SimulationLog log;
  for (const int rows : {0, n + 1, 1000}) {
    const AdaptiveEstimates truth = estimatesWithRows(rows);
    expect(
        throwsNaming([&] { runClosedLoop(plant, c, reference, settings, log, &truth); }, "truth"),
        "runClosedLoop refuses a truth with " + std::to_string(rows) + " rows");
  }
  settings.samples = Eigen::Index(1) << 40;
  expect(throwsNaming([&] { runClosedLoop(plant, c, reference, settings, log); }, "GiB"),
         "runClosedLoop refuses 2^40 samples (the logs' size)");
  settings.samples = 0;
  settings.control_period = 1e308;
  expect(throwsNaming([&] { runClosedLoop(plant, c, reference, settings, log); }, "control_period"),
         "runClosedLoop refuses control_period = 1e308");
}

void checkModels() {
  expect(
      throwsNaming([] { RobotModel(pinocchio::Model(), "universe", Vector3::Zero()); }, "nv = 0"),
      "RobotModel refuses a model with no joints");
}

void checkCountsAndSteps(const std::shared_ptr<const RobotModel>& robot) {
  expect(throwsNaming([] { Sensing(SensingSettings(), -1, 1e-3); }, "nv"), "Sensing nv = -1");
  expect(throwsNaming([] { Actuation(ActuationSettings(), -1, 0, 1e-3); }, "nv"),
         "Actuation nv = -1");
  expect(throwsNaming([] { Actuation(ActuationSettings(), 2, -1, 1e-3); }, "delay"),
         "Actuation delay = -1");
  expect(throwsNaming([] { Actuation(ActuationSettings(), 2, 1000000000, 1e-3); }, "delay"),
         "Actuation delay = 1e9");
  for (const double step : {1e308, -1.0, 0.0, std::numeric_limits<double>::quiet_NaN()}) {
    expect(throwsNaming([&] { PinocchioPlant(*robot, 1.0, 0.01, {}, step); }, "plant step"),
           "PinocchioPlant refuses step " + check::number(step));
  }
  const DirectionalFriction side{1.0, 1.5, 0.05, 0.4};
  const LuGre lugre(1e4, 100.0, side, side);
  expect(throwsNaming([&] { (void)lugre.stepZ(0.0, 0.1, -1.0); }, "h"), "stepZ refuses h < 0");
  expect(throwsNaming([&] { (void)lugre.linearizeStep(0.0, 0.1, -1.0); }, "h"),
         "linearizeStep refuses h = -1");
  expect(lugre.stepZ(1e-5, 0.3, 0.0) == 1e-5, "stepZ over h = 0 is the identity");
  expect(throwsNaming([&] { LuGre(1e4, 100.0, {1.0, 1.5, 5e-324, 0.4}, side); }, "vs"),
         "LuGre refuses vs = 5e-324");
  expect(
      throwsNaming([] { (void)backAndForth(Vector::Zero(2), Vector::Ones(2), 1e6, 1e-9); }, "GiB"),
      "backAndForth refuses 1e15 samples");
}

void checkStepStatuses(const std::shared_ptr<const RobotModel>& robot) {
  const int n = robot->nv();
  AdaptiveController c(robot, unitGains(n, false), 1e-3);
  const Vector q = Vector::Constant(n, 0.1), v = Vector::Constant(n, 0.2);
  const Vector zero = Vector::Zero(n);
  Vector tau(n), q_bad = zero;
  q_bad[0] = std::numeric_limits<double>::quiet_NaN();
  expect(
      c.step(0.0, q, v, q_bad, zero, zero, tau) == StepStatus::kNonFiniteReference && tau.isZero(),
      "a NaN q_d gives kNonFiniteReference and the last (zero) torque");
  Vector a_bad = zero;
  a_bad[0] = std::numeric_limits<double>::infinity();
  expect(c.step(0.0, q, v, zero, zero, a_bad, tau) == StepStatus::kNonFiniteReference,
         "an inf a_d gives kNonFiniteReference");
  const Vector v_huge = Vector::Constant(n, 1e308);
  expect(c.step(0.0, q, v_huge, zero, zero, zero, tau) == StepStatus::kInputOutOfRange,
         "v = 1e308 gives kInputOutOfRange");
  Vector flat(c.numEstimates());
  c.writeEstimates(flat);
  expect(flat.isZero(), "... and leaves the estimates at their start");
  expect(c.step(1e-3, q, v, zero, zero, zero, tau) == StepStatus::kOk && tau.allFinite(),
         "the next valid step is ok and finite");
  PidGains pid;
  pid.Kp = Vector::Constant(n, 1e308);
  pid.Kd = Vector::Ones(n);
  pid.Ki = Vector::Zero(n);
  pid.integral_limit = Vector::Constant(n, std::numeric_limits<double>::infinity());
  PidController overflowing(pid, 1e-3);
  expect(overflowing.step(0.0, Vector::Constant(n, 10.0), zero, zero, zero, zero, tau) ==
                 StepStatus::kNonFiniteTorque &&
             tau.isZero(),
         "an overflowing torque gives kNonFiniteTorque and the last (zero) torque");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s SCARA_URDF\n", argv[0]);
    return 2;
  }
  const auto robot = std::make_shared<const RobotModel>(
      RobotModel::fromUrdf(argv[1], "tool_flange", Vector3::Zero()));
  checkEstimateRows(robot);
  checkClosedLoopTruth(robot);
  checkModels();
  checkCountsAndSteps(robot);
  checkStepStatuses(robot);
  std::printf("%s\n", g_failures == 0 ? "all input checks passed" : "FAILURES");
  return g_failures == 0 ? 0 : 1;
}
