// The apfc._core extension: thin nanobind wrappers over the C++ core. Argument checking
// lives in the core (apfc/checks.hpp): it throws apfc::InvalidArgument (a
// std::invalid_argument), which Python sees as apfc.errors.CoreInputError (a ValueError).
#include <stdexcept>
#include <string>

#include <nanobind/nanobind.h>

namespace nb = nanobind;

namespace {

// Raises apfc.errors.CoreInputError (plain ValueError when apfc.errors cannot be imported,
// as when _core is used alone) with the message on one line.
void raiseInputError(const std::invalid_argument& error) {
  std::string message = error.what();
  for (char& c : message) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  nb::object type = nb::borrow(PyExc_ValueError);
  if (PyObject* errors = PyImport_ImportModule("apfc.errors")) {
    if (PyObject* input_error = PyObject_GetAttrString(errors, "CoreInputError")) {
      type = nb::steal(input_error);
    }
    Py_DECREF(errors);
  }
  PyErr_Clear();
  PyErr_SetString(type.ptr(), message.c_str());
}

}  // namespace

void bindRobot(nb::module_& m);
void bindFriction(nb::module_& m);
void bindControl(nb::module_& m);
void bindAdaptation(nb::module_& m);
void bindSim(nb::module_& m);
void bindBench(nb::module_& m);
void bindMujoco(nb::module_& m);
void bindBenchMujoco(nb::module_& m);

NB_MODULE(_core, m) {
  m.doc() = "apfc C++ core: payload-separated dynamics, LuGre friction, controllers, plant";
  nb::register_exception_translator([](const std::exception_ptr& exception, void*) {
    try {
      std::rethrow_exception(exception);
    } catch (const std::invalid_argument& error) {
      raiseInputError(error);
    }
  });
  bindRobot(m);
  bindFriction(m);
  bindControl(m);
  bindAdaptation(m);  // after bindControl: the options and enums
  bindSim(m);
  bindBench(m);
  bindMujoco(m);       // after bindSim: MujocoPlant is a Plant
  bindBenchMujoco(m);  // after bindBench: into _core.bench
}
