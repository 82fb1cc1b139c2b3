#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include "apfc/checks.hpp"
#include "apfc/friction/friction_drift.hpp"
#include "apfc/friction/joint_friction.hpp"
#include "apfc/friction/lugre.hpp"
#include "apfc/friction/piecewise_friction.hpp"

namespace nb = nanobind;
using namespace apfc;

namespace {

// Applies a scalar member function of LuGre to every entry of v.
template <double (LuGre::*Function)(double) const>
Vector mapVelocity(const LuGre& lugre, const VectorCRef& v) {
  Vector out(v.size());
  for (Eigen::Index k = 0; k < v.size(); ++k) out[k] = (lugre.*Function)(v[k]);
  return out;
}

Eigen::Matrix<double, 8, 1> toEigen(const std::array<double, 8>& a) {
  return Eigen::Map<const Eigen::Matrix<double, 8, 1>>(a.data());
}

}  // namespace

namespace {
// A state or torque for the shared friction step: one finite entry per joint within the
// controllers' step range (apfc/checks.hpp), so that the friction power stays finite.
void checkStateInput(const VectorCRef& x, Eigen::Index n, const char* what) {
  check::finiteVector(x, n, what);
  if (!((x.array().abs() <= kMaxStepInput).all())) {
    check::fail(std::string(what) + " must be within +-" + check::number(kMaxStepInput));
  }
}
}  // namespace

