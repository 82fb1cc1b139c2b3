// The controllers (cpp/include/apfc/control).
#include <memory>
#include <vector>

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include "apfc/control/adaptive_controller.hpp"
#include "apfc/control/friction_feedforward_controller.hpp"
#include "apfc/control/model_based_controller.hpp"
#include "apfc/control/pid_controller.hpp"
#include "py_estimates.hpp"
#include "py_robot.hpp"

using namespace apfc;

namespace {

void checkStepSizes(const Controller& c, const VectorCRef& q, const VectorCRef& v,
                    const VectorCRef& q_d, const VectorCRef& v_d, const VectorCRef& a_d) {
  const Eigen::Index n = c.nv();
  const std::pair<const VectorCRef*, const char*> args[] = {
      {&q, "q"}, {&v, "v"}, {&q_d, "q_d"}, {&v_d, "v_d"}, {&a_d, "a_d"}};
  for (const auto& [x, name] : args) {
    if (x->size() != n) {
      throw InvalidArgument(std::string(name) + " has " + std::to_string(x->size()) +
                            " entries, expected " + std::to_string(n));
    }
  }
}

}  // namespace

void bindControl(nb::module_& m) {
  nb::enum_<StepStatus>(m, "StepStatus")
      .value("ok", StepStatus::kOk)
      .value("non_finite_measurement", StepStatus::kNonFiniteMeasurement)
      .value("non_finite_reference", StepStatus::kNonFiniteReference)
      .value("input_out_of_range", StepStatus::kInputOutOfRange)
      .value("non_finite_torque", StepStatus::kNonFiniteTorque);
  nb::enum_<Adaptation>(m, "Adaptation")
      .value("paper", Adaptation::kPaper)
      .value("robust", Adaptation::kRobust);
  nb::enum_<FrictionVelocity>(m, "FrictionVelocity")
      .value("measured", FrictionVelocity::kMeasured)
      .value("desired", FrictionVelocity::kDesired);
  nb::enum_<Regressor>(m, "Regressor")
      .value("measured", Regressor::kMeasured)
      .value("desired", Regressor::kDesired);
  nb::enum_<Leakage>(m, "Leakage")
      .value("none", Leakage::kNone)
      .value("sigma", Leakage::kSigma)
      .value("e", Leakage::kE);

  nb::class_<Controller>(m, "Controller")
      .def_prop_ro("nv", &Controller::nv)
      .def("reset", &Controller::reset)
      .def(
          "step",
          [](Controller& c, double t, const VectorCRef& q, const VectorCRef& v,
             const VectorCRef& q_d, const VectorCRef& v_d, const VectorCRef& a_d) {
            checkStepSizes(c, q, v, q_d, v_d, a_d);
            Vector tau(c.nv());
            const StepStatus status = c.step(t, q, v, q_d, v_d, a_d, tau);
            return std::make_pair(tau, status);
          },
          nb::arg("t"), nb::arg("q"), nb::arg("v"), nb::arg("q_d"), nb::arg("v_d"), nb::arg("a_d"),
          "(tau, status) for one control step")
      .def(
          "observe_applied_torque",
          [](Controller& c, const VectorCRef& tau) {
            check::finiteVector(tau, c.nv(), "tau");  // a NaN would stay in the filters
            c.observeAppliedTorque(tau);
          },
          nb::arg("tau"), "the torque the actuators applied for the last step's command")
      .def("payload_changed", &Controller::payloadChanged,
           "the payload changed now (a grasp or a release the robot program knows of)")
      .def_prop_ro("S", [](const Controller& c) { return c.S(); })
      .def_prop_ro("num_estimates", &Controller::numEstimates)
      .def("estimates_vector", [](const Controller& c) {
        Vector out(c.numEstimates());
        c.writeEstimates(out);
        return out;
      });

  nb::class_<PidGains>(m, "PidGains")
      .def(nb::init<>())
      .def_rw("Kp", &PidGains::Kp)
      .def_rw("Ki", &PidGains::Ki)
      .def_rw("Kd", &PidGains::Kd)
      .def_rw("integral_limit", &PidGains::integral_limit);
  nb::class_<PidController, Controller>(m, "PidController")
      .def(nb::init<const PidGains&, double>(), nb::arg("gains"), nb::arg("dt"))
      .def_prop_ro("integral", [](const PidController& c) { return c.integral(); });

  nb::class_<SlidingGains>(m, "SlidingGains")
      .def(nb::init<>())
      .def_rw("Lambda", &SlidingGains::Lambda)
      .def_rw("K_S", &SlidingGains::K_S);
  nb::class_<ModelBasedController, Controller>(m, "ModelBasedController")
      .def(
          "__init__",
          [](ModelBasedController* self, const PyRobot& robot, const SlidingGains& gains) {
            new (self) ModelBasedController(robot.model(), gains);
          },
          nb::arg("robot"), nb::arg("gains"));
  nb::class_<FrictionFeedforwardController, ModelBasedController>(
      m, "FrictionFeedforwardController",
      "tau = Y_R - K_S S + tau_FS(q_d') of a fixed friction model (docs/method.md §7.1)")
      .def(
          "__init__",
          [](FrictionFeedforwardController* self, const PyRobot& robot, const SlidingGains& gains,
             std::vector<LuGre> friction_model) {
            new (self)
                FrictionFeedforwardController(robot.model(), gains, std::move(friction_model));
          },
          nb::arg("robot"), nb::arg("gains"), nb::arg("friction_model"))
      .def_prop_ro(
          "friction_model",
          [](const FrictionFeedforwardController& c) { return c.frictionModel(); },
          "the fixed LuGre model per joint (only its static curve (7) is used)");

  nb::enum_<CompositeStep>(m, "CompositeStep")
      .value("explicit", CompositeStep::kExplicit)
      .value("implicit", CompositeStep::kImplicit);
  nb::enum_<CompositeInput>(m, "CompositeInput")
      .value("commanded", CompositeInput::kCommanded)
      .value("applied", CompositeInput::kApplied);
  nb::enum_<CompositeHold>(m, "CompositeHold")
      .value("zero_order", CompositeHold::kZeroOrder)
      .value("first_order", CompositeHold::kFirstOrder);
  nb::enum_<CompositeFilterOrder>(m, "CompositeFilterOrder")
      .value("first_order", CompositeFilterOrder::kFirstOrder)
      .value("second_order", CompositeFilterOrder::kSecondOrder);
  nb::enum_<CompositeRegression>(m, "CompositeRegression")
      .value("measured", CompositeRegression::kMeasured)
      .value("instrument", CompositeRegression::kInstrument)
      .value("desired", CompositeRegression::kDesired);
  nb::enum_<CompositeGain>(m, "CompositeGain")
      .value("gradient", CompositeGain::kGradient)
      .value("least_squares", CompositeGain::kLeastSquares)
      .value("information", CompositeGain::kInformation);

  // The parts' options (apfc/control/adaptation/options.hpp): the field names are the
  // scenario's [controllers.adaptive] names, which apfc.controllers.fill_gains relies on.
  nb::class_<Bounds>(m, "Bounds", "[min, max] of one estimate")
      .def(nb::init<>())
      .def(
          "__init__", [](Bounds* self, double min, double max) { new (self) Bounds{min, max}; },
          nb::arg("min"), nb::arg("max"))
      .def_rw("min", &Bounds::min)
      .def_rw("max", &Bounds::max);
  nb::class_<RowBounds>(m, "RowBounds", "[min, max] of per-joint rows (empty: unbounded)")
      .def(nb::init<>())
      .def(
          "__init__",
          [](RowBounds* self, const Matrix& min, const Matrix& max) {
            new (self) RowBounds{min, max};
          },
          nb::arg("min"), nb::arg("max"))
      .def_rw("min", &RowBounds::min)
      .def_rw("max", &RowBounds::max);
  nb::class_<DeadZoneOptions>(m, "DeadZoneOptions")
      .def(nb::init<>())
      .def_rw("dead_zone", &DeadZoneOptions::dead_zone);
  nb::class_<BoxOptions>(m, "BoxOptions")
      .def(nb::init<>())
      .def_rw("m_bounds", &BoxOptions::m_bounds)
      .def_rw("I_bounds", &BoxOptions::I_bounds)
      .def_rw("theta_FS_bounds", &BoxOptions::theta_FS_bounds)
      .def_rw("theta_FD_bounds", &BoxOptions::theta_FD_bounds);
  nb::class_<LeakageOptions>(m, "LeakageOptions")
      .def(nb::init<>())
      .def_rw("leakage", &LeakageOptions::leakage)
      .def_rw("sigma_m", &LeakageOptions::sigma_m)
      .def_rw("sigma_I", &LeakageOptions::sigma_I)
      .def_rw("sigma_FS", &LeakageOptions::sigma_FS)
      .def_rw("sigma_FD", &LeakageOptions::sigma_FD)
      .def_rw("m_nominal", &LeakageOptions::m_nominal)
      .def_rw("I_nominal", &LeakageOptions::I_nominal);
  nb::class_<CompositeOptions>(m, "CompositeOptions")
      .def(nb::init<>())
      .def_rw("composite", &CompositeOptions::composite)
      .def_rw("composite_time_constant", &CompositeOptions::composite_time_constant)
      .def_rw("composite_weight", &CompositeOptions::composite_weight)
      .def_rw("composite_step", &CompositeOptions::composite_step)
      .def_rw("composite_friction", &CompositeOptions::composite_friction)
      .def_rw("composite_min_speed", &CompositeOptions::composite_min_speed)
      .def_rw("composite_gate_memory", &CompositeOptions::composite_gate_memory)
      .def_rw("composite_input", &CompositeOptions::composite_input)
      .def_rw("composite_signal_hold", &CompositeOptions::composite_signal_hold)
      .def_rw("composite_filter", &CompositeOptions::composite_filter)
      .def_rw("composite_event_gate", &CompositeOptions::composite_event_gate)
      .def_rw("composite_regression", &CompositeOptions::composite_regression);
  nb::class_<GainOptions>(m, "GainOptions")
      .def(nb::init<>())
      .def_rw("composite_gain", &GainOptions::composite_gain)
      .def_rw("composite_forgetting", &GainOptions::composite_forgetting)
      .def_rw("composite_forgetting_scaled", &GainOptions::composite_forgetting_scaled)
      .def_rw("composite_friction_forgetting", &GainOptions::composite_friction_forgetting)
      .def_rw("composite_payload_restart", &GainOptions::composite_payload_restart);

  nb::class_<AdaptiveGains>(m, "AdaptiveGains")
      .def(nb::init<>())
      .def_rw("Lambda", &AdaptiveGains::Lambda)
      .def_rw("K_S", &AdaptiveGains::K_S)
      .def_rw("Phi", &AdaptiveGains::Phi)
      .def_rw("D_FM", &AdaptiveGains::D_FM)
      .def_rw("gamma_m", &AdaptiveGains::gamma_m)
      .def_rw("gamma_I", &AdaptiveGains::gamma_I)
      .def_rw("Gamma_FS", &AdaptiveGains::Gamma_FS)
      .def_rw("Gamma_FD", &AdaptiveGains::Gamma_FD)
      .def_rw("v_sw", &AdaptiveGains::v_sw, "nv x 2: (positive, negative) per joint")
      .def_rw("adaptation", &AdaptiveGains::adaptation)
      .def_rw("friction_velocity", &AdaptiveGains::friction_velocity)
      .def_rw("include_C_I", &AdaptiveGains::include_C_I)
      .def_rw("regressor", &AdaptiveGains::regressor)
      .def_rw("desired_feedback", &AdaptiveGains::desired_feedback)
      .def_rw("dead_zone", &AdaptiveGains::dead_zone)
      .def_rw("box", &AdaptiveGains::box)
      .def_rw("leakage", &AdaptiveGains::leakage)
      .def_rw("composite", &AdaptiveGains::composite)
      .def_rw("gain", &AdaptiveGains::gain);
  nb::class_<AdaptiveController, Controller>(m, "AdaptiveController")
      .def(
          "__init__",
          [](AdaptiveController* self, const PyRobot& robot, const AdaptiveGains& gains,
             double dt) { new (self) AdaptiveController(robot.model(), gains, dt); },
          nb::arg("robot"), nb::arg("gains"), nb::arg("dt"))
      .def_prop_ro(
          "estimates",
          [](const AdaptiveController& c) {
            const AdaptiveEstimates& e = c.estimates();
            return nb::make_tuple(e.m, e.I, ThetaFS(e.theta_FS), ThetaFD(e.theta_FD));
          },
          "(m^, I^, theta^_FS (nv x 8), theta^_FD (nv x 2))")
      .def(
          "parameter_lyapunov",
          [](const AdaptiveController& c, double m, double I, const ThetaFS& theta_FS,
             const ThetaFD& theta_FD) {
            return c.parameterLyapunov(makeEstimates(c.nv(), m, I, theta_FS, theta_FD, "truth"));
          },
          nb::arg("m"), nb::arg("I"), nb::arg("theta_FS"), nb::arg("theta_FD"))
      .def_prop_ro(
          "composite_regressor", [](const AdaptiveController& c) { return c.compositeRegressor(); },
          "W = (w_m, w_I) of the composite law's last step (nv x 2)")
      .def_prop_ro(
          "prediction_error", [](const AdaptiveController& c) { return c.predictionError(); },
          "eps = W (m^, I^) - y of the composite law's last step");
}
