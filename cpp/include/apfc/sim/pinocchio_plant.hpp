// The Pinocchio plant: the arm with its true payload, and LuGre friction on every joint.
//
// One substep of length h (docs/method.md §2 for the friction):
//   1. M(q) by crba on the model with the payload, and the bias b(q, v) = C(q, v) v + D(q)
//      by an RNEA pass in the world frame that reuses crba's kinematics (pinocchio's rnea
//      for joints whose motion subspace is not constant);
//   2. for each joint, the end-of-step friction torque made affine in the end velocity,
//      tau_F,i = c0_i + c1_i v1_i (LuGre::linearizeStep);
//   3. the velocity solved implicitly in the friction, by a Cholesky factorization:
//      (M + h diag(c1)) v1 = M v + h (tau - b - c0);
//   4. z advanced exactly for the frozen v1 (LuGre::stepZ), q1 = q (+) h v1.
// The LuGre coefficients at v1 of step 4 serve step 2 of the next substep (same velocity).
// The rigid-body terms are explicit (semi-implicit Euler), the stiff friction implicit:
// the step stays stable with sigma0 = 1e5 at h = 1e-4 s. That is the method
// "semi_implicit_euler"; "rosenbrock2" is the second-order step both plants share
// (plant_step.hpp, docs/method.md §2.1), on this plant's crba and bias pass. No allocation
// after construction.
//
// crba at the current q is computed once: massMatrix() (the closed loop's V, at every
// logged instant) leaves its kinematics and M in data_, and the next substep's first
// evaluation at that q reads them instead of calling crba again (bit for bit the same
// numbers; a substep, reset or setPayload makes them stale).
#pragma once

#include <vector>

#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>

#include "apfc/friction/joint_friction.hpp"
#include "apfc/model/robot_model.hpp"
#include "apfc/model/world_recursion.hpp"
#include "apfc/sim/plant.hpp"
#include "apfc/sim/plant_step.hpp"

namespace apfc {

class PinocchioPlant final : public Plant, private RigidBodyTerms {
 public:
  // The arm of `robot` with the payload (mass, inertia) at its payload point. `friction`
  // holds one LuGre per joint, or is empty for a frictionless plant. Throws
  // std::invalid_argument for a wrong number of friction models, a non-positive step or
  // an unphysical payload.
  PinocchioPlant(const RobotModel& robot, double mass, double inertia, std::vector<LuGre> friction,
                 double step, PlantMethod method = PlantMethod::kSemiImplicitEuler);

  int nq() const override { return model_.nq; }
  int nv() const override { return model_.nv; }
  double step() const override { return h_; }
  PlantMethod method() const { return method_; }
  // The Rosenbrock step's tolerance (docs/method.md §2.1, (2.1e)): > 0 splits each substep
  // into 2^k steps to meet it, 0 (the default) takes it whole. std::invalid_argument for a
  // negative or non-finite value, or any tolerance with semi_implicit_euler.
  void setTolerance(double tolerance);
  double tolerance() const { return tolerance_; }
  // Steps taken by the last substep (1 without a tolerance).
  int lastPieces() const { return last_pieces_; }
  // The tolerance's tally since the last reset (Rosenbrock2Step::Tally; zeros without one).
  const Rosenbrock2Step::Tally& stepTally() const { return rosenbrock_.tally(); }
  bool hasFriction() const override { return !friction_.empty(); }
  const std::vector<std::string>& jointNames() const override { return joint_names_; }
  // The arm with the current payload appended.
  const pinocchio::Model& model() const { return model_; }

  using Plant::reset;
  void reset(const VectorCRef& q, const VectorCRef& v, const VectorCRef& z) override;
  void substep(const VectorCRef& tau) override;
  void setPayload(double mass, double inertia, const Vector3& offset) override;

  const Vector& q() const override { return q_; }
  const Vector& v() const override { return v_; }
  const Vector& z() const override { return friction_.z(); }
  const Vector& frictionTorque() const override { return friction_.torque(); }
  const JointFriction& friction() const override { return friction_; }
  void setFrictionDrift(FrictionDrift drift) override { friction_.setDrift(std::move(drift)); }
  const Matrix& massMatrix() override;

 private:
  // RigidBodyTerms, for the Rosenbrock step: crba and the bias pass at (q, v).
  void evaluate(const Vector& q, const Vector& v, Matrix& M, Vector& bias) override;
  void integrate(const Vector& q, const Vector& dq, Vector& q_out) override;
  void substepSemiImplicitEuler(const VectorCRef& tau);

  pinocchio::Model model_;
  pinocchio::Data data_;
  std::vector<std::string> joint_names_;
  // The payload's joint, its frame's placement in that joint, and the joint's own link
  // inertia without payload: a payload event rewrites model_.inertias[payload_joint_].
  pinocchio::JointIndex payload_joint_;
  pinocchio::SE3 payload_frame_placement_;
  pinocchio::Inertia link_inertia_;
  JointFriction friction_;
  double h_;
  bool world_bias_;  // every joint has a constant motion subspace: biasTorque equals rnea
  // Every joint's configuration is a vector space (bounded revolute, prismatic,
  // translation): pinocchio::integrate is q + dq there, which integrate() then computes
  // itself (the same sums).
  bool vector_space_;
  // data_ holds crba (its kinematics and M, and M_ the full M) at q_ on model_ as it is.
  bool crba_at_q_ = false;
  Vector q_, v_;
  Vector zero_, rhs_, bias_, q_next_;
  Matrix M_, A_;
  WorldRecursion world_pass_;
  PlantMethod method_;
  Rosenbrock2Step rosenbrock_;
  double tolerance_ = 0.0;
  int last_pieces_ = 1;
};

}  // namespace apfc
