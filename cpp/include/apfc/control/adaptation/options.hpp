// The options of the adaptive law (docs/method.md §6 and §9), one struct per part of the
// law. Every field is named as in the scenario's [controllers.adaptive] table: the Python
// spec (apfc.scenario.AdaptiveSpec) declares each option once and fills these structs field
// by field (apfc.controllers.fill_gains). The defaults leave the paper's law unchanged.
#pragma once

#include <limits>
#include <optional>

#include "apfc/types.hpp"

namespace apfc {

enum class Adaptation {
  kPaper,   // exactly (18): adaptation never stops, theta^_FD drifts upward inside the layer
  kRobust,  // S replaced by S_delta = S - Phi sat(S/Phi) in (18) (a dead zone), and
            // m^, I^, theta^_FD projected onto >= 0 (docs/method.md §6, "known weakness")
};

enum class FrictionVelocity {
  kMeasured,  // xi_FS, xi_FD evaluated at the measured joint velocity q'
  kDesired,   // ... at the desired velocity q_d' (immune to velocity noise)
};

enum class Regressor {
  kMeasured,  // Y_m, Y_I, xi_FS, xi_FD on the measured state (the paper)
  kDesired,   // on the desired trajectory (Sadegh & Horowitz 1990); overrides FrictionVelocity
};

enum class Leakage {
  kNone,
  kSigma,  // x^' += -sigma gamma (x^ - x_0)        (Ioannou & Kokotovic 1984)
  kE,      // x^' += -sigma |S| gamma (x^ - x_0)    (Narendra & Annaswamy 1987)
};

enum class CompositeStep {
  kExplicit,  // the prediction-error term at the estimates of step k (forward Euler)
  kImplicit,  // ... at the new estimates (backward Euler, docs/method.md §9.3)
};

enum class CompositeInput {
  kCommanded,  // the composite target's torque as commanded
  kApplied,    // ... as applied, after the actuators' limits (Controller::observeAppliedTorque)
};

// How the filter F sees the state's signals (H_x q', -C_x^T q' + D_x, xi_FS) between two
// samples. The torque is held by the actuator, so its filter is exact either way.
enum class CompositeHold {
  kZeroOrder,   // each sample held over the period before it: F[p] runs half a period early,
                // which scales w_x's inertial part by ~(1 - dt / (2 T_f)) (docs/method.md §9.5)
  kFirstOrder,  // linear between the samples: exact for a ramp, the bias O(dt^2)
};

// The composite filter F (docs/method.md (9.3b)).
enum class CompositeFilterOrder {
  kFirstOrder,   // 1/(T_f s + 1): F[d/dt p] = (p - F[p]) / T_f passes the velocity's noise
                 // in p = H_x q' at the full 1/T_f into W and y (errors in the variables)
  kSecondOrder,  // 1/(T_f s + 1)^2: F[d/dt p] = (F1[p] - F[p]) / T_f, with F1 the first
                 // stage, rolls that noise off as 1/(T_f^2 omega)
};

// The state the composite regression reads (docs/method.md (9.5e)).
enum class CompositeRegression {
  kMeasured,    // W, y on the measured state: least squares, whose noisy W and y bias
                // (m^, I^) under coarse sensing (errors in the variables)
  kInstrument,  // ... with Z = W's filter on (q_d, q_d') in the gain's rows, where least
                // squares has W: free of the measured velocity's noise, so the fixed point
                // Z^T R eps = 0 is the instrumental-variable one; eps stays measured
  kDesired,     // W and y (w_R) on (q_d, q_d') (desired compensation in the prediction)
};

enum class CompositeGain {
  kGradient,      // the diagonal gains gamma_m, gamma_I, Gamma_FS
  kLeastSquares,  // Slotine & Li's P(t) on x = (m, I, theta_FS) (docs/method.md §9.5)
  kInformation,   // ... the same law with Omega = P^-1 as its state (arrow-shaped, §9.5)
};

// [min, max] of one estimate; the default is unbounded.
struct Bounds {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
};

// [min, max] of a group of per-joint estimates, each side nv x width, or empty (unbounded).
struct RowBounds {
  Matrix min, max;
};

// The dead zone on S (DeadZone, docs/method.md §9.3).
struct DeadZoneOptions {
  Vector dead_zone;  // delta per joint, >= 0; empty: none ("robust" uses Phi)
};

// The projection boxes (ParameterBox, docs/method.md §9.3).
struct BoxOptions {
  Bounds m_bounds, I_bounds;
  RowBounds theta_FS_bounds;  // nv x 8 sides
  RowBounds theta_FD_bounds;  // nv x 2 sides
};

// The leakage toward the nominal x_0 = (m_nominal, I_nominal, 0, 0) (LeakageTerm, §9.3).
struct LeakageOptions {
  Leakage leakage = Leakage::kNone;
  double sigma_m = 0.0, sigma_I = 0.0, sigma_FS = 0.0, sigma_FD = 0.0;  // >= 0
  double m_nominal = 0.0, I_nominal = 0.0;
};

// Composite adaptation (CompositeFilter, Slotine & Li 1989, docs/method.md §9.3, §9.5).
struct CompositeOptions {
  bool composite = false;
  double composite_time_constant = 0.05;  // T_f > 0 of the filter 1/(T_f s + 1) [s]
  Vector composite_weight;                // R per joint, >= 0; empty: 1 for every joint
  CompositeStep composite_step = CompositeStep::kExplicit;
  // theta^_FS in the prediction as well: y = F[tau] - w_R = W (m, I) + sum_i F[xi_FS,i]
  // theta_FS,i, so a friction estimate still learning does not leak into m^ and I^ (§9.5).
  bool composite_friction = false;
  // Joint i's row counts only once |q'_i| >= composite_min_speed_i has held for
  // composite_gate_memory T_f (3: the filter's memory), so that no reversal is in its
  // filtered signals. Empty: every sample.
  Vector composite_min_speed;
  double composite_gate_memory = 3.0;  // that hold, in T_f (> 0)
  CompositeInput composite_input = CompositeInput::kCommanded;
  CompositeHold composite_signal_hold = CompositeHold::kZeroOrder;
  CompositeFilterOrder composite_filter = CompositeFilterOrder::kFirstOrder;
  // At a payload change the robot program knows of (Controller::payloadChanged), every row
  // counts again only once composite_gate_memory T_f have passed: until then the filtered
  // signals mix the two payloads, which no single (m, I) explains (docs/method.md §9.5).
  bool composite_event_gate = false;
  // Not kMeasured: needs the friction rows at q_d' (regressor or friction_velocity
  // "desired") with composite_friction, so that phi is free of the measured velocity too.
  CompositeRegression composite_regression = CompositeRegression::kMeasured;
};

// The gain of x = (m, I, theta_FS): diagonal, or the least-squares P(t) (§9.5).
struct GainOptions {
  CompositeGain composite_gain = CompositeGain::kGradient;
  double composite_forgetting = 0.0;  // lambda_0 >= 0 [1/s] of the least-squares gains
  // The information form only: forget at lambda_0 rho, rho = max_j Omega_jj P0_jj >= 1, which
  // is the covariance form's forgetting along the most informed coordinate (§9.5).
  bool composite_forgetting_scaled = false;
  // The information form only: lambda_F >= 0 [1/s], the rate of theta_FS's blocks, so that
  // the friction, which drifts over minutes, forgets slower than the payload, which steps
  // (docs/method.md §9.5, time-scale separation). Empty: lambda_0 for every block.
  std::optional<double> composite_friction_forgetting;
  // The information form only: at a payload change the robot program knows of (a grasp, a
  // release; Controller::payloadChanged), Omega's head goes back to Omega_0's and its
  // coupling to theta_FS to 0, so that m^ and I^ learn the new payload afresh while the
  // friction's blocks keep their information (docs/method.md §9.5, (9.5d)).
  bool composite_payload_restart = false;
};

struct AdaptiveGains {
  // The paper's law (17)-(18).
  Vector Lambda, K_S;    // shared with the model-based controller, > 0
  Vector Phi;            // boundary-layer width per joint, > 0
  Vector D_FM;           // bound on the friction-model error d, >= 0
  double gamma_m = 0.0;  // >= 0 (0 freezes m^)
  double gamma_I = 0.0;  // >= 0
  Matrix Gamma_FS;       // nv x 8, >= 0
  Matrix Gamma_FD;       // nv x 2, >= 0
  Matrix v_sw;           // nv x 2: the controller's guess of (v_sw+, v_sw-) per joint, > 0
  Adaptation adaptation = Adaptation::kPaper;
  FrictionVelocity friction_velocity = FrictionVelocity::kMeasured;
  // false: the paper's model, Y_I = H_I ar without the C_I vr term (exact for a SCARA,
  // an approximation for a general arm; kept for the ablation).
  bool include_C_I = true;
  Regressor regressor = Regressor::kMeasured;
  double desired_feedback = 0.0;  // k_e >= 0 of the extra term -k_e |e|^2 S ("desired" only)
  // The parts (docs/method.md §9), applied in this order inside a step.
  DeadZoneOptions dead_zone;
  CompositeOptions composite;
  GainOptions gain;
  LeakageOptions leakage;
  BoxOptions box;
};

}  // namespace apfc
