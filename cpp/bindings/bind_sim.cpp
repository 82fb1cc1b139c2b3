// The plants and the closed loop (cpp/include/apfc/sim). run_closed_loop releases the GIL.
#include <algorithm>
#include <cmath>
#include <optional>
#include <tuple>
#include <utility>
#include <vector>

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include "apfc/sim/pinocchio_plant.hpp"
#include "apfc/sim/sensing.hpp"
#include "apfc/sim/simulation.hpp"
#include "apfc/sim/trajectory.hpp"
#include "py_estimates.hpp"
#include "py_robot.hpp"

using namespace apfc;

namespace {

// The first log.samples rows of every log (all of them, or those up to a divergence).
// A log whose every row was written is moved into its array (no copy: a run's logs are
// about a megabyte); a partial one is copied.
template <typename Log>
nb::object logArray(Log& log, Eigen::Index rows, bool move) {
  if (move && log.rows() == rows) return nb::cast(std::move(log));
  return nb::cast(Log(log.topRows(rows)));
}

nb::dict logToDict(SimulationLog& log, bool move) {
  const Eigen::Index n = log.samples;
  nb::dict out;
  out["t"] = logArray(log.t, n, move);
  out["V"] = logArray(log.V, n, move);
  const std::pair<const char*, RowMatrix*> matrices[] = {{"q", &log.q},
                                                         {"v", &log.v},
                                                         {"q_measured", &log.q_measured},
                                                         {"v_measured", &log.v_measured},
                                                         {"q_d", &log.q_d},
                                                         {"tau", &log.tau},
                                                         {"tau_applied", &log.tau_applied},
                                                         {"saturated", &log.saturated},
                                                         {"rate_limited", &log.rate_limited},
                                                         {"tau_F", &log.tau_F},
                                                         {"z", &log.z},
                                                         {"S", &log.S},
                                                         {"estimates", &log.estimates}};
  for (const auto& [name, matrix] : matrices) out[name] = logArray(*matrix, n, move);
  // The drifting friction's truth (docs/method.md §12): absent without drift.
  if (log.temperature.cols() > 0) out["temperature"] = logArray(log.temperature, n, move);
  if (log.friction_scales.cols() > 0) {
    out["friction_scales"] = logArray(log.friction_scales, n, move);
  }
  const RunStatistics& s = log.statistics;
  nb::dict statistics;
  statistics["window_abs_error"] = s.window_abs_error;
  statistics["window_squared_error"] = s.window_squared_error;
  statistics["window_samples"] = s.window_samples;
  statistics["torque_variation"] = s.torque_variation;
  statistics["largest_estimate"] = s.largest_estimate;
  statistics["samples"] = s.samples;
  out["statistics"] = statistics;
  return out;
}

// The Python SimulationDiverged type (registered below).
nb::handle g_diverged_type;

// Raises SimulationDiverged with the core's message and its time, joint and partial log
// as attributes.
[[noreturn]] void raiseDiverged(const SimulationDiverged& error, SimulationLog& log) {
  nb::object exception = nb::borrow(g_diverged_type)(error.what());
  exception.attr("time") = error.time();
  exception.attr("joint") = error.joint();
  exception.attr("log") = logToDict(log, false);
  PyErr_SetObject(g_diverged_type.ptr(), exception.ptr());
  throw nb::python_error();
}

// run_closed_loop's progress: a Python callable of the simulated time, called with the GIL
// held for the call only. Its exception (a KeyboardInterrupt, too: signals are checked at
// each call) is kept here while ProgressStopped unwinds the loop, and raised again with
// the GIL held.
struct PythonProgress {
  nb::callable callable;
  std::optional<nb::python_error> error;
};
struct ProgressStopped {};

void callPythonProgress(void* context, double time) {
  auto& progress = *static_cast<PythonProgress*>(context);
  nb::gil_scoped_acquire acquire;
  try {
    progress.callable(time);
    if (PyErr_CheckSignals() != 0) throw nb::python_error();
  } catch (nb::python_error& error) {
    progress.error.emplace(std::move(error));
    throw ProgressStopped{};
  }
}

}  // namespace

