// `apfc bench`'s mujoco_friction_vs_bare: the MuJoCo plant's substep (LuGre friction on every
// joint) against MuJoCo's bare mj_step on a copy of the same model, in one call, the two
// loops alternating per repeat. The GIL is released.
#include <chrono>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <utility>
#include <vector>

#include <mujoco/mujoco.h>
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/vector.h>

#include "apfc/checks.hpp"
#include "apfc/sim/mujoco_plant.hpp"

namespace nb = nanobind;
using namespace apfc;

namespace {

using Clock = std::chrono::steady_clock;

// (plant substep us, bare mj_step us), one pair of figures per repeat. Both start each
// repeat from (q0, 0) under the held torque tau; the bare step gets tau as qfrc_applied,
// on a copy of the plant's model with no damping, the plant's integrator and step.
std::pair<std::vector<double>, std::vector<double>> timeFrictionVsBare(
    MujocoPlant& plant, const VectorCRef& q0, const VectorCRef& tau, int repeats, int iterations) {
  if (repeats < 1 || iterations < 1)
    throw std::invalid_argument("repeats and iterations must be >= 1");
  check::count(repeats, "repeats", 10000);
  check::count(iterations, "iterations", 100000000);
  if (q0.size() != plant.nv() || tau.size() != plant.nv()) {
    throw std::invalid_argument("q0 and tau must have one entry per joint");
  }
  std::unique_ptr<mjModel, void (*)(mjModel*)> model(mj_copyModel(nullptr, plant.mujocoModel()),
                                                     mj_deleteModel);
  for (int i = 0; i < model->nv; ++i) model->dof_damping[i] = 0.0;
  std::unique_ptr<mjData, void (*)(mjData*)> data(mj_makeData(model.get()), mj_deleteData);
  const std::vector<int>& dofs = plant.dofs();
  const Vector v0 = Vector::Zero(plant.nv());
  std::vector<double> with_friction, bare;
  nb::gil_scoped_release release;
  for (int r = 0; r < repeats; ++r) {
    plant.reset(q0, v0);
    auto start = Clock::now();
    for (int i = 0; i < iterations; ++i) plant.substep(tau);
    with_friction.push_back(1e6 * std::chrono::duration<double>(Clock::now() - start).count() /
                            iterations);

    mj_resetData(model.get(), data.get());
    for (int j = 0; j < plant.nv(); ++j) {
      data->qpos[dofs[static_cast<std::size_t>(j)]] = q0[j];
      data->qfrc_applied[dofs[static_cast<std::size_t>(j)]] = tau[j];
    }
    start = Clock::now();
    for (int i = 0; i < iterations; ++i) mj_step(model.get(), data.get());
    bare.push_back(1e6 * std::chrono::duration<double>(Clock::now() - start).count() / iterations);
  }
  return {with_friction, bare};
}

}  // namespace

void bindBenchMujoco(nb::module_& m) {
  nb::module_ bench = nb::borrow<nb::module_>(m.attr("bench"));
  bench.def("mujoco_friction_vs_bare_us", &timeFrictionVsBare, nb::arg("plant"), nb::arg("q0"),
            nb::arg("tau"), nb::arg("repeats"), nb::arg("iterations"),
            "(microseconds per MuJoCo-plant substep with LuGre friction, microseconds per bare "
            "mj_step on the same model), one figure per repeat each");
}
