// The parts of the adaptive law (cpp/include/apfc/control/adaptation), bound one by one so
// that tests/test_adaptation_parts.py checks each against its formula in docs/method.md §9.
// Not a user interface: the controller composes the parts (AdaptiveController).
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/tuple.h>

#include "apfc/control/adaptation/composite_filter.hpp"
#include "apfc/control/adaptation/dead_zone.hpp"
#include "apfc/control/adaptation/diagonal_gain.hpp"
#include "apfc/control/adaptation/information_gain.hpp"
#include "apfc/control/adaptation/leakage.hpp"
#include "apfc/control/adaptation/least_squares_gain.hpp"
#include "apfc/control/adaptation/parameter_box.hpp"
#include "py_estimates.hpp"
#include "py_robot.hpp"

namespace nb = nanobind;
using namespace apfc;

namespace {

nb::tuple asTuple(const AdaptiveEstimates& e) {
  return nb::make_tuple(e.m, e.I, ThetaFS(e.theta_FS), ThetaFD(e.theta_FD));
}

// The inputs of one law step, owned (LawInputs holds references).
struct PyLawInputs {
  Vector S_delta, Y_m, Y_I, friction_speed, eps, row_weight;
  FrictionRows xi_FS, phi;
  Matrix W;
  LawInputs view() const {
    // Z = W: the instrument ((9.5e)) is the controller's (tests/test_adaptation_laws.py)
    return {S_delta, Y_m, Y_I, xi_FS, friction_speed, W, W, eps, phi, row_weight};
  }
};

PyLawInputs lawInputs(const Vector& S_delta, const Vector& Y_m, const Vector& Y_I,
                      const ThetaFS& xi_FS, const Vector& friction_speed, const Matrix& W,
                      const Vector& eps, const ThetaFS& phi, const Vector& row_weight) {
  const Eigen::Index n = S_delta.size();
  if (Y_m.size() != n || Y_I.size() != n || xi_FS.rows() != n || friction_speed.size() != n ||
      W.rows() != n || W.cols() != 2 || eps.size() != n || phi.rows() != n ||
      row_weight.size() != n) {
    throw std::invalid_argument("law inputs: every input needs one entry (row) per joint");
  }
  return {S_delta, Y_m, Y_I, friction_speed, eps, row_weight, xi_FS, phi, W};
}

// The law's own gains, checked as AdaptiveController checks them before it makes the parts:
// Gamma_FS (n x 8) and Gamma_FD (n x 2) give the joint count n, and every gain is finite.
Eigen::Index checkedLawGains(const AdaptiveGains& g, double dt) {
  const Eigen::Index n = g.Gamma_FS.rows();
  check::jointCount(n, "Gamma_FS rows");
  if (g.Gamma_FS.cols() != 8 || g.Gamma_FD.rows() != n || g.Gamma_FD.cols() != 2) {
    check::fail("Gamma_FS must be nv x 8 and Gamma_FD nv x 2");
  }
  if (!g.Gamma_FS.allFinite() || !g.Gamma_FD.allFinite()) {
    check::fail("Gamma_FS and Gamma_FD must be finite");
  }
  check::finite(g.gamma_m, "gamma_m");
  check::finite(g.gamma_I, "gamma_I");
  check::step(dt, "dt");
  return n;
}

// A law step's inputs and estimates against the joint count the law was made for (a part
// reads every row it was made for: fewer rows read past the buffers).
void checkStepRows(const PyLawInputs& in, Eigen::Index theta_FS_rows, Eigen::Index nv) {
  check::size(in.S_delta.size(), nv, "law inputs (S_delta)");
  check::rows(theta_FS_rows, nv, "theta_FS");
}

// A part of the law with the joint count it was made for.
template <class Part>
struct Sized : Part {
  Sized(Part part, Eigen::Index nv) : Part(std::move(part)), nv(nv) {}
  Eigen::Index nv;
};

// Either form of the least-squares gain (covariance or information, docs/method.md §9.5):
// the same constructor and step, checked the same way; the caller adds the form's matrix.
template <class Form>
nb::class_<Sized<Form>> bindLeastSquaresForm(nb::module_& parts, const char* name) {
  return nb::class_<Sized<Form>>(parts, name)
      .def(
          "__init__",
          [](Sized<Form>* self, const AdaptiveGains& gains, double dt) {
            const Eigen::Index n = checkedLawGains(gains, dt);
            new (self) Sized<Form>(Form(gains, dt, true), n);
          },
          nb::arg("gains"), nb::arg("dt"))
      .def(
          "step",
          [](Sized<Form>& g, const PyLawInputs& in, const LeakageTerm& leakage,
             const ParameterBox& box, double m_, double I, const ThetaFS& fs, const ThetaFD& fd) {
            checkStepRows(in, fs.rows(), g.nv);
            check::rows(box.lower().theta_FS.rows(), g.nv, "box");
            AdaptiveEstimates e = makeEstimates(m_, I, fs, fd);
            g.step(in.view(), leakage, box, e);
            return asTuple(e);
          },
          nb::arg("inputs"), nb::arg("leakage"), nb::arg("box"), nb::arg("m"), nb::arg("I"),
          nb::arg("theta_FS"), nb::arg("theta_FD"), "x_{k+1} (before the clip)");
}

}  // namespace