void bindSim(nb::module_& m) {
  nb::class_<Plant>(m, "Plant", "a simulated arm (cpp/include/apfc/sim/plant.hpp)")
      .def(
          "reset",
          [](Plant& p, const VectorCRef& q, const VectorCRef& v, std::optional<Vector> z) {
            if (z)
              p.reset(q, v, *z);
            else
              p.reset(q, v);
          },
          nb::arg("q"), nb::arg("v"), nb::arg("z") = nb::none())
      .def(
          "substep",
          [](Plant& p, const VectorCRef& tau) {
            check::finiteVector(tau, p.nv(), "tau");
            p.substep(tau);
          },
          nb::arg("tau"))
      .def(
          "set_payload",
          [](Plant& p, double mass, double inertia, const Vector3& offset) {
            p.setPayload(mass, inertia, offset);
          },
          nb::arg("mass"), nb::arg("inertia"), nb::arg("offset"))
      .def_prop_ro("nq", &Plant::nq)
      .def_prop_ro("nv", &Plant::nv)
      .def_prop_ro("step", &Plant::step)
      .def_prop_ro("joint_names", &Plant::jointNames)
      .def_prop_ro("q", [](const Plant& p) { return p.q(); })
      .def_prop_ro("v", [](const Plant& p) { return p.v(); })
      .def_prop_ro("z", [](const Plant& p) { return p.z(); })
      .def_prop_ro("friction_torque", [](const Plant& p) { return p.frictionTorque(); })
      .def("mass_matrix", [](Plant& p) { return p.massMatrix(); })
      .def(
          "set_friction_drift",
          [](Plant& p, FrictionDrift drift) { p.setFrictionDrift(std::move(drift)); },
          nb::arg("drift"), "the friction's drift (docs/method.md §12); restarts it")
      .def_prop_ro("friction_drifting", [](const Plant& p) { return p.friction().drifting(); })
      .def_prop_ro("friction_time", [](const Plant& p) { return p.friction().time(); })
      .def_prop_ro("temperature", [](const Plant& p) { return p.friction().temperature(); })
      .def_prop_ro("friction_scales", [](const Plant& p) { return p.friction().scales(); });
  m.def("check_friction_drift_run", &checkFrictionDriftRun, nb::arg("drift"), nb::arg("duration"));

  using Tally = Rosenbrock2Step::Tally;
  nb::class_<Tally>(m, "StepTally",
                    "what the plant tolerance's splits did since the plant's reset "
                    "(docs/method.md §2.1)")
      .def_ro("substeps", &Tally::substeps, "substeps advanced with a tolerance")
      .def_ro("steps", &Tally::steps, "Rosenbrock steps they took")
      .def_ro("missed", &Tally::missed,
              "substeps kept above the tolerance at the finest split (2^6 steps)")
      .def_ro("worst_error", &Tally::worst_error,
              "the largest scaled error estimate (2.1e) kept; <= 1 meets the tolerance");

  nb::class_<PinocchioPlant, Plant>(m, "PinocchioPlant")
      .def(
          "__init__",
          [](PinocchioPlant* self, const PyRobot& robot, double mass, double inertia,
             const std::vector<LuGre>& friction, double step, const std::string& method) {
            new (self) PinocchioPlant(*robot.model(), mass, inertia, friction, step,
                                      plantMethodFromName(method));
          },
          nb::arg("robot"), nb::arg("mass"), nb::arg("inertia"), nb::arg("friction"),
          nb::arg("step"), nb::arg("method") = "semi_implicit_euler",
          "the arm of `robot` with its true payload appended; `method`: the plant step "
          "(semi_implicit_euler or rosenbrock2, docs/method.md §2, §2.1)")
      .def_prop_ro("method", [](const PinocchioPlant& p) { return plantMethodName(p.method()); })
      .def_prop_rw("tolerance", &PinocchioPlant::tolerance, &PinocchioPlant::setTolerance,
                   "the Rosenbrock step's tolerance (docs/method.md §2.1; 0: off)")
      .def_prop_ro("last_pieces", &PinocchioPlant::lastPieces)
      .def_prop_ro("step_tally", &PinocchioPlant::stepTally, nb::rv_policy::copy);
  m.def(
      "plant_method_order",
      [](const std::string& name) { return plantMethodOrder(plantMethodFromName(name)); },
      nb::arg("method"), "the order of accuracy of a plant step method (1 or 2)");

  g_diverged_type = nb::exception<SimulationDiverged>(m, "SimulationDiverged", PyExc_RuntimeError);

  nb::enum_<VelocityEstimate>(m, "VelocityEstimate")
      .value("exact", VelocityEstimate::kExact)
      .value("difference", VelocityEstimate::kDifference);

  nb::class_<SensingSettings>(m, "SensingSettings", "cpp/include/apfc/sim/sensing.hpp")
      .def(nb::init<>())
      .def_rw("encoder_resolution", &SensingSettings::encoder_resolution)
      .def_rw("position_noise", &SensingSettings::position_noise)
      .def_rw("seed", &SensingSettings::seed)
      .def_rw("velocity", &SensingSettings::velocity)
      .def_rw("velocity_filter", &SensingSettings::velocity_filter)
      .def_rw("delay", &SensingSettings::delay)
      .def_rw("velocity_lag_compensation", &SensingSettings::velocity_lag_compensation)
      .def_rw("velocity_lag_order", &SensingSettings::velocity_lag_order)
      .def("check", &SensingSettings::check, nb::arg("nv"), nb::arg("control_period"))
      .def_prop_ro("ideal", &SensingSettings::ideal);

  nb::class_<ActuationSettings>(m, "ActuationSettings", "cpp/include/apfc/sim/sensing.hpp")
      .def(nb::init<>())
      .def_rw("torque_limit", &ActuationSettings::torque_limit)
      .def_rw("torque_rate_limit", &ActuationSettings::torque_rate_limit)
      .def("check", &ActuationSettings::check, nb::arg("nv"));

  nb::class_<PayloadEvent>(m, "PayloadEvent", "cpp/include/apfc/sim/simulation.hpp")
      .def(nb::init<>())
      .def_rw("time", &PayloadEvent::time)
      .def_rw("mass", &PayloadEvent::mass)
      .def_rw("inertia", &PayloadEvent::inertia)
      .def_rw("offset", &PayloadEvent::offset);
  m.def("check_payload_events", &checkPayloadEvents, nb::arg("events"), nb::arg("duration"));

  // The stages alone, for tests and for programs that build their own loop.
  nb::class_<Sensing>(m, "Sensing")
      .def(nb::init<const SensingSettings&, int, double>(), nb::arg("settings"), nb::arg("nv"),
           nb::arg("control_period"))
      .def("reset", &Sensing::reset)
      .def(
          "measure",
          [](Sensing& s, const VectorCRef& q, const VectorCRef& v, std::optional<Vector> a_ref) {
            check::size(q.size(), s.q().size(), "q");
            check::size(v.size(), s.v().size(), "v");
            if (a_ref) {
              check::size(a_ref->size(), s.q().size(), "a_ref");
              s.measure(q, v, *a_ref);
            } else {
              s.measure(q, v);
            }
            return nb::make_tuple(s.q(), s.v());
          },
          nb::arg("q"), nb::arg("v"), nb::arg("a_ref") = nb::none(),
          "(q, v) as the controller sees them; a_ref: the reference's acceleration, for "
          "velocity_lag_compensation")
      .def_prop_ro("lag", &Sensing::lag, "per joint, the velocity estimate's DC group delay [s]")
      .def_prop_ro("lag2", &Sensing::lag2,
                   "per joint, the estimate's second-order coefficient c2 dt^2 [s^2]")
      .def(
          "filter_coefficients",
          [](const Sensing& s, int joint) {
            if (joint < 0 || joint >= s.q().size()) {
              check::fail("joint = " + std::to_string(joint) + ": must be 0 to " +
                          std::to_string(s.q().size() - 1));
            }
            return nb::make_tuple(s.filterPole(joint), s.filterGain(joint));
          },
          nb::arg("joint"), "(a, b) of y_k = a y_{k-1} + b (x_k + x_{k-1})");

  nb::class_<Actuation>(m, "Actuation")
      .def(nb::init<const ActuationSettings&, int, int, double>(), nb::arg("settings"),
           nb::arg("nv"), nb::arg("delay"), nb::arg("control_period"))
      .def("reset", &Actuation::reset)
      .def(
          "apply",
          [](Actuation& a, const VectorCRef& tau) {
            check::size(tau.size(), a.applied().size(), "tau");
            a.apply(tau);
            return a.applied();
          },
          nb::arg("tau"), "the torque the plant gets for the command tau");

  m.def(
      "back_and_forth",
      [](const VectorCRef& start, const VectorCRef& amplitude, double duration, double dt,
         double accel_fraction) {
        const ReferenceSamples r = backAndForth(start, amplitude, duration, dt, accel_fraction);
        return nb::make_tuple(r.q, r.v, r.a);
      },
      nb::arg("start"), nb::arg("amplitude"), nb::arg("duration"), nb::arg("dt"),
      nb::arg("accel_fraction") = 0.25,
      "(q, v, a) of the C++ backAndForth (apfc/trajectory.hpp), for C++ programs");

  m.def(
      "run_closed_loop",
      [](Plant& plant, Controller& controller, const RowMatrix& q_d, const RowMatrix& v_d,
         const RowMatrix& a_d, double control_period, int substeps, double runaway_speed,
         std::optional<std::tuple<double, double, ThetaFS, ThetaFD>> truth,
         std::optional<SensingSettings> sensing, std::optional<ActuationSettings> actuation,
         std::vector<PayloadEvent> payload_events, Eigen::Index samples, int log_every,
         Eigen::Index statistics_window, std::optional<nb::callable> progress,
         Eigen::Index progress_every) {
        ReferenceSamples reference{q_d, v_d, a_d};
        SimulationSettings settings;
        settings.control_period = control_period;
        settings.substeps = substeps;
        settings.runaway_speed = runaway_speed;
        if (sensing) settings.sensing = *sensing;
        if (actuation) settings.actuation = *actuation;
        settings.payload_events = std::move(payload_events);
        settings.samples = samples;
        settings.log_every = log_every;
        settings.statistics_window = statistics_window;
        SimulationLog log;
        std::optional<AdaptiveEstimates> truth_estimates;
        if (truth) {
          const auto& [tm, tI, tFS, tFD] = *truth;
          truth_estimates = makeEstimates(controller.nv(), tm, tI, tFS, tFD, "truth");
        }
        // progress_every 0: about every simulated second.
        if (progress_every < 0) {
          check::fail("progress_every = " + std::to_string(progress_every) + ": must be >= 0");
        }
        PythonProgress python_progress{progress ? *progress : nb::callable(), {}};
        ProgressCallback callback;
        if (progress) {
          callback.call = &callPythonProgress;
          callback.context = &python_progress;
          callback.every = progress_every > 0
                               ? progress_every
                               : std::max<Eigen::Index>(1, std::llround(1.0 / control_period));
        }
        try {
          nb::gil_scoped_release release;
          runClosedLoop(plant, controller, reference, settings, log,
                        truth_estimates ? &*truth_estimates : nullptr, callback);
        } catch (const SimulationDiverged& error) {
          raiseDiverged(error, log);  // the GIL is held again here
        } catch (const ProgressStopped&) {
          throw nb::python_error(std::move(*python_progress.error));  // the GIL is held again
        }
        return logToDict(log, true);  // log is a local: its arrays are moved out
      },
      nb::arg("plant"), nb::arg("controller"), nb::arg("q_d"), nb::arg("v_d"), nb::arg("a_d"),
      nb::arg("control_period"), nb::arg("substeps"), nb::arg("runaway_speed"),
      nb::arg("truth") = nb::none(), nb::arg("sensing") = nb::none(),
      nb::arg("actuation") = nb::none(), nb::arg("payload_events") = std::vector<PayloadEvent>(),
      nb::arg("samples") = 0, nb::arg("log_every") = 1, nb::arg("statistics_window") = 0,
      nb::arg("progress") = nb::none(), nb::arg("progress_every") = 0,
      "Run the closed loop from the plant's current state; returns the logs as arrays, and\n"
      "'statistics' (RunStatistics: per-window sums of |e| and e^2, the applied torque's total\n"
      "variation, the largest |estimate|). samples > the reference's rows repeats the\n"
      "reference (row k mod (rows - 1)); the log keeps every log_every-th instant (0: none).\n"
      "On divergence raises SimulationDiverged with .time, .joint and .log (the logs up to it).\n"
      "progress(t): called with the simulated time every progress_every control periods (0:\n"
      "about every simulated second) and at the run's end, the GIL held for the call only; an\n"
      "exception it raises (KeyboardInterrupt too) stops the run and propagates.");
}
