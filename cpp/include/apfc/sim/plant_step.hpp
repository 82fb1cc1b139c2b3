// The plant step both plants share (docs/method.md §2.1), and the choice between it and
// the semi-implicit Euler step each plant keeps for itself (docs/method.md §2):
//   "semi_implicit_euler": first order; the rigid body explicit, the LuGre friction
//                          implicit through its affine end-of-step torque (the step of
//                          every run before the Rosenbrock step, reproduced bit for bit);
//   "rosenbrock2":         second order, L-stable: the two-stage Rosenbrock-W method ROS2
//                          (Verwer et al. 1999) on (q, v, z), with the W matrix from the
//                          LuGre friction's partial derivatives.
// A plant provides its rigid-body terms through RigidBodyTerms; the step never allocates.
#pragma once

#include <string>

#include "apfc/friction/joint_friction.hpp"
#include "apfc/types.hpp"

namespace apfc {

enum class PlantMethod { kSemiImplicitEuler, kRosenbrock2 };

// "semi_implicit_euler" or "rosenbrock2"; std::invalid_argument (one line, naming the
// known methods) for any other name.
PlantMethod plantMethodFromName(const std::string& name);
const char* plantMethodName(PlantMethod method);
// The method's order of accuracy (1 or 2).
int plantMethodOrder(PlantMethod method);
// std::invalid_argument (one line) unless tolerance is finite and >= 0, and 0 for
// semi_implicit_euler (a fixed step with no error estimate cannot meet one).
void checkTolerance(PlantMethod method, double tolerance);

// What a plant knows of its arm: M(q) and b(q, v) = C(q, v) v + D(q), and the
// configuration update q (+) dq.
class RigidBodyTerms {
 public:
  virtual ~RigidBodyTerms() = default;
  // M: the full symmetric mass matrix (armature included); bias: b(q, v). No allocation.
  virtual void evaluate(const Vector& q, const Vector& v, Matrix& M, Vector& bias) = 0;
  virtual void integrate(const Vector& q, const Vector& dq, Vector& q_out) = 0;
};

// A, symmetric positive definite given by its upper triangle, overwritten by U with
// A = U^T U (the lower triangle is not read); then U^T U x = b solved in place. Plain
// loops for the small n of an arm. A matrix that is not positive definite gives NaN.
void choleskyFactorUpper(Matrix& A);
void choleskySolveFactored(const Matrix& U, Vector& b);

// One ROS2 step of (q, v, z) under a torque held constant over it (docs/method.md §2.1).
class Rosenbrock2Step {
 public:
  Rosenbrock2Step(int nq, int nv);
  // Advances q, v and the friction's z (JointFriction::reset at the new state, which sets
  // its torque there) by h under tau.
  void step(RigidBodyTerms& body, JointFriction& friction, const VectorCRef& tau, double h,
            Vector& q, Vector& v);
  // The same over h with a tolerance (> 0): h is split into 2^k equal steps, k the
  // smallest (up to kMaxHalvings) whose every step has an error estimate within the
  // tolerance (docs/method.md §2.1, (2.1e)); the search starts one halving below the last
  // substep's. Returns the number of steps taken.
  int advance(RigidBodyTerms& body, JointFriction& friction, const VectorCRef& tau, double h,
              double tolerance, Vector& q, Vector& v);
  // The scaled error estimate of the last step, (2.1e): <= 1 meets a tolerance of 1.
  double lastError() const { return last_error_; }
  static constexpr int kMaxHalvings = 6;

  // What advance() did with a tolerance since the last resetTally(), so that a run can say
  // how accurate it is (docs/method.md §2.1): the substeps, the Rosenbrock steps they took,
  // the substeps kept above the tolerance at the finest split (2^kMaxHalvings steps), and
  // the largest scaled estimate (2.1e) of a kept substep (<= 1 meets the tolerance).
  struct Tally {
    long long substeps = 0;
    long long steps = 0;
    long long missed = 0;
    double worst_error = 0.0;
  };
  const Tally& tally() const { return tally_; }
  void resetTally() { tally_ = Tally{}; }

 private:
  double scaledError(const JointFriction& friction, const Vector& q, const Vector& v) const;

  double last_error_ = 0.0;
  double tolerance_ = 0.0;
  int last_halvings_ = 0;
  Tally tally_;
  Vector saved_q_, saved_v_, saved_z_;
  Vector z_, z_stage_, q_stage_, v_stage_, dq_;
  Vector bias_, force_, tau_F_, dz_, a_, dtau_dz_, dtau_dv_, ddz_dv_, denominator_;
  Vector k1q_, k1v_, k1z_, k2q_, k2v_, k2z_, rhs_;
  Matrix M_, W_, M_stage_;
};

}  // namespace apfc
