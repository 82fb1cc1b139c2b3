#include "apfc/sim/plant_step.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace apfc {

PlantMethod plantMethodFromName(const std::string& name) {
  if (name == "semi_implicit_euler") return PlantMethod::kSemiImplicitEuler;
  if (name == "rosenbrock2") return PlantMethod::kRosenbrock2;
  throw std::invalid_argument("unknown plant method '" + name +
                              "'; known: semi_implicit_euler, rosenbrock2");
}

const char* plantMethodName(PlantMethod method) {
  return method == PlantMethod::kRosenbrock2 ? "rosenbrock2" : "semi_implicit_euler";
}

int plantMethodOrder(PlantMethod method) { return method == PlantMethod::kRosenbrock2 ? 2 : 1; }

void checkTolerance(PlantMethod method, double tolerance) {
  if (!std::isfinite(tolerance) || tolerance < 0.0) {
    throw std::invalid_argument("plant tolerance must be finite and >= 0 (0 turns it off), got " +
                                std::to_string(tolerance));
  }
  if (tolerance > 0.0 && method == PlantMethod::kSemiImplicitEuler) {
    throw std::invalid_argument(
        "a plant tolerance needs the rosenbrock2 step: semi_implicit_euler takes a fixed step "
        "with no error estimate");
  }
}

namespace {

// The factor and the solve for n joints; N > 0 fixes n at compile time (the loops unrolled:
// the same operations in the same order, so the same numbers as N = 0's run-time n).
template <int N>
void factorUpper(double* a, Eigen::Index n_runtime) {
  const Eigen::Index n = N > 0 ? N : n_runtime;  // column-major: A(i, j) = a[i + j n]
  for (Eigen::Index j = 0; j < n; ++j) {
    double* cj = a + j * n;
    double d = cj[j];
    for (Eigen::Index k = 0; k < j; ++k) d -= cj[k] * cj[k];
    const double ujj = std::sqrt(d);
    cj[j] = ujj;
    for (Eigen::Index i = j + 1; i < n; ++i) {
      double* ci = a + i * n;
      double s = ci[j];
      for (Eigen::Index k = 0; k < j; ++k) s -= cj[k] * ci[k];
      ci[j] = s / ujj;
    }
  }
}

template <int N>
void solveFactored(const double* a, double* x, Eigen::Index n_runtime) {
  const Eigen::Index n = N > 0 ? N : n_runtime;
  for (Eigen::Index j = 0; j < n; ++j) {  // U^T y = b
    const double* cj = a + j * n;
    double s = x[j];
    for (Eigen::Index k = 0; k < j; ++k) s -= cj[k] * x[k];
    x[j] = s / cj[j];
  }
  for (Eigen::Index j = n - 1; j >= 0; --j) {  // U x = y, by columns
    const double* cj = a + j * n;
    x[j] /= cj[j];
    for (Eigen::Index k = 0; k < j; ++k) x[k] -= cj[k] * x[j];
  }
}

}  // namespace

void choleskyFactorUpper(Matrix& A) {
  const Eigen::Index n = A.rows();
  switch (n) {  // the arms' sizes unrolled (the SCARA 4, the UR5 6, the Panda 7)
    case 4:
      return factorUpper<4>(A.data(), n);
    case 6:
      return factorUpper<6>(A.data(), n);
    case 7:
      return factorUpper<7>(A.data(), n);
    default:
      return factorUpper<0>(A.data(), n);
  }
}

void choleskySolveFactored(const Matrix& U, Vector& b) {
  const Eigen::Index n = U.rows();
  switch (n) {
    case 4:
      return solveFactored<4>(U.data(), b.data(), n);
    case 6:
      return solveFactored<6>(U.data(), b.data(), n);
    case 7:
      return solveFactored<7>(U.data(), b.data(), n);
    default:
      return solveFactored<0>(U.data(), b.data(), n);
  }
}

