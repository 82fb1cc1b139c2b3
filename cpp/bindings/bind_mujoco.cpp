// The MuJoCo plant (cpp/include/apfc/sim/mujoco_plant.hpp) as _core.MujocoPlant, a _core.Plant:
// run_closed_loop drives it as it drives the Pinocchio plant.
#include <string>
#include <vector>

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include "apfc/sim/mujoco_plant.hpp"

namespace nb = nanobind;
using namespace apfc;

void bindMujoco(nb::module_& m) {
  nb::class_<MujocoPlant, Plant>(m, "MujocoPlant",
                                 "MuJoCo's C API stepping the arm, with the Pinocchio plant's "
                                 "implicit LuGre friction step")
      .def(
          "__init__",
          [](MujocoPlant* self, const std::string& mjcf, const std::vector<std::string>& names,
             std::vector<LuGre> friction, double step, const std::string& payload_body,
             const std::string& method) {
            new (self) MujocoPlant(mjcf, names, std::move(friction), step, payload_body,
                                   plantMethodFromName(method));
          },
          nb::arg("mjcf"), nb::arg("joint_names"), nb::arg("friction"), nb::arg("step"),
          nb::arg("payload_body"), nb::arg("method") = "semi_implicit_euler",
          "the MJCF text of the arm with its payload body "
          "(apfc.simulation.mujoco_model.build_mjcf), the "
          "robot's joint names in order, one LuGre per joint (or none), the substep, the "
          "name of the payload body, and the plant step method (docs/method.md §2, §2.1)")
      .def_prop_ro("method", [](const MujocoPlant& p) { return plantMethodName(p.method()); })
      .def_prop_rw("tolerance", &MujocoPlant::tolerance, &MujocoPlant::setTolerance,
                   "the Rosenbrock step's tolerance (docs/method.md §2.1; 0: off)")
      .def_prop_ro("last_pieces", &MujocoPlant::lastPieces)
      .def_prop_ro("step_tally", &MujocoPlant::stepTally, nb::rv_policy::copy)
      .def_prop_ro("dofs", &MujocoPlant::dofs, "MuJoCo's dof index of each robot joint");
}
