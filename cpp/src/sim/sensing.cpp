#include "apfc/sim/sensing.hpp"

#include "apfc/checks.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace apfc {

namespace {

constexpr double kPi = 3.14159265358979323846;

void checkSize(const Vector& x, int nv, const char* name) {
  if (x.size() != 0 && x.size() != nv) {
    std::ostringstream msg;
    msg << name << " needs one value or one per joint (" << nv << "), got " << x.size();
    throw InvalidArgument(msg.str());
  }
}

[[noreturn]] void badEntry(const char* name, Eigen::Index joint, double value, const char* rule) {
  std::ostringstream msg;
  msg << name << "[" << joint << "] must be " << rule << ", got " << value;
  throw InvalidArgument(msg.str());
}

void checkNonNegative(const Vector& x, int nv, const char* name) {
  checkSize(x, nv, name);
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    if (!(std::isfinite(x[i]) && x[i] >= 0.0)) badEntry(name, i, x[i], "finite and >= 0");
  }
}

void checkPositive(const Vector& x, int nv, const char* name) {
  checkSize(x, nv, name);
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    if (!(x[i] > 0.0)) badEntry(name, i, x[i], "> 0 (inf: no limit)");
  }
}

double entry(const Vector& x, Eigen::Index i) { return x.size() == 0 ? 0.0 : x[i]; }

// The settings, checked against nv before any member is sized from nv (nv = -1 reached
// Eigen's allocator).
const SensingSettings& checked(const SensingSettings& settings, int nv, double control_period) {
  settings.check(nv, control_period);
  return settings;
}
const ActuationSettings& checked(const ActuationSettings& settings, int nv, int delay,
                                 double control_period) {
  settings.check(nv);
  SensingSettings timing;
  timing.delay = delay;
  timing.check(nv, control_period);  // the delay and the period, as the sensing checks them
  return settings;
}

}  // namespace

// --- settings --------------------------------------------------------------------------

void SensingSettings::check(int nv, double control_period) const {
  check::jointCount(nv, "nv");
  check::step(control_period, "the control period");
  checkNonNegative(encoder_resolution, nv, "sensing.encoder_resolution");
  checkNonNegative(position_noise, nv, "sensing.position_noise");
  checkNonNegative(velocity_filter, nv, "sensing.velocity_filter");
  const double nyquist = 0.5 / control_period;
  for (Eigen::Index i = 0; i < velocity_filter.size(); ++i) {
    if (velocity_filter[i] >= nyquist) {
      std::ostringstream msg;
      msg << "sensing.velocity_filter[" << i << "] = " << velocity_filter[i]
          << " Hz must be below the Nyquist frequency " << nyquist << " Hz of the control period";
      throw InvalidArgument(msg.str());
    }
  }
  if (velocity_lag_order != 1 && velocity_lag_order != 2) {
    throw InvalidArgument("sensing.velocity_lag_order must be 1 or 2, got " +
                          std::to_string(velocity_lag_order));
  }
  if (delay < 0 || delay > kMaxDelay) {
    throw InvalidArgument("sensing.delay must be a whole number of control periods, 0 to " +
                          std::to_string(kMaxDelay) + ", got " + std::to_string(delay));
  }
}

bool SensingSettings::ideal() const {
  const auto off = [](const Vector& x) { return x.size() == 0 || (x.array() == 0.0).all(); };
  return off(encoder_resolution) && off(position_noise) && off(velocity_filter) &&
         velocity == VelocityEstimate::kExact && delay == 0;
}

void ActuationSettings::check(int nv) const {
  check::jointCount(nv, "nv");
  checkPositive(torque_limit, nv, "actuation.torque_limit");
  checkPositive(torque_rate_limit, nv, "actuation.torque_rate_limit");
}

// --- noise -----------------------------------------------------------------------------

double GaussianNoise::uniform() {
  // The top 53 bits, as a double in (0, 1]: never 0, so the logarithm below is finite.
  return (static_cast<double>(engine_() >> 11) + 1.0) * 0x1.0p-53;
}

double GaussianNoise::next() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  const double radius = std::sqrt(-2.0 * std::log(uniform()));
  const double angle = 2.0 * kPi * uniform();
  spare_ = radius * std::sin(angle);
  has_spare_ = true;
  return radius * std::cos(angle);
}

// --- sensing ---------------------------------------------------------------------------

Sensing::Sensing(const SensingSettings& settings, int nv, double control_period)
    : settings_(checked(settings, nv, control_period)),
      dt_(control_period),
      noise_(settings.seed),
      q_(Vector::Zero(nv)),
      v_(Vector::Zero(nv)),
      q_previous_(Vector::Zero(nv)),
      raw_previous_(Vector::Zero(nv)),
      pole_(Vector::Zero(nv)),
      gain_(Vector::Zero(nv)),
      filtered_(Vector::Zero(nv)),
      lag_(Vector::Zero(nv)),
      lag2_(Vector::Zero(nv)),
      previous_acceleration_(Vector::Zero(nv)) {
  // The first-order low-pass wc/(s + wc), discretised by the bilinear (Tustin) transform
  // prewarped at the cutoff, so that the sampled filter's gain at the cutoff is exactly
  // 1/sqrt(2) (docs/method.md §9): K = tan(wc dt/2), y_k = a y_{k-1} + b (x_k + x_{k-1}).
  for (int i = 0; i < nv; ++i) {
    const double cutoff = entry(settings_.velocity_filter, i);
    if (cutoff > 0.0) {
      const double K = std::tan(kPi * cutoff * dt_);
      pole_[i] = (1.0 - K) / (1.0 + K);
      gain_[i] = K / (1.0 + K);
    }
    // The DC group delay of the estimate: the backward difference's half period, and the
    // filter's b (1 + z^-1) / (1 - a z^-1): 1/2 + a/(1 - a) periods (docs/method.md §9.2).
    const double difference = settings_.velocity == VelocityEstimate::kDifference ? 0.5 : 0.0;
    const double filter = cutoff > 0.0 ? 0.5 + pole_[i] / (1.0 - pole_[i]) : 0.0;
    lag_[i] = (difference + filter) * dt_;
    // The second-order terms, in periods^2, with x = s dt: the filter is 1 - f1 x + f1^2 x^2,
    // the difference (1 - e^-x)/x = 1 - x/2 + x^2/6; their product's x^2 coefficient is
    // f1^2 + f1/2 + 1/6 (docs/method.md §9.2).
    const double second =
        filter * filter + difference * filter + (difference > 0.0 ? 1.0 / 6.0 : 0.0);
    lag2_[i] = second * dt_ * dt_;
  }
}