namespace {
// ROS2's gamma = 1 + 1/sqrt(2): the method is L-stable (docs/method.md §2.1).
const double kGamma = 1.0 + 1.0 / std::sqrt(2.0);
}  // namespace

Rosenbrock2Step::Rosenbrock2Step(int nq, int nv)
    : saved_q_(Vector::Zero(nq)),
      saved_v_(Vector::Zero(nv)),
      saved_z_(Vector::Zero(nv)),
      z_(Vector::Zero(nv)),
      z_stage_(Vector::Zero(nv)),
      q_stage_(Vector::Zero(nq)),
      v_stage_(Vector::Zero(nv)),
      dq_(Vector::Zero(nv)),
      bias_(Vector::Zero(nv)),
      force_(Vector::Zero(nv)),
      tau_F_(Vector::Zero(nv)),
      dz_(Vector::Zero(nv)),
      a_(Vector::Zero(nv)),
      dtau_dz_(Vector::Zero(nv)),
      dtau_dv_(Vector::Zero(nv)),
      ddz_dv_(Vector::Zero(nv)),
      denominator_(Vector::Zero(nv)),
      k1q_(Vector::Zero(nv)),
      k1v_(Vector::Zero(nv)),
      k1z_(Vector::Zero(nv)),
      k2q_(Vector::Zero(nv)),
      k2v_(Vector::Zero(nv)),
      k2z_(Vector::Zero(nv)),
      rhs_(Vector::Zero(nv)),
      M_(Matrix::Zero(nv, nv)),
      W_(Matrix::Zero(nv, nv)),
      M_stage_(Matrix::Zero(nv, nv)) {}

