// Embedding the apfc core in a C++ program, without Python: the paper's experiment on the
// SCARA (src/apfc/scenario/shipped/paper_scara.toml, its values written out here).
//
//   - the arm from its URDF, the payload at the tool flange (RobotModel::fromUrdf);
//   - the simulated robot: the arm with its true payload and LuGre friction on every joint
//     (PinocchioPlant), stepped at 10 kHz;
//   - the adaptive controller (AdaptiveController), sampled at 1 kHz with zero-order hold;
//   - the back-and-forth reference of the paper (backAndForth), 2.2 s;
//   - a fixed-rate loop written out by hand, as a real-time thread would run it: one
//     controller step, then 10 plant substeps. Nothing in it allocates.
//
// It prints E_A = 1/(n T) int sum_i |e_i| dt (trapezoidal rule on the control samples, as
// apfc.simulation.metrics), the final estimates, and how much of each 1 ms period the computation
// took. `apfc simulate src/apfc/scenario/shipped/paper_scara.toml` gives the same E_A.
//
// Usage: apfc_scara_adaptive [path/to/scara.urdf]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "apfc/control/adaptive_controller.hpp"
#include "apfc/sim/pinocchio_plant.hpp"
#include "apfc/sim/trajectory.hpp"

#ifndef APFC_SCARA_URDF
#define APFC_SCARA_URDF "src/apfc/robot/builtin/data/scara.urdf"
#endif

namespace {

using namespace apfc;

Vector vec(std::initializer_list<double> x) {
  Vector out(static_cast<Eigen::Index>(x.size()));
  Eigen::Index i = 0;
  for (double value : x) out[i++] = value;
  return out;
}

// One row per joint of a per-joint gain, repeated over `width` columns.
Matrix rows(const Vector& per_joint, int width) { return per_joint.replicate(1, width); }

}  // namespace

int main(int argc, char** argv) {
  const std::string urdf = argc > 1 ? argv[1] : APFC_SCARA_URDF;
  try {
    // --- description (allocates; done once) ---------------------------------------------
    auto robot = std::make_shared<const RobotModel>(
        RobotModel::fromUrdf(urdf, "tool_flange", Vector3::Zero()));
    const int n = robot->nv();

    // The true payload and friction, unknown to the controller. LuGre(sigma0, sigma1,
    // {Fc, Fs, vs, Fv} for v >= 0, {...} for v < 0).
    const double mass = 2.34, inertia = 0.0243;
    const std::vector<LuGre> friction{
        LuGre(1e4, 300, {0.60, 0.90, 0.05, 0.40}, {0.66, 0.99, 0.06, 0.44}),
        LuGre(5e3, 80, {0.30, 0.45, 0.05, 0.20}, {0.34, 0.50, 0.05, 0.22}),
        LuGre(2e5, 1500, {3.0, 4.5, 0.01, 8.0}, {3.5, 5.2, 0.01, 9.0}),
        LuGre(300, 5, {0.030, 0.045, 0.1, 0.010}, {0.034, 0.050, 0.1, 0.011})};
    const double control_period = 1e-3, duration = 2.2;
    const int substeps = 10;
    PinocchioPlant plant(*robot, mass, inertia, friction, control_period / substeps);

    AdaptiveGains gains;
    gains.Lambda = Vector::Constant(n, 25.0);
    gains.K_S = vec({120, 15, 150, 1});
    gains.Phi = vec({0.015, 0.06, 0.06, 0.09});
    gains.D_FM = vec({0.9, 0.45, 4.5, 0.045});
    gains.gamma_m = 100.0;
    gains.gamma_I = 2.0;
    gains.Gamma_FS = rows(vec({50, 20, 2000, 1}), 8);
    gains.Gamma_FD = rows(vec({10, 10, 100, 1}), 2);
    gains.v_sw = Matrix::Constant(n, 2, 0.05);
    AdaptiveController controller(robot, gains, control_period);

    const ReferenceSamples ref = backAndForth(vec({-0.5, 0.6, 0.05, -1.0}),
                                              vec({1.0, -1.2, 0.1, 2.0}), duration, control_period);
    const Eigen::Index samples = ref.q.rows();
    plant.reset(ref.q.row(0).transpose(), Vector::Zero(n));

    // --- the fixed-rate loop (no allocation from here on) --------------------------------
    Vector q_d(n), v_d(n), a_d(n), tau(n), abs_error(n), previous_error(n);
    Vector integral = Vector::Zero(n);
    int bad_measurements = 0;
    double busy_max = 0.0, busy_total = 0.0;
    for (Eigen::Index k = 0; k < samples; ++k) {
      const auto start = std::chrono::steady_clock::now();
      q_d = ref.q.row(k).transpose();
      v_d = ref.v.row(k).transpose();
      a_d = ref.a.row(k).transpose();
      // On a robot: read q, q' from the encoders here. A NaN or inf in them gives
      // kNonFiniteMeasurement and the last valid torque; the estimates are kept.
      if (controller.step(static_cast<double>(k) * control_period, plant.q(), plant.v(), q_d, v_d,
                          a_d, tau) != StepStatus::kOk) {
        ++bad_measurements;
      }
      abs_error = (plant.q() - q_d).cwiseAbs();
      if (k > 0) integral += 0.5 * control_period * (abs_error + previous_error);
      previous_error = abs_error;
      if (k + 1 < samples) {
        for (int s = 0; s < substeps; ++s) plant.substep(tau);  // on a robot: send tau
      }
      const double busy =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      busy_max = std::max(busy_max, busy);
      busy_total += busy;
    }

    const double E_A = integral.mean() / duration;
    const AdaptiveEstimates& e = controller.estimates();
    std::printf(
        "SCARA, adaptive payload and friction compensation, %.1f s at %.0f Hz, %d plant substeps\n",
        duration, 1.0 / control_period, substeps);
    std::printf("E_A = %.12e rad (mean over joints of 1/T int |e_i| dt)\n", E_A);
    std::printf("per joint:");
    for (int i = 0; i < n; ++i) std::printf(" %.4e", integral[i] / duration);
    std::printf("\nfinal estimates: m^ = %.4f kg (true %.2f), I^ = %.5f kg m^2 (true %.4f)\n", e.m,
                mass, e.I, inertia);
    std::printf(
        "loop: %.2f us per control period on average, %.2f us at most (of %.0f us); "
        "%d bad measurements\n",
        1e6 * busy_total / static_cast<double>(samples), 1e6 * busy_max, 1e6 * control_period,
        bad_measurements);
    return E_A < 1e-3 ? 0 : 1;  // the paper's controller tracks to a fraction of a mrad
  } catch (const std::exception& error) {
    std::fprintf(stderr, "error: %s\n", error.what());
    return 2;
  }
}
