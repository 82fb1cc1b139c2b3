#include "apfc/control/controller.hpp"

#include "apfc/checks.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace apfc {

TrackingError::TrackingError(int nv)
    : e(Vector::Zero(nv)),
      e_dot(Vector::Zero(nv)),
      S(Vector::Zero(nv)),
      vr(Vector::Zero(nv)),
      ar(Vector::Zero(nv)) {}

void TrackingError::compute(const Vector& Lambda, const VectorCRef& q, const VectorCRef& v,
                            const VectorCRef& q_d, const VectorCRef& v_d, const VectorCRef& a_d) {
  // docs/method.md §4, (15).
  e = q - q_d;
  e_dot = v - v_d;
  S = e_dot + Lambda.cwiseProduct(e);
  vr = v_d - Lambda.cwiseProduct(e);
  ar = a_d - Lambda.cwiseProduct(e_dot);
}

bool allFinite(const VectorCRef& q, const VectorCRef& v) { return q.allFinite() && v.allFinite(); }

namespace {
// Finite entries within +-kMaxStepInput (NaN fails the comparison too).
bool inRange(const VectorCRef& x) { return (x.array().abs() <= kMaxStepInput).all(); }
}  // namespace

StepStatus stepInputStatus(const VectorCRef& q, const VectorCRef& v, const VectorCRef& q_d,
                           const VectorCRef& v_d, const VectorCRef& a_d) {
  if (inRange(q) && inRange(v) && inRange(q_d) && inRange(v_d) && inRange(a_d)) {
    return StepStatus::kOk;
  }
  if (!allFinite(q, v)) return StepStatus::kNonFiniteMeasurement;
  if (!q_d.allFinite() || !v_d.allFinite() || !a_d.allFinite()) {
    return StepStatus::kNonFiniteReference;
  }
  return StepStatus::kInputOutOfRange;
}

void checkGain(double x, const char* what, bool strictly_positive) {
  if (!std::isfinite(x) || x < 0.0 || (strictly_positive && x == 0.0)) {
    std::ostringstream msg;
    msg << what << " must be " << (strictly_positive ? "positive" : "non-negative")
        << " and finite, got " << x;
    throw InvalidArgument(msg.str());
  }
}

void checkGain(const Vector& x, Eigen::Index n, const char* what, bool strictly_positive) {
  if (x.size() != n) {
    std::ostringstream msg;
    msg << what << " has " << x.size() << " entries, expected one per joint (" << n << ")";
    throw InvalidArgument(msg.str());
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!std::isfinite(x[i]) || x[i] < 0.0 || (strictly_positive && x[i] == 0.0)) {
      std::ostringstream msg;
      msg << what << "[" << i << "] must be " << (strictly_positive ? "positive" : "non-negative")
          << " and finite, got " << x[i];
      throw InvalidArgument(msg.str());
    }
  }
}

}  // namespace apfc
