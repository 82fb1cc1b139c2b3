// Real-time safety of the MuJoCo plant (cpp/include/apfc/sim/mujoco_plant.hpp), checked
// without Python, on a small arm written here in MJCF (two hinges and a slide, with LuGre
// friction on every joint and a payload body):
//
//  1. after construction, MujocoPlant::substep, massMatrix and setPayload perform no heap
//     allocation: malloc and friends are replaced in this program (as in test_realtime.cpp)
//     and count every call while a PD loop runs 2,000 control periods of 10 substeps, with
//     a payload event every 100 periods;
//  2. a payload event changes the mass matrix by exactly what the payload adds: H(m, I, c) -
//     H(0, 0, c) is linear in (m, I), so H(2m, 2I) - H(m, I) = H(m, I) - H(0, 0) (to round-off);
//  3. a bad acceleration (a torque of 1e200) is a divergence: v holds NaN afterwards, and the
//     state is not silently reset by MuJoCo to its initial configuration;
//  4. given the SCARA's URDF and its MJCF (apfc.simulation.mujoco_model.build_mjcf of the same arm
//  with
//     the paper's payload; make test-cpp writes it): the adaptive controller of the paper
//     scenario drives the MuJoCo plant 10,000 control steps with no allocation, and the
//     trajectory is the Pinocchio plant's under the same controller (to 1e-9 rad).
//
// Usage: apfc_test_mujoco_realtime [SCARA_URDF SCARA_MJCF]. Exit status 0 when every check
// passes.
#include <malloc.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <fstream>
#include <memory>
#include <sstream>

#include "apfc/control/adaptive_controller.hpp"
#include "apfc/sim/mujoco_plant.hpp"
#include "apfc/sim/pinocchio_plant.hpp"
#include "apfc/sim/trajectory.hpp"

#include "counting_allocator.hpp"

namespace {

using namespace apfc;

using apfc_test::check;
using apfc_test::CountAllocations;
using apfc_test::g_failures;

std::string sci(double x) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.2e", x);
  return text;
}

const char* kArm = R"(
<mujoco model="test_arm">
  <compiler angle="radian" inertiafromgeom="false" balanceinertia="false" boundmass="0"
            boundinertia="0" autolimits="true"/>
  <option timestep="1e-4" integrator="implicitfast" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="link1" pos="0 0 0.5">
      <inertial pos="0.2 0 0" mass="3" fullinertia="0.02 0.05 0.05 0 0 0"/>
      <joint name="j1" type="hinge" axis="0 0 1" armature="0.01"/>
      <body name="link2" pos="0.4 0 0">
        <inertial pos="0.15 0 0" mass="2" fullinertia="0.01 0.02 0.02 0 0 0"/>
        <joint name="j2" type="hinge" axis="0 1 0"/>
        <body name="link3" pos="0.3 0 0">
          <inertial pos="0 0 -0.05" mass="1" fullinertia="0.004 0.004 0.001 0 0 0"/>
          <joint name="j3" type="slide" axis="0 0 1"/>
          <body name="payload" pos="0 0 -0.1">
            <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
)";

std::vector<LuGre> friction() {
  const DirectionalFriction side{0.5, 0.8, 0.05, 0.2};
  return std::vector<LuGre>(3, LuGre(1e4, 100.0, side, side));
}

// A PD law towards a moving set point plus constant gravity help: the state keeps changing
// (sliding and sticking), so the loop exercises every branch of the friction step.
void runLoop(MujocoPlant& plant, int periods, Vector& tau, Vector& q_d) {
  for (int k = 0; k < periods; ++k) {
    const double t = 1e-3 * k;
    q_d[0] = 0.5 * std::sin(2.0 * t);
    q_d[1] = 0.3 * std::sin(3.0 * t);
    q_d[2] = 0.05 * std::sin(1.0 * t);
    tau = 200.0 * (q_d - plant.q()) - 20.0 * plant.v();
    tau[2] -= 9.81 * 2.0;
    for (int s = 0; s < 10; ++s) plant.substep(tau);
    if (k % 10 == 0) {
      volatile double sink = plant.massMatrix()(0, 0);
      (void)sink;
    }
    if (k % 100 == 50) plant.setPayload(0.5 + (k % 300) * 0.01, 0.002, Vector3(0.0, 0.01, -0.02));
  }
}