void Sensing::reset() {
  noise_ = GaussianNoise(settings_.seed);
  first_ = true;
  previous_acceleration_.setZero();
}

void Sensing::measure(const VectorCRef& q, const VectorCRef& v) {
  const Eigen::Index n = q_.size();
  const bool noisy = settings_.position_noise.size() != 0;
  const bool quantized = settings_.encoder_resolution.size() != 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    double x = q[i];
    if (noisy && settings_.position_noise[i] > 0.0)
      x += settings_.position_noise[i] * noise_.next();
    // The encoder reads the (jittering) shaft and reports whole counts.
    if (quantized && settings_.encoder_resolution[i] > 0.0) {
      const double count = settings_.encoder_resolution[i];
      x = count * std::round(x / count);
    }
    q_[i] = x;
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    double raw = v[i];
    if (settings_.velocity == VelocityEstimate::kDifference) {
      raw = first_ ? 0.0 : (q_[i] - q_previous_[i]) / dt_;
    }
    double out = raw;
    if (gain_[i] != 0.0) {
      // Primed at its input on the first sample: its steady state for a constant input.
      const double previous_out = first_ ? raw : filtered_[i];
      const double previous_in = first_ ? raw : raw_previous_[i];
      out = pole_[i] * previous_out + gain_[i] * (raw + previous_in);
    }
    raw_previous_[i] = raw;
    filtered_[i] = out;
    v_[i] = out;
  }
  q_previous_ = q_;
  first_ = false;
}

void Sensing::measure(const VectorCRef& q, const VectorCRef& v, const VectorCRef& a_ref) {
  const bool first = first_;
  measure(q, v);
  // A ramp through the estimate comes out lag() late: v^ + lag a is the velocity now, for
  // a constant acceleration exactly (docs/method.md §9.2).
  if (!settings_.velocity_lag_compensation) return;
  v_ += lag_.cwiseProduct(a_ref);
  if (settings_.velocity_lag_order == 2) {
    // ... and v^ + lag a - lag2 j for a constant jerk: j from a_ref's backward difference
    // (0 at the first sample, at rest).
    for (Eigen::Index i = 0; i < v_.size(); ++i) {
      const double jerk = first ? 0.0 : (a_ref[i] - previous_acceleration_[i]) / dt_;
      v_[i] -= lag2_[i] * jerk;
    }
    previous_acceleration_ = a_ref;
  }
}

// --- actuation -------------------------------------------------------------------------

Actuation::Actuation(const ActuationSettings& settings, int nv, int delay, double control_period)
    : settings_(checked(settings, nv, delay, control_period)),
      delay_(delay),
      dt_(control_period),
      pipeline_(Matrix::Zero(nv, std::max(delay, 0) + 1)),
      applied_(Vector::Zero(nv)),
      previous_(Vector::Zero(nv)),
      saturated_(Vector::Zero(nv)),
      rate_limited_(Vector::Zero(nv)) {}

void Actuation::reset() {
  first_ = true;
  head_ = 0;
}

void Actuation::apply(const VectorCRef& tau) {
  const Eigen::Index slots = pipeline_.cols();
  if (first_) {
    // The pipeline starts full of the first command, as if the loop had been holding the
    // arm at rest there before t = 0.
    pipeline_.colwise() = tau;
  } else {
    pipeline_.col((head_ + delay_) % slots) = tau;
  }
  applied_ = pipeline_.col(head_);
  head_ = (head_ + 1) % slots;
  if (settings_.unlimited()) {
    first_ = false;
    return;
  }
  const bool rate = settings_.torque_rate_limit.size() != 0;
  const bool magnitude = settings_.torque_limit.size() != 0;
  for (Eigen::Index i = 0; i < applied_.size(); ++i) {
    const double wanted = applied_[i];
    double x = wanted;
    rate_limited_[i] = 0.0;
    saturated_[i] = 0.0;
    if (rate && !first_) {
      // previous_ is within the magnitude limit, so both limits hold after the second clamp.
      const double step = settings_.torque_rate_limit[i] * dt_;
      const double previous = previous_[i];
      x = std::clamp(x, previous - step, previous + step);
      rate_limited_[i] = x != wanted ? 1.0 : 0.0;
    }
    if (magnitude) {
      const double limit = settings_.torque_limit[i];
      const double bounded = std::clamp(x, -limit, limit);
      saturated_[i] = bounded != x ? 1.0 : 0.0;
      x = bounded;
    }
    applied_[i] = x;
  }
  previous_ = applied_;
  first_ = false;
}

}  // namespace apfc