void bindFriction(nb::module_& m) {
  nb::class_<DirectionalFriction>(m, "DirectionalFriction")
      .def(nb::init<>())
      .def(
          "__init__",
          [](DirectionalFriction* self, double Fc, double Fs, double vs, double Fv) {
            new (self) DirectionalFriction{Fc, Fs, vs, Fv};
          },
          nb::arg("Fc"), nb::arg("Fs"), nb::arg("vs"), nb::arg("Fv"))
      .def_rw("Fc", &DirectionalFriction::Fc)
      .def_rw("Fs", &DirectionalFriction::Fs)
      .def_rw("vs", &DirectionalFriction::vs)
      .def_rw("Fv", &DirectionalFriction::Fv);

  nb::class_<LuGre>(m, "LuGreCore")
      .def(nb::init<double, double, const DirectionalFriction&, const DirectionalFriction&>(),
           nb::arg("sigma0"), nb::arg("sigma1"), nb::arg("positive"), nb::arg("negative"))
      .def_prop_ro("sigma0", &LuGre::sigma0)
      .def_prop_ro("sigma1", &LuGre::sigma1)
      .def_prop_ro("positive", &LuGre::positive)
      .def_prop_ro("negative", &LuGre::negative)
      .def_prop_ro("z_bound", &LuGre::zBound)
      .def("g", &mapVelocity<&LuGre::g>, nb::arg("v"))
      .def("static_torque", &mapVelocity<&LuGre::staticTorque>, nb::arg("v"))
      .def("static_torque_slope", &mapVelocity<&LuGre::staticTorqueSlope>, nb::arg("v"))
      .def("steady_state_z", &mapVelocity<&LuGre::steadyStateZ>, nb::arg("v"))
      .def("torque", &LuGre::torque, nb::arg("z"), nb::arg("v"))
      .def("step_z", &LuGre::stepZ, nb::arg("z"), nb::arg("v1"), nb::arg("h"))
      .def(
          "linearize_step",
          [](const LuGre& lugre, double z, double v0, double h) {
            const TorqueLinearization lin = lugre.linearizeStep(z, v0, h);
            return std::make_pair(lin.c0, lin.c1);
          },
          nb::arg("z"), nb::arg("v0"), nb::arg("h"))
      .def(
          "simulate",
          [](const LuGre& lugre, const VectorCRef& t, const VectorCRef& v, double z0) {
            Vector z(t.size()), tau(t.size());
            simulatePrescribedVelocity(lugre, t, v, z0, z, tau);
            return nb::make_tuple(z, tau);
          },
          nb::arg("t"), nb::arg("v"), nb::arg("z0"));

  // Friction that drifts (docs/method.md §12, friction_drift.hpp).
  nb::class_<FrictionScales>(m, "FrictionScales", "a factor (or rate) per LuGre parameter")
      .def(nb::init<>())
      .def(
          "__init__",
          [](FrictionScales* self, double Fc, double Fs, double Fv, double vs) {
            new (self) FrictionScales{Fc, Fs, Fv, vs};
          },
          nb::arg("Fc"), nb::arg("Fs"), nb::arg("Fv"), nb::arg("vs"))
      .def_rw("Fc", &FrictionScales::Fc)
      .def_rw("Fs", &FrictionScales::Fs)
      .def_rw("Fv", &FrictionScales::Fv)
      .def_rw("vs", &FrictionScales::vs);
  nb::class_<JointThermal>(m, "JointThermal", "one joint's thermal model (docs/method.md §12.1)")
      .def(nb::init<>())
      .def_rw("time_constant", &JointThermal::time_constant)
      .def_rw("resistance", &JointThermal::resistance)
      .def_rw("ambient", &JointThermal::ambient)
      .def_rw("initial", &JointThermal::initial)
      .def_rw("copper_loss", &JointThermal::copper_loss)
      .def_rw("reference", &JointThermal::reference)
      .def_rw("beta", &JointThermal::beta);
  nb::class_<FrictionEvent>(m, "FrictionEvent", "a step of one joint's parameters (§12.3)")
      .def(nb::init<>())
      .def_rw("time", &FrictionEvent::time)
      .def_rw("joint", &FrictionEvent::joint)
      .def_rw("factors", &FrictionEvent::factors);
  nb::class_<FrictionDrift>(m, "FrictionDrift", "thermal model, events and wear (§12)")
      .def(nb::init<>())
      .def_rw("thermal", &FrictionDrift::thermal)
      .def_rw("events", &FrictionDrift::events)
      .def_rw("wear", &FrictionDrift::wear)
      .def_rw("refresh_every", &FrictionDrift::refresh_every)
      .def_rw("refresh_tolerance", &FrictionDrift::refresh_tolerance)
      .def_prop_ro("active", &FrictionDrift::active);
  m.def("check_friction_drift", &checkFrictionDrift, nb::arg("drift"), nb::arg("nv"));

  // The plants' friction step alone, for tests of the drift.
  nb::class_<JointFriction>(m, "JointFrictionCore")
      .def(nb::init<std::vector<LuGre>, int, double>(), nb::arg("joints"), nb::arg("nv"),
           nb::arg("h"))
      .def("set_drift", &JointFriction::setDrift, nb::arg("drift"))
      .def("restart", &JointFriction::restart)
      .def(
          "reset",
          [](JointFriction& f, const VectorCRef& z, const VectorCRef& v) {
            checkStateInput(z, f.z().size(), "z");
            checkStateInput(v, f.z().size(), "v");
            f.reset(z, v);
          },
          nb::arg("z"), nb::arg("v"))
      .def(
          "end_substep",
          [](JointFriction& f, const VectorCRef& tau, const VectorCRef& v) {
            checkStateInput(tau, f.z().size(), "tau");
            checkStateInput(v, f.z().size(), "v");
            f.endSubstep(tau, v);
          },
          nb::arg("tau"), nb::arg("v"))
      .def_prop_ro("time", &JointFriction::time)
      .def_prop_ro("drifting", &JointFriction::drifting)
      .def_prop_ro("temperature", [](const JointFriction& f) { return Vector(f.temperature()); })
      .def_prop_ro("scales", [](const JointFriction& f) { return Vector(f.scales()); })
      .def_prop_ro("torque", [](const JointFriction& f) { return Vector(f.torque()); })
      .def_prop_ro("models", &JointFriction::models)
      .def_prop_ro("nominal", &JointFriction::nominal);

  m.def(
      "piecewise_from_lugre",
      [](const LuGre& lugre, double vmax_pos, double vmax_neg) {
        const auto model = PiecewiseLinearFriction::fromLuGre(lugre, {vmax_pos, vmax_neg});
        return nb::make_tuple(toEigen(model.theta_FS), model.v_sw.positive, model.v_sw.negative);
      },
      nb::arg("lugre"), nb::arg("vmax_pos"), nb::arg("vmax_neg"),
      "(theta_FS, v_sw+, v_sw-) of docs/method.md (8)-(12)");
  m.def(
      "xi_FS",
      [](const VectorCRef& v, double vsw_pos, double vsw_neg) {
        const DirectionalPair v_sw{vsw_pos, vsw_neg};
        checkDirectionalPair(v_sw, "v_sw");
        Eigen::Matrix<double, Eigen::Dynamic, 8, Eigen::RowMajor> xi(v.size(), 8);
        for (Eigen::Index k = 0; k < v.size(); ++k) xi.row(k) = toEigen(xiFS(v[k], v_sw));
        return xi;
      },
      nb::arg("v"), nb::arg("vsw_pos"), nb::arg("vsw_neg"),
      "rows xi_FS(v_k), docs/method.md (12)-(13)");
}