void Rosenbrock2Step::step(RigidBodyTerms& body, JointFriction& friction, const VectorCRef& tau,
                           double h, Vector& q, Vector& v) {
  // docs/method.md §2.1, (2.1a)-(2.1d). x = gamma h.
  const double x = kGamma * h;
  z_ = friction.z();

  // Stage 1 at y_n (the friction's partials there are those the last step's reset, at this
  // same state, computed: JointFriction::evaluate reads them).: f and the W matrix, (2.1b). The
  // element-wise parts are plain loops over the joints (the same operations, in the same order, as
  // the vector expressions they replace: bit for bit; fewer passes over the small vectors).
  body.evaluate(q, v, M_, bias_);
  friction.evaluate(z_, v, tau_F_, dz_, a_, dtau_dz_, dtau_dv_, ddz_dv_);
  const Eigen::Index n = v.size();
  W_ = M_;
  for (Eigen::Index i = 0; i < n; ++i) {
    denominator_[i] = x * a_[i] + 1.0;
    W_(i, i) += x * (dtau_dv_[i] + x * dtau_dz_[i] * ddz_dv_[i] / denominator_[i]);
    k1v_[i] = tau[i] - bias_[i] - tau_F_[i] - x * dtau_dz_[i] * dz_[i] / denominator_[i];
  }
  choleskyFactorUpper(W_);
  choleskySolveFactored(W_, k1v_);
  for (Eigen::Index i = 0; i < n; ++i) {
    k1z_[i] = (dz_[i] + x * ddz_dv_[i] * k1v_[i]) / denominator_[i];
    k1q_[i] = v[i] + x * k1v_[i];
    // Stage 2 at y_n + h k1, (2.1c).
    dq_[i] = h * k1q_[i];
    v_stage_[i] = v[i] + h * k1v_[i];
    z_stage_[i] = z_[i] + h * k1z_[i];
  }
  body.integrate(q, dq_, q_stage_);
  body.evaluate(q_stage_, v_stage_, M_stage_, bias_);
  friction.evaluateTorque(z_stage_, v_stage_, tau_F_, dz_);  // its partials are not used
  for (Eigen::Index i = 0; i < n; ++i) force_[i] = tau[i] - bias_[i] - tau_F_[i];
  choleskyFactorUpper(M_stage_);
  choleskySolveFactored(M_stage_, force_);  // the acceleration at the stage
  for (Eigen::Index i = 0; i < n; ++i) {
    k2q_[i] = v_stage_[i] - 2.0 * k1q_[i];  // r_q
    k2z_[i] = dz_[i] - 2.0 * k1z_[i];       // r_z
    force_[i] -= 2.0 * k1v_[i];             // r_v
  }
  rhs_.noalias() = M_ * force_;
  for (Eigen::Index i = 0; i < n; ++i) {
    rhs_[i] -= x * dtau_dz_[i] * k2z_[i] / denominator_[i];
  }
  choleskySolveFactored(W_, rhs_);
  for (Eigen::Index i = 0; i < n; ++i) {
    k2v_[i] = rhs_[i];
    k2z_[i] = (k2z_[i] + x * ddz_dv_[i] * k2v_[i]) / denominator_[i];
    k2q_[i] += x * k2v_[i];
    // y_n+1 = y_n + h (3/2 k1 + 1/2 k2), (2.1d); z projected into its bound.
    dq_[i] = h * (1.5 * k1q_[i] + 0.5 * k2q_[i]);
    v[i] += h * (1.5 * k1v_[i] + 0.5 * k2v_[i]);
    z_[i] += h * (1.5 * k1z_[i] + 0.5 * k2z_[i]);
  }
  body.integrate(q, dq_, q_stage_);
  q.swap(q_stage_);
  friction.clampToBound(z_);
  friction.reset(z_, v);

  // (2.1e): the embedded first-order solution y_n + h k1 differs from y_n+1 by
  // h (k1 + k2)/2; per component over tol (1 + |y|) for q and v, tol (z bound + |z|) for z.
  if (tolerance_ > 0.0) {
    double worst = 0.0;
    for (Eigen::Index i = 0; i < v.size(); ++i) {
      const double scale = 0.5 * h;
      const double q_i = q.size() == v.size() ? std::abs(q[i]) : 0.0;  // Euclidean q
      worst = std::max(worst, scale * std::abs(k1q_[i] + k2q_[i]) / (1.0 + q_i));
      worst = std::max(worst, scale * std::abs(k1v_[i] + k2v_[i]) / (1.0 + std::abs(v[i])));
      worst = std::max(
          worst, scale * std::abs(k1z_[i] + k2z_[i]) / (friction.zBound(i) + std::abs(z_[i])));
    }
    last_error_ = worst / tolerance_;
  }
}

int Rosenbrock2Step::advance(RigidBodyTerms& body, JointFriction& friction, const VectorCRef& tau,
                             double h, double tolerance, Vector& q, Vector& v) {
  tolerance_ = tolerance;
  if (!(tolerance > 0.0)) {
    step(body, friction, tau, h, q, v);
    return 1;
  }
  saved_q_ = q;
  saved_v_ = v;
  saved_z_ = friction.z();
  for (int halvings = std::max(last_halvings_ - 1, 0);; ++halvings) {
    const int pieces = 1 << halvings;
    double worst = 0.0;
    for (int p = 0; p < pieces; ++p) {
      step(body, friction, tau, h / pieces, q, v);
      worst = std::max(worst, last_error_);
    }
    // The finest split is kept whatever its estimate (the closed loop's accuracy report,
    // apfc convergence, says what it reached).
    if (worst <= 1.0 || halvings == kMaxHalvings || !std::isfinite(worst)) {
      last_halvings_ = halvings;
      last_error_ = worst;
      ++tally_.substeps;
      tally_.steps += pieces;
      if (!(worst <= 1.0)) ++tally_.missed;
      if (!(worst <= tally_.worst_error)) tally_.worst_error = worst;  // NaN stays
      return pieces;
    }
    q = saved_q_;
    v = saved_v_;
    friction.reset(saved_z_, saved_v_);
  }
}

}  // namespace apfc
