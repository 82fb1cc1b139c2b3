#include <memory>

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/shared_ptr.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include "pinocchio_bridge.hpp"
#include "py_robot.hpp"

namespace nb = nanobind;
using namespace apfc;

namespace {

std::vector<std::string> jointNames(const RobotModel& robot) {
  // names[0] is pinocchio's "universe".
  const auto& names = robot.arm().names;
  return std::vector<std::string>(names.begin() + 1, names.end());
}

}  // namespace

void bindRobot(nb::module_& m) {
  nb::class_<PyRobot>(m, "RobotCore")
      .def_static(
          "from_urdf",
          [](const std::string& path, const std::string& frame, const Vector3& offset) {
            return PyRobot(RobotModel::fromUrdf(path, frame, offset));
          },
          nb::arg("path"), nb::arg("payload_frame"), nb::arg("payload_offset"))
      .def_static(
          "from_pinocchio",
          [](nb::handle model, const std::string& frame, const Vector3& offset) {
            return PyRobot(RobotModel(pinocchioModelFromPython(model.ptr()), frame, offset));
          },
          nb::arg("model"), nb::arg("payload_frame"), nb::arg("payload_offset"))
      .def_prop_ro("nq", [](const PyRobot& r) { return r.model()->nq(); })
      .def_prop_ro("nv", [](const PyRobot& r) { return r.model()->nv(); })
      .def_prop_ro("name", [](const PyRobot& r) { return r.model()->arm().name; })
      .def_prop_ro("payload_frame", [](const PyRobot& r) { return r.model()->payloadFrameName(); })
      .def_prop_ro("payload_offset", [](const PyRobot& r) { return r.model()->payloadOffset(); })
      .def_prop_ro("gravity", [](const PyRobot& r) { return r.model()->gravity(); })
      .def_prop_ro("joint_names", [](const PyRobot& r) { return jointNames(*r.model()); })
      .def("terms", &PyRobot::terms, nb::arg("q"), nb::arg("v"),
           "(H_R, C_R, D_R, H_m, C_m, D_m, H_I, C_I) at (q, v), docs/method.md (4)")
      .def("momentum", &PyRobot::momentum, nb::arg("q"), nb::arg("v"),
           "(H_x v, D_x - C_x^T v) for x = R, m, I as nv x 3 columns, by the O(n) pass "
           "of the composite filter (docs/method.md §9.3)")
      .def("regressors", &PyRobot::regressors, nb::arg("q"), nb::arg("v"), nb::arg("vr"),
           nb::arg("ar"), "(Y_R, Y_m, Y_I), docs/method.md §4");
}
