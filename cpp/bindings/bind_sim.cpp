// The plants and the closed loop (cpp/include/apfc/sim). run_closed_loop releases the GIL.
#include <optional>
#include <tuple>
#include <vector>

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include "apfc/sim/pinocchio_plant.hpp"
#include "apfc/sim/simulation.hpp"
#include "apfc/sim/trajectory.hpp"
#include "py_estimates.hpp"
#include "py_robot.hpp"

using namespace apfc;

namespace {

nb::dict logToDict(const SimulationLog& log) {
  nb::dict out;
  out["t"] = log.t;
  out["q"] = log.q;
  out["v"] = log.v;
  out["q_d"] = log.q_d;
  out["tau"] = log.tau;
  out["tau_F"] = log.tau_F;
  out["S"] = log.S;
  out["V"] = log.V;
  out["estimates"] = log.estimates;
  return out;
}

}  // namespace

void bindSim(nb::module_& m) {
  nb::class_<Plant>(m, "Plant", "a simulated arm (cpp/include/apfc/sim/plant.hpp)")
      .def(
          "reset",
          [](Plant& p, const VectorCRef& q, const VectorCRef& v, std::optional<Vector> z) {
            if (z) p.reset(q, v, *z); else p.reset(q, v);
          },
          nb::arg("q"), nb::arg("v"), nb::arg("z") = nb::none())
      .def("substep", [](Plant& p, const VectorCRef& tau) {
        if (tau.size() != p.nv()) throw std::invalid_argument("tau has the wrong size");
        p.substep(tau);
      }, nb::arg("tau"))
      .def("set_payload", [](Plant& p, double mass, double inertia, const Vector3& offset) {
        p.setPayload(mass, inertia, offset);
      }, nb::arg("mass"), nb::arg("inertia"), nb::arg("offset"))
      .def_prop_ro("nq", &Plant::nq)
      .def_prop_ro("nv", &Plant::nv)
      .def_prop_ro("step", &Plant::step)
      .def_prop_ro("joint_names", &Plant::jointNames)
      .def_prop_ro("q", [](const Plant& p) { return p.q(); })
      .def_prop_ro("v", [](const Plant& p) { return p.v(); })
      .def_prop_ro("z", [](const Plant& p) { return p.z(); })
      .def_prop_ro("friction_torque", [](const Plant& p) { return p.frictionTorque(); })
      .def("mass_matrix", [](Plant& p) { return p.massMatrix(); });

  nb::class_<PinocchioPlant, Plant>(m, "PinocchioPlant")
      .def(
          "__init__",
          [](PinocchioPlant* self, const PyRobot& robot, double mass, double inertia,
             const std::vector<LuGre>& friction, double step) {
            new (self) PinocchioPlant(*robot.model(), mass, inertia, friction, step);
          },
          nb::arg("robot"), nb::arg("mass"), nb::arg("inertia"), nb::arg("friction"),
          nb::arg("step"), "the arm of `robot` with its true payload appended");

  nb::exception<SimulationDiverged>(m, "SimulationDiverged", PyExc_RuntimeError);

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
         std::optional<std::tuple<double, double, ThetaFS, ThetaFD>> truth) {
        ReferenceSamples reference{q_d, v_d, a_d};
        SimulationSettings settings{control_period, substeps, runaway_speed};
        SimulationLog log;
        std::optional<AdaptiveEstimates> truth_estimates;
        if (truth) {
          const auto& [tm, tI, tFS, tFD] = *truth;
          truth_estimates = makeEstimates(tm, tI, tFS, tFD);
        }
        {
          nb::gil_scoped_release release;
          runClosedLoop(plant, controller, reference, settings, log,
                        truth_estimates ? &*truth_estimates : nullptr);
        }
        return logToDict(log);
      },
      nb::arg("plant"), nb::arg("controller"), nb::arg("q_d"), nb::arg("v_d"), nb::arg("a_d"),
      nb::arg("control_period"), nb::arg("substeps"), nb::arg("runaway_speed"),
      nb::arg("truth") = nb::none(),
      "Run the closed loop from the plant's current state; returns the logs as arrays.");
}
