#include "apfc/sim/pinocchio_plant.hpp"
#include "apfc/checks.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/rnea.hpp>

namespace apfc {

namespace {

// Solves A x = b in place, A symmetric positive definite given by its upper triangle,
// which is overwritten by U with A = U^T U (plant_step.hpp's factor and solve, shared with
// the rosenbrock2 step). A matrix that is not positive definite (a runaway state) gives
// NaN, which the closed loop reports as a divergence.
void choleskySolveUpper(Matrix& A, Vector& b) {
  choleskyFactorUpper(A);
  choleskySolveFactored(A, b);
}

// One name per velocity coordinate: the joint's name, with ":k" for a multi-dof joint.
std::vector<std::string> velocityNames(const pinocchio::Model& model) {
  std::vector<std::string> names;
  for (pinocchio::JointIndex j = 1; j < model.joints.size(); ++j) {
    const int nv_j = model.joints[j].nv();
    for (int k = 0; k < nv_j; ++k) {
      names.push_back(nv_j == 1 ? model.names[j] : model.names[j] + ":" + std::to_string(k));
    }
  }
  return names;
}

// Joints whose configuration space is R^nq with q (+) dq = q + dq in pinocchio (its
// VectorSpaceOperation): bounded revolute and prismatic joints, and the translation joint.
// The unbounded revolute joints (cos, sin) and the free flyer are not.
bool isVectorSpace(const pinocchio::Model& model) {
  return model.nq == model.nv &&
         everyJointIsOneOf(
             model, {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
                     "JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned",
                     "JointModelTranslation"});
}

}  // namespace

PinocchioPlant::PinocchioPlant(const RobotModel& robot, double mass, double inertia,
                               std::vector<LuGre> friction, double step, PlantMethod method)
    : model_(robot.withPayload(mass, inertia)),
      data_(model_),
      joint_names_(velocityNames(model_)),
      payload_joint_(robot.payloadJoint()),
      payload_frame_placement_(robot.arm().frames[robot.payloadFrame()].placement),
      link_inertia_(robot.arm().inertias[robot.payloadJoint()]),
      friction_(std::move(friction), model_.nv, step),
      h_(step),
      world_bias_(hasConstantMotionSubspace(model_)),
      vector_space_(isVectorSpace(model_)),
      q_(pinocchio::neutral(model_)),
      v_(Vector::Zero(model_.nv)),
      zero_(Vector::Zero(model_.nv)),
      rhs_(Vector::Zero(model_.nv)),
      bias_(Vector::Zero(model_.nv)),
      q_next_(Vector::Zero(model_.nq)),
      M_(Matrix::Zero(model_.nv, model_.nv)),
      A_(Matrix::Zero(model_.nv, model_.nv)),
      world_pass_(model_),
      method_(method),
      rosenbrock_(model_.nq, model_.nv) {
  check::step(step, "plant step");
}

void PinocchioPlant::reset(const VectorCRef& q, const VectorCRef& v, const VectorCRef& z) {
  checkState(q, v, z);
  q_ = q;
  v_ = v;
  crba_at_q_ = false;
  friction_.restart();
  friction_.reset(z, v_);
  rosenbrock_.resetTally();  // a run's accuracy report starts here
}

const Matrix& PinocchioPlant::massMatrix() {
  if (crba_at_q_) return M_;
  // Ref arguments select libpinocchio's precompiled instantiations (docs/build.md).
  pinocchio::crba(model_, data_, VectorCRef(q_), pinocchio::Convention::WORLD);
  M_ = data_.M;
  M_.triangularView<Eigen::StrictlyLower>() = M_.transpose();
  crba_at_q_ = true;  // for the next substep's first evaluation (header)
  return M_;
}

void PinocchioPlant::substep(const VectorCRef& tau) {
  if (method_ == PlantMethod::kRosenbrock2) {
    last_pieces_ = rosenbrock_.advance(*this, friction_, tau, h_, tolerance_, q_, v_);
  } else {
    substepSemiImplicitEuler(tau);
  }
  crba_at_q_ = false;             // q_ moved
  friction_.endSubstep(tau, v_);  // drift (docs/method.md §12); nothing without it
}

void PinocchioPlant::setTolerance(double tolerance) {
  checkTolerance(method_, tolerance);
  tolerance_ = tolerance;
}

void PinocchioPlant::evaluate(const Vector& q, const Vector& v, Matrix& M, Vector& bias) {
  // The first evaluation of a substep is at q_ itself: crba may be there already.
  const bool reuse = crba_at_q_ && &q == &q_;
  crba_at_q_ = false;  // any other evaluation overwrites data_
  // Ref arguments select libpinocchio's precompiled instantiations (docs/build.md).
  if (!reuse) pinocchio::crba(model_, data_, VectorCRef(q), pinocchio::Convention::WORLD);
  if (world_bias_) {
    biasTorque(model_, data_, v, world_pass_, bias);  // after crba (WORLD): oMi, J
  } else {
    bias = pinocchio::rnea(model_, data_, VectorCRef(q), VectorCRef(v), VectorCRef(zero_));
  }
  // crba's upper triangle, mirrored: plain loops (the same copies as the triangular views'
  // assignments, at a fraction of their cost for a small arm).
  const Eigen::Index n = M.rows();
  const double* upper = data_.M.data();
  const Eigen::Index stride = data_.M.outerStride();
  double* out = M.data();
  for (Eigen::Index j = 0; j < n; ++j) {
    for (Eigen::Index i = 0; i <= j; ++i) {
      const double m_ij = upper[i + j * stride];
      out[i + j * n] = m_ij;
      out[j + i * n] = m_ij;
    }
  }
}

void PinocchioPlant::integrate(const Vector& q, const Vector& dq, Vector& q_out) {
  if (vector_space_) {  // what pinocchio computes for these joints, without its dispatch
    for (Eigen::Index i = 0; i < q.size(); ++i) q_out[i] = q[i] + dq[i];
    return;
  }
  pinocchio::integrate(model_, q, dq, q_out);
}

void PinocchioPlant::substepSemiImplicitEuler(const VectorCRef& tau) {
  // 1. Rigid-body terms at the start of the step. crba fills the upper triangle of M
  // (already there after massMatrix() at this q).
  // Ref arguments select libpinocchio's precompiled instantiations (docs/build.md).
  if (!crba_at_q_) pinocchio::crba(model_, data_, VectorCRef(q_), pinocchio::Convention::WORLD);
  if (world_bias_) {
    biasTorque(model_, data_, v_, world_pass_, bias_);  // after crba (WORLD): oMi, J
  } else {
    bias_ = pinocchio::rnea(model_, data_, VectorCRef(q_), VectorCRef(v_), VectorCRef(zero_));
  }
  const auto M = data_.M.selfadjointView<Eigen::Upper>();

  // 2. Friction, affine in the end-of-step velocity.
  friction_.linearize(v_);

  // 3. (M + h diag(c1)) v1 = M v + h (tau - b - c0).
  rhs_.noalias() = M * v_;
  rhs_ += h_ * (tau - bias_ - friction_.c0());
  A_.triangularView<Eigen::Upper>() = data_.M;
  A_.diagonal() += h_ * friction_.c1();
  choleskySolveUpper(A_, rhs_);  // rhs_ now holds v1

  // 4. Friction torque and state at v1, then the configuration.
  friction_.advance(rhs_);
  v_ = rhs_;
  rhs_ *= h_;
  pinocchio::integrate(model_, q_, rhs_, q_next_);
  q_.swap(q_next_);
}

void PinocchioPlant::setPayload(double mass, double inertia, const Vector3& offset) {
  checkPayload(mass, inertia, offset);
  crba_at_q_ = false;  // M changes with the payload
  // The payload body in its joint's frame: centre of mass at placement * offset.
  const Vector3 com = payload_frame_placement_.act(offset);
  model_.inertias[payload_joint_] =
      link_inertia_ + pinocchio::Inertia(mass, com, inertia * Eigen::Matrix3d::Identity());
}

}  // namespace apfc
