// The apfc._core extension: thin nanobind wrappers over the C++ core. Argument checking
// lives in the core (it throws std::invalid_argument, which nanobind raises as ValueError).
#include <nanobind/nanobind.h>

namespace nb = nanobind;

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
  bindRobot(m);
  bindFriction(m);
  bindControl(m);
  bindAdaptation(m);  // after bindControl: the options and enums
  bindSim(m);
  bindBench(m);
  bindMujoco(m);  // after bindSim: MujocoPlant is a Plant
  bindBenchMujoco(m);  // after bindBench: into _core.bench
}
