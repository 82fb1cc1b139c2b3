#include "apfc/sim/simulation.hpp"

#include "apfc/checks.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace apfc {

void SimulationLog::resize(Eigen::Index rows, int nv, int num_estimates) {
  // Not zeroed (a megabyte a run): the loop writes every column of each row it logs, and
  // only rows below `samples` are read. V is written only with a truth: zeroed.
  t.resize(rows);
  V = Vector::Zero(rows);
  for (RowMatrix* m : {&q, &v, &q_measured, &v_measured, &q_d, &tau, &tau_applied, &saturated,
                       &rate_limited, &tau_F, &z, &S}) {
    m->resize(rows, nv);
  }
  estimates.resize(rows, num_estimates);
  samples = 0;
}

void RunStatistics::resize(Eigen::Index windows, int nv, int num_estimates) {
  window_abs_error = RowMatrix::Zero(windows, nv);
  window_squared_error = RowMatrix::Zero(windows, nv);
  window_samples = Vector::Zero(windows);
  torque_variation = Vector::Zero(nv);
  largest_estimate = Vector::Zero(num_estimates);
  samples = 0;
}

void checkPayloadEvents(const std::vector<PayloadEvent>& events, double duration) {
  for (std::size_t i = 0; i < events.size(); ++i) {
    const PayloadEvent& e = events[i];
    std::ostringstream where;
    where << "payload_events[" << i << "]";
    const auto fail = [&](const std::string& what) {
      throw InvalidArgument(where.str() + "." + what);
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

void checkFrictionDriftRun(const FrictionDrift& drift, double duration) {
  for (std::size_t i = 0; i < drift.events.size(); ++i) {
    if (drift.events[i].time > duration) {
      std::ostringstream msg;
      msg << "friction_events[" << i << "].t = " << drift.events[i].time
          << " s is outside the run [0, " << duration << "] s";
      throw InvalidArgument(msg.str());
    }
  }
  const double hours = duration / 3600.0;
  for (std::size_t k = 0; k < drift.wear.size(); ++k) {
    const FrictionScales& w = drift.wear[k];
    const double rates[] = {w.Fc, w.Fs, w.Fv, w.vs};
    const char* names[] = {"Fc", "Fs", "Fv", "vs"};
    for (int p = 0; p < 4; ++p) {
      if (!(1.0 + rates[p] * hours > 0.0)) {
        std::ostringstream msg;
        msg << "friction_wear[" << k << "]." << names[p] << " = " << rates[p]
            << " per hour takes the parameter to <= 0 within the run (" << duration << " s)";
        throw InvalidArgument(msg.str());
      }
    }
  }
}

namespace {

// The most plant substeps per control period (1e6: a microsecond step at 1 s).
constexpr int kMaxSubsteps = 1000000;

void checkReference(const ReferenceSamples& reference, int nv) {
  const Eigen::Index n = reference.q.rows();
  if (n < 1) throw InvalidArgument("the reference has no samples");
  for (const RowMatrix* m : {&reference.q, &reference.v, &reference.a}) {
    if (m->rows() != n || m->cols() != nv) {
      std::ostringstream msg;
      msg << "the reference arrays must all be " << n << " x " << nv << " (samples x joints)";
      throw InvalidArgument(msg.str());
    }
  }
  if (!reference.q.allFinite() || !reference.v.allFinite() || !reference.a.allFinite()) {
    throw InvalidArgument("the reference contains NaN or infinite values");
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
      << plant.jointNames()[static_cast<std::size_t>(joint)]
      << "' has q = " << plant.q()[std::min<Eigen::Index>(joint, plant.q().size() - 1)]
      << ", q' = " << plant.v()[joint];
  throw SimulationDiverged(msg.str(), time, joint);
}

Eigen::Index runSamples(const ReferenceSamples& reference, const SimulationSettings& settings) {
  return settings.samples > 0 ? settings.samples : reference.q.rows();
}

int checkedSizes(const Plant& plant, const Controller& controller,
                 const ReferenceSamples& reference, const SimulationSettings& settings) {
  const int nv = plant.nv();
  if (controller.nv() != nv) throw InvalidArgument("controller and plant sizes differ");
  if (plant.nq() != nv) {
    throw InvalidArgument("the closed loop needs nq == nv (no continuous or free joints)");
  }
  checkReference(reference, nv);
  check::step(settings.control_period, "control_period");
  if (settings.substeps < 1 || settings.substeps > kMaxSubsteps) {
    check::fail("substeps = " + std::to_string(settings.substeps) + ": must be 1 to " +
                std::to_string(kMaxSubsteps));
  }
  if (!(settings.runaway_speed > 0.0)) {
    check::fail("runaway_speed = " + check::number(settings.runaway_speed) +
                ": must be > 0 (inf: never)");
  }
  if (settings.samples < 0 || settings.log_every < 0 || settings.statistics_window < 0) {
    throw InvalidArgument("samples, log_every and statistics_window must be >= 0");
  }
  // The logs, sized at construction: rows x (11 nv + t, V + estimates), and the statistics'
  // windows x (2 nv + 1) (doubles, so that no product overflows).
  const double samples = static_cast<double>(runSamples(reference, settings));
  const double logged = settings.log_every > 0 ? samples / settings.log_every + 1 : 0;
  const double window =
      settings.statistics_window > 0 ? static_cast<double>(settings.statistics_window) : samples;
  const double columns =
      11.0 * nv + 2.0 + controller.numEstimates() + (plant.friction().drifting() ? 5.0 * nv : 0.0);
  check::memory(8.0 * (logged * columns + (samples / window + 1) * (2.0 * nv + 1)),
                "the run's logs (samples x log columns; raise log_every or statistics_window)");
  if (settings.samples > reference.q.rows() && reference.q.rows() < 2) {
    throw InvalidArgument("a reference repeated to more samples needs at least 2 rows");
  }
  checkPayloadEvents(
      settings.payload_events,
      static_cast<double>(runSamples(reference, settings) - 1) * settings.control_period);
  checkFrictionDriftRun(
      plant.friction().drift(),
      static_cast<double>(runSamples(reference, settings) - 1) * settings.control_period);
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
      has_truth_(truth != nullptr),
      truth_(truth ? *truth
                   : AdaptiveEstimates(checkedSizes(plant, controller, reference, settings))),
      truth_mass_(truth_.m),
      truth_inertia_(truth_.I),
      sensing_(settings.sensing, plant.nv(), settings.control_period),
      actuation_(settings.actuation, plant.nv(), settings.sensing.delay, settings.control_period),
      ideal_sensing_(settings.sensing.ideal()),
      samples_(runSamples(reference, settings)),
      // A window longer than the run is the whole run (and 2^63 - 1 overflowed the count of
      // windows below into a negative size).
      window_(settings.statistics_window > 0 ? std::min(settings.statistics_window, samples_)
                                             : samples_) {
  const int nv = checkedSizes(plant, controller, reference, settings);
  if (truth) check::estimateRows(truth->theta_FS.rows(), truth->theta_FD.rows(), nv, "truth");
  if (truth && !controller.diagnose(truth_, diagnostics_)) {
    throw InvalidArgument("a truth for V needs an adaptive controller (one that reports V)");
  }
  const Eigen::Index logged = settings.log_every > 0 ? (samples_ - 1) / settings.log_every + 1 : 0;
  log_.resize(logged, nv, controller.numEstimates());
  log_.statistics.resize((samples_ + window_ - 1) / window_, nv, controller.numEstimates());
  const JointFriction& friction = plant.friction();
  log_.temperature = RowMatrix::Zero(friction.thermal() ? logged : 0, friction.thermal() ? nv : 0);
  log_.friction_scales =
      RowMatrix::Zero(friction.drifting() ? logged : 0, friction.drifting() ? 4 * nv : 0);
  previous_applied_ = Vector::Zero(nv);
  q_d_ = Vector::Zero(nv);
  v_d_ = Vector::Zero(nv);
  a_d_ = Vector::Zero(nv);
  tau_ = Vector::Zero(nv);
  HS_ = Vector::Zero(nv);
  estimates_ = Vector::Zero(controller.numEstimates());
}

void ClosedLoop::run(const ProgressCallback& progress) {
  if (progress.call != nullptr && progress.every <= 0) {
    throw InvalidArgument("progress.every = " + std::to_string(progress.every) +
                          ": a progress call needs every > 0 control instants");
  }
  // --- the loop: no allocation in this function (but for a divergence's message) ---
  const Eigen::Index samples = samples_;
  const Eigen::Index rows = reference_.q.rows();
  const int log_every = settings_.log_every;
  const double dt = settings_.control_period;
  RunStatistics& stats = log_.statistics;
  const std::vector<PayloadEvent>& events = settings_.payload_events;
  std::size_t next_event = 0;
  sensing_.reset();
  actuation_.reset();
  truth_.m = truth_mass_;
  truth_.I = truth_inertia_;
  log_.samples = 0;
  stats.window_abs_error.setZero();
  stats.window_squared_error.setZero();
  stats.window_samples.setZero();
  stats.torque_variation.setZero();
  stats.largest_estimate.setZero();
  stats.samples = 0;
  // The instant of the next progress call (every `every` instants, and the last); -1: none.
  Eigen::Index next_progress =
      progress.call != nullptr ? std::min(progress.every, samples - 1) : Eigen::Index{-1};
  for (Eigen::Index k = 0; k < samples; ++k) {
    const double t = static_cast<double>(k) * dt;
    // Events at the first control instant at or after their time; the state is kept.
    // The comparison allows for the round-off of k dt (an event "at 1.0 s" hits k = 1000).
    while (next_event < events.size() && events[next_event].time <= t + 1e-9 * dt) {
      const PayloadEvent& e = events[next_event++];
      plant_.setPayload(e.mass, e.inertia, e.offset);
      truth_.m = e.mass;
      truth_.I = e.inertia;
      controller_.payloadChanged();  // the time of the change, not the payload
    }
    const Eigen::Index r = k < rows ? k : k % (rows - 1);  // a repeated reference
    q_d_ = reference_.q.row(r).transpose();
    v_d_ = reference_.v.row(r).transpose();
    a_d_ = reference_.a.row(r).transpose();
    const bool logged = log_every > 0 && k % log_every == 0;
    const Eigen::Index row = logged ? k / log_every : 0;
    controller_.writeEstimates(estimates_);
    // The estimation-error part of V at t_k, before the step updates the estimates.
    const double V_parameters = has_truth_ && logged && controller_.diagnose(truth_, diagnostics_)
                                    ? diagnostics_.V_parameters
                                    : 0.0;
    if (ideal_sensing_) {
      controller_.step(t, plant_.q(), plant_.v(), q_d_, v_d_, a_d_, tau_);
    } else {
      sensing_.measure(plant_.q(), plant_.v(), a_d_);
      controller_.step(t, sensing_.q(), sensing_.v(), q_d_, v_d_, a_d_, tau_);
    }
    actuation_.apply(tau_);
    const Vector& applied = actuation_.applied();
    controller_.observeAppliedTorque(applied);

    if (logged) {
      if (ideal_sensing_) {
        log_.q_measured.row(row) = plant_.q().transpose();
        log_.v_measured.row(row) = plant_.v().transpose();
      } else {
        log_.q_measured.row(row) = sensing_.q().transpose();
        log_.v_measured.row(row) = sensing_.v().transpose();
      }
      log_.t[row] = t;
      log_.q.row(row) = plant_.q().transpose();
      log_.v.row(row) = plant_.v().transpose();
      log_.q_d.row(row) = q_d_.transpose();
      log_.tau.row(row) = tau_.transpose();
      log_.tau_applied.row(row) = applied.transpose();
      log_.saturated.row(row) = actuation_.saturated().transpose();
      log_.rate_limited.row(row) = actuation_.rateLimited().transpose();
      log_.tau_F.row(row) = plant_.frictionTorque().transpose();
      log_.z.row(row) = plant_.z().transpose();
      if (log_.temperature.size() > 0) {
        log_.temperature.row(row) = plant_.friction().temperature().transpose();
      }
      if (log_.friction_scales.size() > 0) {
        log_.friction_scales.row(row) = plant_.friction().scales().transpose();
      }
      log_.S.row(row) = controller_.S().transpose();
      log_.estimates.row(row) = estimates_.transpose();
      if (has_truth_) {
        const Vector& S = controller_.S();
        HS_.noalias() = plant_.massMatrix() * S;
        log_.V[row] = 0.5 * S.dot(HS_) + V_parameters;  // (19)
      }
      log_.samples = row + 1;
    }
    // The streamed statistics (RunStatistics), of every instant.
    const Eigen::Index w = k / window_;
    for (Eigen::Index i = 0; i < q_d_.size(); ++i) {
      const double e = plant_.q()[i] - q_d_[i];
      stats.window_abs_error(w, i) += std::abs(e);
      stats.window_squared_error(w, i) += e * e;
      if (k > 0) stats.torque_variation[i] += std::abs(applied[i] - previous_applied_[i]);
      previous_applied_[i] = applied[i];
    }
    stats.window_samples[w] += 1.0;
    for (Eigen::Index j = 0; j < estimates_.size(); ++j) {
      const double magnitude = std::abs(estimates_[j]);
      double& largest = stats.largest_estimate[j];
      if (!std::isfinite(magnitude)) {
        largest = std::numeric_limits<double>::infinity();
      } else if (magnitude > largest) {
        largest = magnitude;
      }
    }
    stats.samples = k + 1;
    if (k == next_progress) {
      progress.call(progress.context, t);
      next_progress = k + std::min(progress.every, std::max(samples - 1 - k, Eigen::Index{1}));
    }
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
                   const AdaptiveEstimates* truth, const ProgressCallback& progress) {
  ClosedLoop(plant, controller, reference, settings, log, truth).run(progress);
}

}  // namespace apfc
