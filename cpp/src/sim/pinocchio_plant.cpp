#include "apfc/sim/pinocchio_plant.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/rnea.hpp>

namespace apfc {

namespace {

// Solves A x = b in place, A symmetric positive definite given by its upper triangle,
// which is overwritten by U with A = U^T U (the lower triangle is not read). Plain loops
// for the small n of an arm, no allocation. A matrix that is not positive definite (a
// runaway state) gives NaN, which the closed loop reports as a divergence.
void choleskySolveUpper(Matrix& A, Vector& b) {
  const Eigen::Index n = A.rows();
  double* a = A.data();  // column-major: A(i, j) = a[i + j n]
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
  double* x = b.data();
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

}  // namespace

PinocchioPlant::PinocchioPlant(const RobotModel& robot, double mass, double inertia,
                               std::vector<LuGre> friction, double step)
    : model_(robot.withPayload(mass, inertia)),
      data_(model_),
      joint_names_(velocityNames(model_)),
      payload_joint_(robot.payloadJoint()),
      payload_frame_placement_(robot.arm().frames[robot.payloadFrame()].placement),
      link_inertia_(robot.arm().inertias[robot.payloadJoint()]),
      friction_(std::move(friction)),
      h_(step),
      world_bias_(hasConstantMotionSubspace(model_)),
      q_(pinocchio::neutral(model_)),
      v_(Vector::Zero(model_.nv)),
      z_(Vector::Zero(model_.nv)),
      tau_F_(Vector::Zero(model_.nv)),
      zero_(Vector::Zero(model_.nv)),
      c0_(Vector::Zero(model_.nv)),
      c1_(Vector::Zero(model_.nv)),
      rhs_(Vector::Zero(model_.nv)),
      bias_(Vector::Zero(model_.nv)),
      q_next_(Vector::Zero(model_.nq)),
      M_(Matrix::Zero(model_.nv, model_.nv)),
      A_(Matrix::Zero(model_.nv, model_.nv)),
      coefficients_(friction_.size()),
      world_pass_(model_) {
  if (!friction_.empty() && static_cast<int>(friction_.size()) != model_.nv) {
    std::ostringstream msg;
    msg << "the plant needs one friction model per joint (" << model_.nv << "), got "
        << friction_.size();
    throw std::invalid_argument(msg.str());
  }
  if (!(step > 0.0) || !std::isfinite(step)) {
    throw std::invalid_argument("plant step must be positive and finite");
  }
}

void PinocchioPlant::reset(const VectorCRef& q, const VectorCRef& v, const VectorCRef& z) {
  if (q.size() != model_.nq || v.size() != model_.nv || z.size() != model_.nv) {
    throw std::invalid_argument("plant reset: q, v or z has the wrong size");
  }
  if (!q.allFinite() || !v.allFinite() || !z.allFinite()) {
    throw std::invalid_argument("plant reset: q, v and z must be finite");
  }
  q_ = q;
  v_ = v;
  z_ = z;
  coefficients_valid_ = false;
  for (int i = 0; i < model_.nv && hasFriction(); ++i) tau_F_[i] = friction_[i].torque(z_[i], v_[i]);
  if (!hasFriction()) tau_F_.setZero();
}

const Matrix& PinocchioPlant::massMatrix() {
  // Ref arguments select libpinocchio's precompiled instantiations (docs/build.md).
  pinocchio::crba(model_, data_, VectorCRef(q_), pinocchio::Convention::WORLD);
  M_ = data_.M;
  M_.triangularView<Eigen::StrictlyLower>() = M_.transpose();
  return M_;
}

void PinocchioPlant::substep(const VectorCRef& tau) {
  // 1. Rigid-body terms at the start of the step. crba fills the upper triangle of M.
  // Ref arguments select libpinocchio's precompiled instantiations (docs/build.md).
  pinocchio::crba(model_, data_, VectorCRef(q_), pinocchio::Convention::WORLD);
  if (world_bias_) {
    biasTorque(model_, data_, v_, world_pass_, bias_);  // after crba (WORLD): oMi, J
  } else {
    bias_ = pinocchio::rnea(model_, data_, VectorCRef(q_), VectorCRef(v_), VectorCRef(zero_));
  }
  const auto M = data_.M.selfadjointView<Eigen::Upper>();

  // 2. Friction, affine in the end-of-step velocity.
  if (hasFriction()) {
    for (int i = 0; i < model_.nv; ++i) {
      const std::size_t ui = static_cast<std::size_t>(i);
      if (!coefficients_valid_) coefficients_[ui] = friction_[ui].stepCoefficients(v_[i], h_);
      const TorqueLinearization lin = friction_[ui].linearizeStep(z_[i], v_[i], coefficients_[ui]);
      c0_[i] = lin.c0;
      c1_[i] = lin.c1;
    }
  }

  // 3. (M + h diag(c1)) v1 = M v + h (tau - b - c0).
  rhs_.noalias() = M * v_;
  rhs_ += h_ * (tau - bias_ - c0_);
  A_.triangularView<Eigen::Upper>() = data_.M;
  A_.diagonal() += h_ * c1_;
  choleskySolveUpper(A_, rhs_);  // rhs_ now holds v1

  // 4. Friction state, friction torque, configuration. The coefficients at v1 are those
  // of the next step's linearization.
  if (hasFriction()) {
    for (int i = 0; i < model_.nv; ++i) {
      const std::size_t ui = static_cast<std::size_t>(i);
      tau_F_[i] = c0_[i] + c1_[i] * rhs_[i];
      coefficients_[ui] = friction_[ui].stepCoefficients(rhs_[i], h_);
      z_[i] = LuGre::advanceZ(z_[i], rhs_[i], coefficients_[ui]);
    }
    coefficients_valid_ = true;
  }
  v_ = rhs_;
  rhs_ *= h_;
  pinocchio::integrate(model_, q_, rhs_, q_next_);
  q_.swap(q_next_);
}

void PinocchioPlant::setPayload(double mass, double inertia, const Vector3& offset) {
  if (!(std::isfinite(mass) && mass >= 0.0) || !(std::isfinite(inertia) && inertia >= 0.0)) {
    throw std::invalid_argument("payload mass and inertia must be finite and >= 0");
  }
  if (!offset.allFinite()) throw std::invalid_argument("payload offset must be finite");
  // The payload body in its joint's frame: centre of mass at placement * offset.
  const Vector3 com = payload_frame_placement_.act(offset);
  model_.inertias[payload_joint_] =
      link_inertia_ + pinocchio::Inertia(mass, com, inertia * Eigen::Matrix3d::Identity());
}

}  // namespace apfc