void bindAdaptation(nb::module_& m) {
  nb::module_ parts = m.def_submodule("adaptation", "the parts of the adaptive law, for tests");
  nb::class_<DeadZone>(parts, "DeadZone")
      .def(
          "__init__",
          [](DeadZone* self, const DeadZoneOptions& options, Adaptation adaptation,
             const Vector& Phi, long long nv) {
            check::jointCount(nv, "nv");
            check::finiteVector(Phi, static_cast<Eigen::Index>(nv), "Phi");
            new (self) DeadZone(options, adaptation, Phi, static_cast<Eigen::Index>(nv));
          },
          nb::arg("options"), nb::arg("adaptation"), nb::arg("Phi"), nb::arg("nv"))
      .def(
          "apply",
          [](const DeadZone& z, const Vector& S) {
            if (S.size() != z.width().size()) throw std::invalid_argument("S has the wrong size");
            Vector out(S.size());
            z.apply(S, out);
            return out;
          },
          nb::arg("S"), "S_delta = S - delta sat(S/delta) per joint")
      .def_prop_ro("width", [](const DeadZone& z) { return z.width(); });

  nb::class_<ParameterBox>(parts, "ParameterBox")
      .def(
          "__init__",
          [](ParameterBox* self, const BoxOptions& options, Adaptation adaptation, long long nv) {
            check::jointCount(nv, "nv");
            new (self) ParameterBox(options, adaptation, static_cast<Eigen::Index>(nv));
          },
          nb::arg("options"), nb::arg("adaptation"), nb::arg("nv"))
      .def_prop_ro("active", &ParameterBox::active)
      .def(
          "clip",
          [](const ParameterBox& box, double m_, double I, const ThetaFS& fs, const ThetaFD& fd) {
            AdaptiveEstimates e = makeEstimates(m_, I, fs, fd);
            if (e.theta_FS.rows() != box.lower().theta_FS.rows()) {
              throw std::invalid_argument("estimates have the wrong number of joints");
            }
            box.clip(e);
            return asTuple(e);
          },
          nb::arg("m"), nb::arg("I"), nb::arg("theta_FS"), nb::arg("theta_FD"))
      .def(
          "project_in_metric",
          [](const ParameterBox& box, Vector x, const Matrix& P) {
            const Eigen::Index N = 2 + 8 * box.lower().theta_FS.rows();
            if (x.size() != N || P.rows() != N || P.cols() != N) {
              throw std::invalid_argument("x and P must be of size 2 + 8 nv");
            }
            box.projectInMetric(x, P);
            return x;
          },
          nb::arg("x"), nb::arg("P"));

  nb::class_<LeakageTerm>(parts, "LeakageTerm")
      .def(nb::init<const LeakageOptions&>(), nb::arg("options"))
      .def_prop_ro("active", &LeakageTerm::active)
      .def("payload_scale", &LeakageTerm::payloadScale, nb::arg("S_delta"))
      .def("joint_scale", &LeakageTerm::jointScale, nb::arg("S_delta_i"))
      .def("mass_rate", &LeakageTerm::massRate, nb::arg("m"), nb::arg("scale"))
      .def("inertia_rate", &LeakageTerm::inertiaRate, nb::arg("I"), nb::arg("scale"));

  nb::class_<PyLawInputs>(parts, "LawInputs")
      .def(
          "__init__",
          [](PyLawInputs* self, const Vector& S_delta, const Vector& Y_m, const Vector& Y_I,
             const ThetaFS& xi_FS, const Vector& friction_speed, const Matrix& W, const Vector& eps,
             const ThetaFS& phi, const Vector& row_weight) {
            new (self) PyLawInputs(
                lawInputs(S_delta, Y_m, Y_I, xi_FS, friction_speed, W, eps, phi, row_weight));
          },
          nb::arg("S_delta"), nb::arg("Y_m"), nb::arg("Y_I"), nb::arg("xi_FS"),
          nb::arg("friction_speed"), nb::arg("W"), nb::arg("eps"), nb::arg("phi"),
          nb::arg("row_weight"));

  nb::class_<Sized<DiagonalGain>>(parts, "DiagonalGain")
      .def(
          "__init__",
          [](Sized<DiagonalGain>* self, const AdaptiveGains& gains, double dt) {
            const Eigen::Index n = checkedLawGains(gains, dt);
            new (self) Sized<DiagonalGain>(DiagonalGain(gains, dt), n);
          },
          nb::arg("gains"), nb::arg("dt"))
      .def(
          "step",
          [](Sized<DiagonalGain>& g, const PyLawInputs& in, const LeakageTerm& leakage, double m_,
             double I, const ThetaFS& fs, const ThetaFD& fd) {
            checkStepRows(in, fs.rows(), g.nv);
            AdaptiveEstimates e = makeEstimates(m_, I, fs, fd);
            g.step(in.view(), leakage, e);
            return asTuple(e);
          },
          nb::arg("inputs"), nb::arg("leakage"), nb::arg("m"), nb::arg("I"), nb::arg("theta_FS"),
          nb::arg("theta_FD"), "x_{k+1} (before the box)");

  bindLeastSquaresForm<LeastSquaresGain>(parts, "LeastSquaresGain")
      .def_prop_ro("P", [](const Sized<LeastSquaresGain>& g) { return g.P(); });
  bindLeastSquaresForm<InformationGain>(parts, "InformationGain")
      .def_prop_ro(
          "information", [](const Sized<InformationGain>& g) { return g.information(); },
          "Omega = P^-1, dense N x N (its arrow: docs/method.md §9.5)");

  nb::class_<CompositeFilter>(parts, "CompositeFilter")
      .def(
          "__init__",
          [](CompositeFilter* self, const PyRobot& robot, const CompositeOptions& options,
             double dt) {
            check::step(dt, "dt");
            new (self) CompositeFilter(robot.model(), options, dt);
          },
          nb::arg("robot"), nb::arg("options"), nb::arg("dt"))
      .def(
          "update",
          [](CompositeFilter& f, const VectorCRef& q, const VectorCRef& v, const ThetaFS& xi_FS,
             double m_, double I, const ThetaFS& fs, const ThetaFD& fd) {
            if (q.size() != f.W().rows() || v.size() != q.size() || xi_FS.rows() != q.size()) {
              throw std::invalid_argument("q, v and xi_FS need one entry (row) per joint");
            }
            // the controller's step range (Controller::step): finite, within kMaxStepInput
            for (const auto* x : {&q, &v}) {
              if (!((x->array().abs() <= kMaxStepInput).all())) {
                check::fail("q and v must be finite and within +-" + check::number(kMaxStepInput));
              }
            }
            if (!xi_FS.allFinite()) check::fail("xi_FS must be finite");
            // The filter reads the measured pass of the controller's step (Y_R at (q, v)).
            DynamicsWorkspace measured(f.robot());
            measured.pass.keep_momentum_terms = true;  // as the controller sets it (composite)
            PayloadRegressors unused(static_cast<int>(q.size()));
            computePayloadRegressors(f.robot(), measured, q, v, v, Vector::Zero(q.size()), unused);
            f.update(measured, v, xi_FS, makeEstimates(m_, I, fs, fd));
          },
          nb::arg("q"), nb::arg("v"), nb::arg("xi_FS"), nb::arg("m"), nb::arg("I"),
          nb::arg("theta_FS"), nb::arg("theta_FD"))
      .def(
          "record_torque",
          [](CompositeFilter& f, const Vector& tau, const Vector& tau_FS) {
            if (tau.size() != f.W().rows() || tau_FS.size() != tau.size()) {
              throw std::invalid_argument("tau and tau_FS need one entry per joint");
            }
            if (!tau.allFinite() || !tau_FS.allFinite())
              check::fail("tau and tau_FS must be finite");
            for (Eigen::Index i = 0; i < tau.size(); ++i) f.recordTorque(i, tau[i], tau_FS[i]);
          },
          nb::arg("tau"), nb::arg("tau_FS"))
      .def_prop_ro("W", [](const CompositeFilter& f) { return f.W(); })
      .def_prop_ro("eps", [](const CompositeFilter& f) { return f.eps(); })
      .def_prop_ro("phi", [](const CompositeFilter& f) { return ThetaFS(f.phi()); })
      .def_prop_ro("row_weight", [](const CompositeFilter& f) { return f.rowWeight(); });
}
