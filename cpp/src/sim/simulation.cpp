#include "apfc/sim/simulation.hpp"

#include <cmath>
#include <sstream>

namespace apfc {

void SimulationLog::resize(Eigen::Index samples, int nv, int num_estimates) {
  t = Vector::Zero(samples);
  V = Vector::Zero(samples);
  q = RowMatrix::Zero(samples, nv);
  v = RowMatrix::Zero(samples, nv);
  q_d = RowMatrix::Zero(samples, nv);
  tau = RowMatrix::Zero(samples, nv);
  tau_F = RowMatrix::Zero(samples, nv);
  S = RowMatrix::Zero(samples, nv);
  estimates = RowMatrix::Zero(samples, num_estimates);
}

namespace {

void checkReference(const ReferenceSamples& reference, int nv) {
  const Eigen::Index n = reference.q.rows();
  if (n < 1) throw std::invalid_argument("the reference has no samples");
  for (const RowMatrix* m : {&reference.q, &reference.v, &reference.a}) {
    if (m->rows() != n || m->cols() != nv) {
      std::ostringstream msg;
      msg << "the reference arrays must all be " << n << " x " << nv << " (samples x joints)";
      throw std::invalid_argument(msg.str());
    }
  }
  if (!reference.q.allFinite() || !reference.v.allFinite() || !reference.a.allFinite()) {
    throw std::invalid_argument("the reference contains NaN or infinite values");
  }
}

// Returns the first joint whose state is not finite or runs away, or -1.
int divergedJoint(const Plant& plant, double runaway_speed) {
  for (int i = 0; i < plant.nv(); ++i) {
    if (!std::isfinite(plant.v()[i]) || !(std::abs(plant.v()[i]) <= runaway_speed)) return i;
  }
  for (int i = 0; i < plant.q().size(); ++i) {
    if (!std::isfinite(plant.q()[i])) return std::min(i, plant.nv() - 1);
  }
  return -1;
}

[[noreturn]] void reportDivergence(const Plant& plant, int joint, double time) {
  std::ostringstream msg;
  msg << "simulation diverged at t = " << time << " s: joint '"
      << plant.jointNames()[static_cast<std::size_t>(joint)] << "' has q = "
      << plant.q()[std::min<Eigen::Index>(joint, plant.q().size() - 1)]
      << ", q' = " << plant.v()[joint];
  throw SimulationDiverged(msg.str(), time, joint);
}

}  // namespace

void runClosedLoop(Plant& plant, Controller& controller, const ReferenceSamples& reference,
                   const SimulationSettings& settings, SimulationLog& log,
                   const AdaptiveEstimates* truth) {
  const int nv = plant.nv();
  if (controller.nv() != nv) throw std::invalid_argument("controller and plant sizes differ");
  if (plant.nq() != nv) {
    throw std::invalid_argument("the closed loop needs nq == nv (no continuous or free joints)");
  }
  checkReference(reference, nv);
  if (!(settings.control_period > 0.0) || settings.substeps < 1) {
    throw std::invalid_argument("control_period must be > 0 and substeps >= 1");
  }
  const auto* adaptive = dynamic_cast<const AdaptiveController*>(&controller);
  if (truth && !adaptive) throw std::invalid_argument("a truth for V needs an adaptive controller");

  const Eigen::Index samples = reference.q.rows();
  log.resize(samples, nv, controller.numEstimates());
  Vector q_d(nv), v_d(nv), a_d(nv), tau(nv), HS(nv), estimates(controller.numEstimates());

  // --- the loop: no allocation below this line ---
  for (Eigen::Index k = 0; k < samples; ++k) {
    const double t = static_cast<double>(k) * settings.control_period;
    q_d = reference.q.row(k).transpose();
    v_d = reference.v.row(k).transpose();
    a_d = reference.a.row(k).transpose();
    controller.writeEstimates(estimates);
    // The estimation-error part of V at t_k, before the step updates the estimates.
    const double V_parameters = truth ? adaptive->parameterLyapunov(*truth) : 0.0;
    controller.step(t, plant.q(), plant.v(), q_d, v_d, a_d, tau);

    log.t[k] = t;
    log.q.row(k) = plant.q().transpose();
    log.v.row(k) = plant.v().transpose();
    log.q_d.row(k) = q_d.transpose();
    log.tau.row(k) = tau.transpose();
    log.tau_F.row(k) = plant.frictionTorque().transpose();
    log.S.row(k) = controller.S().transpose();
    log.estimates.row(k) = estimates.transpose();
    if (truth) {
      const Vector& S = controller.S();
      HS.noalias() = plant.massMatrix() * S;
      log.V[k] = 0.5 * S.dot(HS) + V_parameters;  // (19)
    }
    if (k + 1 == samples) break;  // the last sample is logged, not integrated past
    for (int s = 0; s < settings.substeps; ++s) {
      plant.substep(tau);
      const int joint = divergedJoint(plant, settings.runaway_speed);
      if (joint >= 0) {
        reportDivergence(plant, joint, t + (s + 1) * settings.control_period / settings.substeps);
      }
    }
  }
}

}  // namespace apfc
