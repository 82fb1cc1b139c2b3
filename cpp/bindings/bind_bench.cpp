// Timing helpers for `apfc bench`: each loop runs in C++ with the GIL released, so the
// figures are those of the core, not of the Python call. Every helper returns one figure
// per repeat (microseconds per call, or seconds per run); the caller takes the median.
#include <chrono>
#include <cmath>
#include <utility>
#include <vector>

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/vector.h>

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#include "apfc/checks.hpp"
#include "apfc/sim/pinocchio_plant.hpp"
#include "apfc/sim/simulation.hpp"
#include "py_robot.hpp"

using namespace apfc;

namespace {

using Clock = std::chrono::steady_clock;

double seconds(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// The rows of a (samples x n) array as separate vectors, so that the timed loops copy
// nothing. Throws unless there is at least one row and the width is `n`.
std::vector<Vector> rows(const RowMatrix& x, Eigen::Index n, const char* what) {
  if (x.rows() < 1 || x.cols() != n) {
    throw std::invalid_argument(std::string(what) + " must be a (samples x " + std::to_string(n) +
                                ") array with at least one row");
  }
  std::vector<Vector> out;
  out.reserve(static_cast<std::size_t>(x.rows()));
  for (Eigen::Index k = 0; k < x.rows(); ++k) out.emplace_back(x.row(k).transpose());
  return out;
}

// Bounded so that no call runs for long: at most 1e4 repeats of 1e8 iterations, and 1e7
// timed calls in all (apfc bench's defaults make 1.5e5; a substep of a 7-joint arm takes
// about 10 us, so 1e7 of them take minutes, not days).
void checkCounts(int repeats, int iterations) {
  if (repeats < 1 || iterations < 1) {
    throw std::invalid_argument("repeats and iterations must be >= 1");
  }
  check::count(repeats, "repeats", 10000);
  check::count(iterations, "iterations", 100000000);
  check::count(static_cast<long long>(repeats) * iterations, "repeats x iterations", 10000000);
}

// Microseconds per call of `call(k)`: one number per repeat, each the mean
// over `iterations` calls cycling k through the `samples` rows. Runs with the GIL released.
template <class Call>
std::vector<double> microsecondsPerCall(int repeats, int iterations, std::size_t samples,
                                        Call&& call) {
  std::vector<double> out;
  nb::gil_scoped_release release;
  for (int r = 0; r < repeats; ++r) {
    const auto start = Clock::now();
    std::size_t k = 0;
    for (int i = 0; i < iterations; ++i) {
      call(k);
      if (++k == samples) k = 0;
    }
    out.push_back(1e6 * seconds(start) / iterations);
  }
  return out;
}

// Microseconds per call of pinocchio::rnea on the arm, cycling through the samples.
std::vector<double> timeRnea(const PyRobot& robot, const RowMatrix& q, const RowMatrix& v,
                             const RowMatrix& a, int repeats, int iterations) {
  checkCounts(repeats, iterations);
  const pinocchio::Model& model = robot.model()->arm();
  const auto qs = rows(q, model.nq, "q"), vs = rows(v, model.nv, "v"), as = rows(a, model.nv, "a");
  if (vs.size() != qs.size() || as.size() != qs.size()) {
    throw std::invalid_argument("q, v and a must have the same number of samples");
  }
  pinocchio::Data data(model);
  return microsecondsPerCall(repeats, iterations, qs.size(), [&](std::size_t k) {
    pinocchio::rnea(model, data, VectorCRef(qs[k]), VectorCRef(vs[k]), VectorCRef(as[k]));
  });
}

// Microseconds per pinocchio aba (world convention, the faster one) on the arm with its
// armature raised by `extra_armature`, cycling through the samples: the cost of the plant
// substep's velocity solve written as a forward dynamics (docs/method.md §2).
std::vector<double> timeAba(const PyRobot& robot, const RowMatrix& q, const RowMatrix& v,
                            const RowMatrix& tau, double extra_armature, int repeats,
                            int iterations) {
  checkCounts(repeats, iterations);
  if (!(std::isfinite(extra_armature) && extra_armature >= 0.0)) {
    check::fail("extra_armature = " + check::number(extra_armature) + ": must be finite and >= 0");
  }
  pinocchio::Model model = robot.model()->arm();
  model.armature.array() += extra_armature;
  const auto qs = rows(q, model.nq, "q"), vs = rows(v, model.nv, "v"),
             taus = rows(tau, model.nv, "tau");
  if (vs.size() != qs.size() || taus.size() != qs.size()) {
    throw std::invalid_argument("q, v and tau must have the same number of samples");
  }
  pinocchio::Data data(model);
  return microsecondsPerCall(repeats, iterations, qs.size(), [&](std::size_t k) {
    pinocchio::aba(model, data, VectorCRef(qs[k]), VectorCRef(vs[k]), VectorCRef(taus[k]),
                   pinocchio::Convention::WORLD);
  });
}

// Microseconds per Controller::step (regressors, adaptation and control law), cycling
// through the samples of the measured state and the reference. The controller is reset
// before each repeat.
std::vector<double> timeControllerStep(Controller& controller, const RowMatrix& q,
                                       const RowMatrix& v, const RowMatrix& q_d,
                                       const RowMatrix& v_d, const RowMatrix& a_d, int repeats,
                                       int iterations) {
  checkCounts(repeats, iterations);
  const Eigen::Index n = controller.nv();
  const auto qs = rows(q, n, "q"), vs = rows(v, n, "v"), qds = rows(q_d, n, "q_d"),
             vds = rows(v_d, n, "v_d"), ads = rows(a_d, n, "a_d");
  for (const auto* x : {&vs, &qds, &vds, &ads}) {
    if (x->size() != qs.size()) throw std::invalid_argument("all samples must have as many rows");
  }
  Vector tau(n);
  std::vector<double> out;
  nb::gil_scoped_release release;
  for (int r = 0; r < repeats; ++r) {
    controller.reset();
    const auto start = Clock::now();
    std::size_t k = 0;
    for (int i = 0; i < iterations; ++i) {
      controller.step(1e-3 * i, qs[k], vs[k], qds[k], vds[k], ads[k], tau);
      if (++k == qs.size()) k = 0;
    }
    out.push_back(1e6 * seconds(start) / iterations);
  }
  return out;
}

// Microseconds per Plant::substep under a constant torque, from (q0, v0) at each repeat.
std::vector<double> timePlantSubstep(Plant& plant, const VectorCRef& q0, const VectorCRef& v0,
                                     const VectorCRef& tau, int repeats, int iterations) {
  checkCounts(repeats, iterations);
  if (tau.size() != plant.nv()) throw std::invalid_argument("tau has the wrong size");
  std::vector<double> out;
  nb::gil_scoped_release release;
  for (int r = 0; r < repeats; ++r) {
    plant.reset(q0, v0);
    const auto start = Clock::now();
    for (int i = 0; i < iterations; ++i) plant.substep(tau);
    out.push_back(1e6 * seconds(start) / iterations);
  }
  return out;
}

// Seconds per whole closed-loop run (runClosedLoop, logs included), from (q0, 0) with the
// controller reset, as apfc.simulation.simulate runs it.
std::vector<double> timeClosedLoop(Plant& plant, Controller& controller, const VectorCRef& q0,
                                   const RowMatrix& q_d, const RowMatrix& v_d, const RowMatrix& a_d,
                                   double control_period, int substeps, int repeats) {
  checkCounts(repeats, 1);
  const ReferenceSamples reference{q_d, v_d, a_d};
  SimulationSettings settings;  // the rest at its defaults: the ideal loop
  settings.control_period = control_period;
  settings.substeps = substeps;
  const Vector v0 = Vector::Zero(plant.nv());
  SimulationLog log;
  std::vector<double> out;
  nb::gil_scoped_release release;
  for (int r = 0; r < repeats; ++r) {
    plant.reset(q0, v0);
    controller.reset();
    const auto start = Clock::now();
    runClosedLoop(plant, controller, reference, settings, log);
    out.push_back(seconds(start));
  }
  return out;
}

// Seconds per closed-loop run with the given sensing and actuation, and without them
// (ideal), alternating in the same run: (ideal, with) per repeat. The loop is built once
// per variant (ClosedLoop), so only run() is timed.
std::vector<std::pair<double, double>> timeSensingOverhead(
    Plant& plant, Controller& controller, const VectorCRef& q0, const RowMatrix& q_d,
    const RowMatrix& v_d, const RowMatrix& a_d, double control_period, int substeps,
    const SensingSettings& sensing, const ActuationSettings& actuation, int repeats) {
  checkCounts(repeats, 1);
  const ReferenceSamples reference{q_d, v_d, a_d};
  SimulationSettings ideal;
  ideal.control_period = control_period;
  ideal.substeps = substeps;
  SimulationSettings real = ideal;
  real.sensing = sensing;
  real.actuation = actuation;
  const Vector v0 = Vector::Zero(plant.nv());
  SimulationLog ideal_log, real_log;
  ClosedLoop ideal_loop(plant, controller, reference, ideal, ideal_log);
  ClosedLoop real_loop(plant, controller, reference, real, real_log);
  std::vector<std::pair<double, double>> out;
  nb::gil_scoped_release release;
  const auto timed = [&](ClosedLoop& loop) {
    plant.reset(q0, v0);
    controller.reset();
    const auto start = Clock::now();
    loop.run();
    return seconds(start);
  };
  for (int r = 0; r < repeats; ++r) {
    const double a = timed(ideal_loop);
    const double b = timed(real_loop);
    out.emplace_back(a, b);
  }
  return out;
}

}  // namespace

void bindBench(nb::module_& m) {
  nb::module_ bench = m.def_submodule("bench", "C++ timing loops for `apfc bench`");
  bench.def("rnea_us", &timeRnea, nb::arg("robot"), nb::arg("q"), nb::arg("v"), nb::arg("a"),
            nb::arg("repeats"), nb::arg("iterations"),
            "microseconds per pinocchio rnea on the arm, one figure per repeat");
  bench.def("aba_us", &timeAba, nb::arg("robot"), nb::arg("q"), nb::arg("v"), nb::arg("tau"),
            nb::arg("extra_armature"), nb::arg("repeats"), nb::arg("iterations"),
            "microseconds per pinocchio aba (world convention) on the arm, one figure per repeat");
  bench.def("controller_step_us", &timeControllerStep, nb::arg("controller"), nb::arg("q"),
            nb::arg("v"), nb::arg("q_d"), nb::arg("v_d"), nb::arg("a_d"), nb::arg("repeats"),
            nb::arg("iterations"), "microseconds per controller step, one figure per repeat");
  bench.def("plant_substep_us", &timePlantSubstep, nb::arg("plant"), nb::arg("q0"), nb::arg("v0"),
            nb::arg("tau"), nb::arg("repeats"), nb::arg("iterations"),
            "microseconds per plant substep, one figure per repeat");
  bench.def("closed_loop_s", &timeClosedLoop, nb::arg("plant"), nb::arg("controller"),
            nb::arg("q0"), nb::arg("q_d"), nb::arg("v_d"), nb::arg("a_d"),
            nb::arg("control_period"), nb::arg("substeps"), nb::arg("repeats"),
            "seconds per closed-loop run (no truth, logs included), one figure per repeat");
  bench.def("sensing_overhead_s", &timeSensingOverhead, nb::arg("plant"), nb::arg("controller"),
            nb::arg("q0"), nb::arg("q_d"), nb::arg("v_d"), nb::arg("a_d"),
            nb::arg("control_period"), nb::arg("substeps"), nb::arg("sensing"),
            nb::arg("actuation"), nb::arg("repeats"),
            "(ideal, with sensing and actuation) seconds per closed-loop run, per repeat");
}
