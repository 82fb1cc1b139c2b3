// What the controller sees and what the arm receives (docs/method.md §9).
//
// Sensing: the measured position is the true one plus white Gaussian noise, rounded to
// whole encoder counts; the measured velocity is the plant's exact velocity or the
// backward difference of the measured position over the control period, optionally
// through a first-order low-pass. Actuation: the commanded torque, delayed by a whole
// number of control periods, limited in rate and then in magnitude, is what the plant gets.
// Both stages allocate nothing after construction, and with their default settings they
// pass the signals through unchanged (bit for bit).
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "apfc/types.hpp"

namespace apfc {

enum class VelocityEstimate { kExact, kDifference };

// The longest measurement-to-torque delay, in control periods (100 s at 1 kHz): the
// actuation pipeline holds nv x (delay + 1) torques.
inline constexpr int kMaxDelay = 100000;

// Each per-joint vector is empty (off for every joint) or has one entry per joint; an entry
// of 0 (resolution, noise, cutoff) switches that joint's stage off.
struct SensingSettings {
  Vector encoder_resolution;  // rad or m per count
  Vector position_noise;      // standard deviation of the noise on q (rad or m)
  std::uint64_t seed = 0;
  VelocityEstimate velocity = VelocityEstimate::kExact;
  Vector velocity_filter;  // first-order low-pass cutoff (Hz)
  int delay = 0;           // control periods between measurement and applied torque
  // The estimate's own lag added back with the reference's acceleration, v^ + delta a_d
  // (docs/method.md §9.2): delta is the DC group delay of the velocity estimate, half a
  // period for the backward difference plus (1/2 + a/(1 - a)) periods for the filter.
  bool velocity_lag_compensation = false;
  // 2: also the estimate's second-order error, v^ = v - c1 dt a + c2 dt^2 j + O(dt^3): the
  // compensation subtracts lag2() times the reference's jerk, the backward difference of
  // a_ref (docs/method.md §9.2). 1: the first-order term alone.
  int velocity_lag_order = 1;

  // Throws apfc::InvalidArgument naming the field (sensing.<name>[joint]) for nv outside
  // 1..kMaxJoints, a control period outside (0, kMaxStep], a wrong size, a negative or
  // non-finite entry, a cutoff at or above the Nyquist frequency 1/(2 control_period), or
  // a delay outside 0..kMaxDelay.
  void check(int nv, double control_period) const;
  // No quantization, no noise, exact velocity, no filter and no delay.
  bool ideal() const;
};

// Each vector is empty (no limit) or has one entry per joint; an entry may be +inf (no
// limit on that joint).
struct ActuationSettings {
  Vector torque_limit;       // |tau| <= limit (N m or N)
  Vector torque_rate_limit;  // |dtau/dt| <= limit (N m/s or N/s), over a control period

  // Throws apfc::InvalidArgument naming the field (actuation.<name>[joint]) for nv outside
  // 1..kMaxJoints, a wrong size or an entry that is not > 0 (NaN included).
  void check(int nv) const;
  bool unlimited() const { return torque_limit.size() == 0 && torque_rate_limit.size() == 0; }
};

// A standard normal generator that is the same on every platform: std::mt19937_64 (whose
// output the standard fixes) and the Box-Muller transform (std::normal_distribution's
// algorithm is the library's choice).
class GaussianNoise {
 public:
  explicit GaussianNoise(std::uint64_t seed) : engine_(seed) {}
  double next();

 private:
  double uniform();  // in (0, 1]
  std::mt19937_64 engine_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

class Sensing {
 public:
  // Throws apfc::InvalidArgument as SensingSettings::check.
  Sensing(const SensingSettings& settings, int nv, double control_period);

  // Restarts the noise sequence and the velocity estimate. The first measurement after a
  // reset has a zero difference velocity, and primes the filter at its input (the arm
  // starts at rest).
  void reset();
  // Measures the true state; afterwards q() and v() hold what the controller sees. With
  // velocity_lag_compensation, v() adds lag() times `a_ref`, the reference's acceleration
  // at this instant (ignored otherwise; the two-argument form passes none).
  void measure(const VectorCRef& q, const VectorCRef& v);
  void measure(const VectorCRef& q, const VectorCRef& v, const VectorCRef& a_ref);
  // Per joint, the velocity estimate's DC group delay [s] (0 for the exact velocity
  // without a filter): what the compensation multiplies a_ref by.
  const Vector& lag() const { return lag_; }
  const Vector& lag2() const { return lag2_; }  // c2 dt^2 per joint [s^2]
  const Vector& q() const { return q_; }
  const Vector& v() const { return v_; }
  const SensingSettings& settings() const { return settings_; }

  // The filter's coefficients: y_k = a y_{k-1} + b (x_k + x_{k-1}) (docs/method.md §9).
  double filterPole(int joint) const { return pole_[joint]; }
  double filterGain(int joint) const { return gain_[joint]; }

 private:
  SensingSettings settings_;
  double dt_;
  GaussianNoise noise_;
  bool first_ = true;
  Vector q_, v_, q_previous_, raw_previous_, pole_, gain_;
  Vector filtered_, lag_;                // the filter's output (its state), the estimate's lag
  Vector lag2_, previous_acceleration_;  // velocity_lag_order = 2: c2 dt^2 and a_ref's last
};

class Actuation {
 public:
  // `delay` is SensingSettings::delay. Throws apfc::InvalidArgument as
  // ActuationSettings::check, or for a negative delay.
  Actuation(const ActuationSettings& settings, int nv, int delay, double control_period);

  void reset();
  // The torque the plant gets over this control period for the command `tau`, and whether
  // each joint's magnitude or rate limit changed it.
  void apply(const VectorCRef& tau);
  const Vector& applied() const { return applied_; }
  const Vector& saturated() const { return saturated_; }       // 1: the magnitude limit bound
  const Vector& rateLimited() const { return rate_limited_; }  // 1: the rate limit bound

 private:
  ActuationSettings settings_;
  int delay_;
  double dt_;
  bool first_ = true;
  Eigen::Index head_ = 0;  // the slot of the oldest command in the ring
  Matrix pipeline_;        // nv x (delay + 1) commands, a ring
  Vector applied_, previous_, saturated_, rate_limited_;
};

}  // namespace apfc
