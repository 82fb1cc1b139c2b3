#include "apfc/sim/simulation.hpp"

#include <cmath>
#include <sstream>

namespace apfc {

void SimulationLog::resize(Eigen::Index rows, int nv, int num_estimates) {
  t = Vector::Zero(rows);
  V = Vector::Zero(rows);
  for (RowMatrix* m : {&q, &v, &q_measured, &v_measured, &q_d, &tau, &tau_applied, &saturated,
                       &rate_limited, &tau_F, &S}) {
    *m = RowMatrix::Zero(rows, nv);
  }
  estimates = RowMatrix::Zero(rows, num_estimates);
  samples = 0;
}

void checkPayloadEvents(const std::vector<PayloadEvent>& events, double duration) {
  for (std::size_t i = 0; i < events.size(); ++i) {
    const PayloadEvent& e = events[i];
    std::ostringstream where;
    where << "payload_events[" << i << "]";
    const auto fail = [&](const std::string& what) {
      throw std::invalid_argument(where.str() + "." + what);
    };
    if (!(std::isfinite(e.mass) && e.mass >= 0.0)) {
      fail("mass must be finite and >= 0, got " + std::to_string(e.mass));
    }
    if (!(std::isfinite(e.inertia) && e.inertia >= 0.0)) {
      fail("inertia must be finite and >= 0, got " + std::to_string(e.inertia));
    }
    if (!e.offset.allFinite()) fail("offset must be finite");
    if (!(std::isfinite(e.time) && e.time >= 0.0 && e.time <= duration)) {
      std::ostringstream msg;
      msg << "t = " << e.time << " s is outside the run [0, " << duration << "] s";
      fail(msg.str());
    }
    if (i > 0 && !(e.time > events[i - 1].time)) {
      std::ostringstream msg;
      msg << "t = " << e.time << " s must be later than payload_events[" << i - 1
          << "].t = " << events[i - 1].time << " s (events in time order)";
      fail(msg.str());
    }
  }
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

int checkedSizes(const Plant& plant, const Controller& controller, const ReferenceSamples& reference,
                 const SimulationSettings& settings) {
  const int nv = plant.nv();
  if (controller.nv() != nv) throw std::invalid_argument("controller and plant sizes differ");
  if (plant.nq() != nv) {
    throw std::invalid_argument("the closed loop needs nq == nv (no continuous or free joints)");
  }
  checkReference(reference, nv);
  if (!(settings.control_period > 0.0) || settings.substeps < 1) {
    throw std::invalid_argument("control_period must be > 0 and substeps >= 1");
  }
  checkPayloadEvents(settings.payload_events,
                     static_cast<double>(reference.q.rows() - 1) * settings.control_period);
  return nv;
}

}  // namespace

ClosedLoop::ClosedLoop(Plant& plant, Controller& controller, const ReferenceSamples& reference,
                       const SimulationSettings& settings, SimulationLog& log,
                       const AdaptiveEstimates* truth)
    : plant_(plant),
      controller_(controller),
      reference_(reference),
      settings_(settings),
      log_(log),
      adaptive_(dynamic_cast<const AdaptiveController*>(&controller)),
      has_truth_(truth != nullptr),
      truth_(truth ? *truth : AdaptiveEstimates(checkedSizes(plant, controller, reference, settings))),
      truth_mass_(truth_.m),
      truth_inertia_(truth_.I),
      sensing_(settings.sensing, plant.nv(), settings.control_period),
      actuation_(settings.actuation, plant.nv(), settings.sensing.delay, settings.control_period),
      ideal_sensing_(settings.sensing.ideal()) {
  const int nv = checkedSizes(plant, controller, reference, settings);
  if (truth && !adaptive_) throw std::invalid_argument("a truth for V needs an adaptive controller");
  log_.resize(reference.q.rows(), nv, controller.numEstimates());
  q_d_ = Vector::Zero(nv);
  v_d_ = Vector::Zero(nv);
  a_d_ = Vector::Zero(nv);
  tau_ = Vector::Zero(nv);
  HS_ = Vector::Zero(nv);
  estimates_ = Vector::Zero(controller.numEstimates());
}

void ClosedLoop::run() {
  // --- the loop: no allocation in this function (but for a divergence's message) ---
  const Eigen::Index samples = reference_.q.rows();
  const double dt = settings_.control_period;
  const std::vector<PayloadEvent>& events = settings_.payload_events;
  std::size_t next_event = 0;
  sensing_.reset();
  actuation_.reset();
  truth_.m = truth_mass_;
  truth_.I = truth_inertia_;
  log_.samples = 0;
  for (Eigen::Index k = 0; k < samples; ++k) {
    const double t = static_cast<double>(k) * dt;
    // Events at the first control instant at or after their time; the state is kept.
    // The comparison allows for the round-off of k dt (an event "at 1.0 s" hits k = 1000).
    while (next_event < events.size() && events[next_event].time <= t + 1e-9 * dt) {
      const PayloadEvent& e = events[next_event++];
      plant_.setPayload(e.mass, e.inertia, e.offset);
      truth_.m = e.mass;
      truth_.I = e.inertia;
    }
    q_d_ = reference_.q.row(k).transpose();
    v_d_ = reference_.v.row(k).transpose();
    a_d_ = reference_.a.row(k).transpose();
    controller_.writeEstimates(estimates_);
    // The estimation-error part of V at t_k, before the step updates the estimates.
    const double V_parameters = has_truth_ ? adaptive_->parameterLyapunov(truth_) : 0.0;
    if (ideal_sensing_) {
      controller_.step(t, plant_.q(), plant_.v(), q_d_, v_d_, a_d_, tau_);
      log_.q_measured.row(k) = plant_.q().transpose();
      log_.v_measured.row(k) = plant_.v().transpose();
    } else {
      sensing_.measure(plant_.q(), plant_.v());
      controller_.step(t, sensing_.q(), sensing_.v(), q_d_, v_d_, a_d_, tau_);
      log_.q_measured.row(k) = sensing_.q().transpose();
      log_.v_measured.row(k) = sensing_.v().transpose();
    }
    actuation_.apply(tau_);
    const Vector& applied = actuation_.applied();

    log_.t[k] = t;
    log_.q.row(k) = plant_.q().transpose();
    log_.v.row(k) = plant_.v().transpose();
    log_.q_d.row(k) = q_d_.transpose();
    log_.tau.row(k) = tau_.transpose();
    log_.tau_applied.row(k) = applied.transpose();
    log_.saturated.row(k) = actuation_.saturated().transpose();
    log_.rate_limited.row(k) = actuation_.rateLimited().transpose();
    log_.tau_F.row(k) = plant_.frictionTorque().transpose();
    log_.S.row(k) = controller_.S().transpose();
    log_.estimates.row(k) = estimates_.transpose();
    if (has_truth_) {
      const Vector& S = controller_.S();
      HS_.noalias() = plant_.massMatrix() * S;
      log_.V[k] = 0.5 * S.dot(HS_) + V_parameters;  // (19)
    }
    log_.samples = k + 1;
    if (k + 1 == samples) break;  // the last sample is logged, not integrated past
    for (int s = 0; s < settings_.substeps; ++s) {
      plant_.substep(applied);
      const int joint = divergedJoint(plant_, settings_.runaway_speed);
      if (joint >= 0) reportDivergence(plant_, joint, t + (s + 1) * dt / settings_.substeps);
    }
  }
}

void runClosedLoop(Plant& plant, Controller& controller, const ReferenceSamples& reference,
                   const SimulationSettings& settings, SimulationLog& log,
                   const AdaptiveEstimates* truth) {
  ClosedLoop(plant, controller, reference, settings, log, truth).run();
}

}  // namespace apfc