void checkNoAllocation(PlantMethod method = PlantMethod::kSemiImplicitEuler) {
  MujocoPlant plant(kArm, {"j1", "j2", "j3"}, friction(), 1e-4, "payload", method);
  Vector tau = Vector::Zero(3), q_d = Vector::Zero(3);
  plant.reset(Vector::Zero(3), Vector::Zero(3));
  runLoop(plant, 10, tau, q_d);  // warm up
  long allocations = 0;
  {
    CountAllocations counter;
    runLoop(plant, 2000, tau, q_d);
    allocations = counter.count();
  }
  check(plant.v().allFinite() && plant.q().allFinite(), "the loop stays finite");
  check(allocations == 0, std::string("MuJoCo plant (") + plantMethodName(method) +
                              "): 20,000 substeps, 200 mass matrices and 20 payload events "
                              "allocate nothing (" +
                              std::to_string(allocations) + ")");
  // The counter must see allocations, or a zero would prove nothing.
  long seen = 0;
  {
    CountAllocations counter;
    MujocoPlant other(kArm, {"j1", "j2", "j3"}, friction(), 1e-4, "payload");
    seen = counter.count();
  }
  check(seen > 0,
        "the counter sees the plant's construction allocate (" + std::to_string(seen) + ")");
}

void checkPayloadEventIsLinear() {
  MujocoPlant plant(kArm, {"j1", "j2", "j3"}, {}, 1e-4, "payload");
  const Vector q = (Vector(3) << 0.3, -0.7, 0.08).finished();
  plant.reset(q, Vector::Zero(3));
  const Vector3 c(0.02, -0.01, 0.04);
  const double m = 1.7, I = 0.013;
  plant.setPayload(0.0, 0.0, c);
  const Matrix H0 = plant.massMatrix();
  plant.setPayload(m, I, c);
  const Matrix H1 = plant.massMatrix();
  plant.setPayload(2 * m, 2 * I, c);
  const Matrix H2 = plant.massMatrix();
  const double error = ((H2 - H1) - (H1 - H0)).cwiseAbs().maxCoeff();
  check(error < 1e-12 && (H1 - H0).cwiseAbs().maxCoeff() > 1e-2,
        "a payload event changes H linearly in (m, I) (error " + sci(error) + ")");
  check(plant.q().isApprox(q) && plant.v().isZero(), "a payload event keeps the state");
}

void checkBadAccelerationIsDivergence() {
  MujocoPlant plant(kArm, {"j1", "j2", "j3"}, friction(), 1e-4, "payload");
  const Vector q = (Vector(3) << 0.3, -0.7, 0.08).finished();
  plant.reset(q, Vector::Zero(3));
  plant.substep(Vector::Constant(3, 1e200));
  check(!plant.v().allFinite(), "a bad acceleration leaves NaN in v");
  check(!(plant.q().array() == 0.0).all(),
        "and MuJoCo did not reset the state to its initial configuration (q = 0)");
}

Vector vec(std::initializer_list<double> x) {
  Vector out(static_cast<Eigen::Index>(x.size()));
  Eigen::Index i = 0;
  for (double value : x) out[i++] = value;
  return out;
}

// The paper scenario (src/apfc/scenario/shipped/paper_scara.toml), as in test_realtime.cpp.
std::vector<LuGre> scaraFriction() {
  auto lugre = [](double s0, double s1, DirectionalFriction pos, DirectionalFriction neg) {
    return LuGre(s0, s1, pos, neg);
  };
  return {lugre(1e4, 300, {0.60, 0.90, 0.05, 0.40}, {0.66, 0.99, 0.06, 0.44}),
          lugre(5e3, 80, {0.30, 0.45, 0.05, 0.20}, {0.34, 0.50, 0.05, 0.22}),
          lugre(2e5, 1500, {3.0, 4.5, 0.01, 8.0}, {3.5, 5.2, 0.01, 9.0}),
          lugre(300, 5, {0.030, 0.045, 0.1, 0.010}, {0.034, 0.050, 0.1, 0.011})};
}

AdaptiveController scaraController(const std::shared_ptr<const RobotModel>& robot) {
  AdaptiveGains g;
  g.Lambda = Vector::Constant(4, 25.0);
  g.K_S = vec({120, 15, 150, 1});
  g.Phi = vec({0.015, 0.06, 0.06, 0.09});
  g.D_FM = vec({0.9, 0.45, 4.5, 0.045});
  g.gamma_m = 10.0;
  g.gamma_I = 0.5;
  g.Gamma_FS = Matrix::Constant(4, 8, 10.0);
  g.Gamma_FD = Matrix::Constant(4, 2, 1.0);
  g.v_sw = Matrix::Constant(4, 2, 0.05);
  g.adaptation = Adaptation::kPaper;
  g.friction_velocity = FrictionVelocity::kMeasured;
  g.include_C_I = true;
  return AdaptiveController(robot, g, 1e-3);
}

// Runs `steps` control periods of the back-and-forth reference; returns the q log.
Matrix closedLoop(Plant& plant, Controller& controller, const ReferenceSamples& ref, int steps,
                  long* allocations) {
  const int n = plant.nv();
  const Eigen::Index samples = ref.q.rows();
  plant.reset(ref.q.row(0).transpose(), Vector::Zero(n));
  Vector q_d(n), v_d(n), a_d(n), tau(n);
  Matrix q_log(n, steps);
  CountAllocations counter;
  for (int k = 0; k < steps; ++k) {
    const Eigen::Index row = k % (samples - 1);  // the profile starts and ends at rest
    q_d = ref.q.row(row).transpose();
    v_d = ref.v.row(row).transpose();
    a_d = ref.a.row(row).transpose();
    controller.step(1e-3 * k, plant.q(), plant.v(), q_d, v_d, a_d, tau);
    for (int s = 0; s < 10; ++s) plant.substep(tau);
    q_log.col(k) = plant.q();
  }
  *allocations = counter.count();
  return q_log;
}

void checkScaraClosedLoop(const std::string& urdf, const std::string& mjcf_path) {
  std::ifstream file(mjcf_path);
  std::stringstream mjcf;
  mjcf << file.rdbuf();
  check(file.good() && !mjcf.str().empty(), "read the SCARA's MJCF " + mjcf_path);
  auto robot = std::make_shared<const RobotModel>(
      RobotModel::fromUrdf(urdf, "tool_flange", Vector3::Zero()));
  const ReferenceSamples ref =
      backAndForth(vec({-0.5, 0.6, 0.05, -1.0}), vec({1.0, -1.2, 0.1, 2.0}), 2.2, 1e-3);
  constexpr int kSteps = 10000;
  MujocoPlant mujoco(mjcf.str(), {"joint1", "joint2", "joint3", "joint4"}, scaraFriction(), 1e-4,
                     "apfc_payload");
  PinocchioPlant pinocchio(*robot, 2.34, 0.0243, scaraFriction(), 1e-4);
  AdaptiveController on_mujoco = scaraController(robot), on_pinocchio = scaraController(robot);
  long allocations = 0, unused = 0;
  const Matrix q_mujoco = closedLoop(mujoco, on_mujoco, ref, kSteps, &allocations);
  const Matrix q_pinocchio = closedLoop(pinocchio, on_pinocchio, ref, kSteps, &unused);
  check(allocations == 0,
        "SCARA, adaptive controller on the MuJoCo plant: 10,000 control steps, "
        "100,000 substeps, " +
            std::to_string(allocations) + " allocations");
  const double difference = (q_mujoco - q_pinocchio).cwiseAbs().maxCoeff();
  const double tracking =
      (q_mujoco.col(kSteps - 1) - ref.q.row((kSteps - 1) % (ref.q.rows() - 1)).transpose())
          .cwiseAbs()
          .maxCoeff();
  check(std::isfinite(difference) && difference < 1e-9 && tracking < 0.2,
        "and its trajectory is the Pinocchio plant's (max difference " + sci(difference) + " rad)");
}

}  // namespace

int main(int argc, char** argv) {
  checkNoAllocation();
  checkNoAllocation(PlantMethod::kRosenbrock2);
  checkPayloadEventIsLinear();
  checkBadAccelerationIsDivergence();
  if (argc >= 3) {
    checkScaraClosedLoop(argv[1], argv[2]);
  } else {
    std::printf("skip the SCARA closed loop (no URDF and MJCF given)\n");
  }
  std::printf("%s\n", g_failures ? "FAILED" : "all checks passed");
  return g_failures ? 1 : 0;
}
