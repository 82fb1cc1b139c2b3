#include "apfc/model/payload_dynamics.hpp"

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/rnea.hpp>

namespace apfc {

DynamicsWorkspace::DynamicsWorkspace(const RobotModel& robot)
    : data(robot.arm()),
      J(pinocchio::Data::Matrix6x::Zero(6, robot.nv())),
      dJ(pinocchio::Data::Matrix6x::Zero(6, robot.nv())),
      point_acceleration(Eigen::Vector3d::Zero()),
      angular_acceleration(Eigen::Vector3d::Zero()),
      pass(robot.arm()) {}

PayloadTerms::PayloadTerms(int nv)
    : H_R(Matrix::Zero(nv, nv)),
      C_R(Matrix::Zero(nv, nv)),
      H_m(Matrix::Zero(nv, nv)),
      C_m(Matrix::Zero(nv, nv)),
      H_I(Matrix::Zero(nv, nv)),
      C_I(Matrix::Zero(nv, nv)),
      D_R(Vector::Zero(nv)),
      D_m(Vector::Zero(nv)) {}

PayloadRegressors::PayloadRegressors(int nv)
    : Y_R(Vector::Zero(nv)), Y_m(Vector::Zero(nv)), Y_I(Vector::Zero(nv)) {}

namespace {

// Jv, Jw of the payload (docs/method.md §1) and their time derivatives along (q, v), world-aligned.
void computePayloadJacobians(const RobotModel& robot, DynamicsWorkspace& ws, const VectorCRef& q,
                             const VectorCRef& v) {
  const pinocchio::Model& model = robot.arm();
  pinocchio::computeJointJacobiansTimeVariation(model, ws.data, q, v);
  ws.J.setZero();
  ws.dJ.setZero();
  pinocchio::getFrameJacobian(model, ws.data, robot.payloadComFrame(),
                              pinocchio::LOCAL_WORLD_ALIGNED, ws.J);
  pinocchio::getFrameJacobianTimeVariation(model, ws.data, robot.payloadComFrame(),
                                           pinocchio::LOCAL_WORLD_ALIGNED, ws.dJ);
}

}  // namespace

void computePayloadTerms(const RobotModel& robot, DynamicsWorkspace& ws, const VectorCRef& q,
                         const VectorCRef& v, PayloadTerms& terms) {
  const pinocchio::Model& model = robot.arm();
  pinocchio::Data& data = ws.data;

  pinocchio::crba(model, data, q, pinocchio::Convention::WORLD);
  terms.H_R = data.M;
  terms.H_R.triangularView<Eigen::StrictlyLower>() = terms.H_R.transpose();
  terms.C_R = pinocchio::computeCoriolisMatrix(model, data, q, v);
  terms.D_R = pinocchio::computeGeneralizedGravity(model, data, q);

  computePayloadJacobians(robot, ws, q, v);
  const auto Jv = ws.J.topRows<3>();
  const auto Jw = ws.J.bottomRows<3>();
  const auto dJv = ws.dJ.topRows<3>();
  const auto dJw = ws.dJ.bottomRows<3>();
  terms.H_m.noalias() = Jv.transpose() * Jv;
  terms.C_m.noalias() = Jv.transpose() * dJv;
  terms.D_m.noalias() = -Jv.transpose() * robot.gravity();
  terms.H_I.noalias() = Jw.transpose() * Jw;
  terms.C_I.noalias() = Jw.transpose() * dJw;
}

void computePayloadRegressors(const RobotModel& robot, DynamicsWorkspace& ws, const VectorCRef& q,
                              const VectorCRef& v, const VectorCRef& vr, const VectorCRef& ar,
                              PayloadRegressors& out, bool include_C_I, bool with_Y_R) {
  using pinocchio::Motion;
  const pinocchio::Model& model = robot.arm();
  pinocchio::Data& data = ws.data;

  // oMi and the joint motion subspaces in the world frame, S_i = data.J columns.
  pinocchio::computeJointJacobians(model, data, q);
  const pinocchio::Data::Matrix6x& J = data.J;
  if (with_Y_R) {
    slotineLiTorque(model, data, v, vr, ar, ws.pass, out.Y_R);
  } else {
    slotineLiMotions(model, data, v, vr, ar, ws.pass);
  }

  // The payload: Y_m = Jv^T (Jv ar + Jv' vr - g0), Y_I = Jw^T (Jw ar + Jw' vr), with Jv the
  // world linear Jacobian of its centre of mass p and Jw the angular one. With a = J ar +
  // J' vr - g (at the world origin) and w = J vr, Jv ar + Jv' vr - g0 = a_lin + a_ang x p +
  // w_ang x p', p' = v_lin + v_ang x p; Jw ar + Jw' vr = a_ang. Jv^T F = J^T (F, p x F).
  out.Y_m.setZero();
  out.Y_I.setZero();
  const std::size_t k = robot.payloadJoint();
  if (k == 0) return;  // a payload fixed to the world has no effect on the joints
  const pinocchio::SE3& oMk = data.oMi[k];
  const Vector3 p = oMk.act(model.frames[robot.payloadComFrame()].placement.translation());
  const Motion& ov = ws.pass.ov[k];
  const Motion& ow = ws.pass.ow[k];
  const Motion& oa = ws.pass.oa[k];
  const Vector3 p_dot = ov.linear() + ov.angular().cross(p);
  ws.point_acceleration = oa.linear() + oa.angular().cross(p) + ow.angular().cross(p_dot);
  const Vector3 moment = p.cross(ws.point_acceleration);
  if (include_C_I) {
    ws.angular_acceleration = oa.angular();
  } else {
    ws.angular_acceleration.setZero();
    for (std::size_t j = k; j > 0; j = model.parents[j]) {
      for (int c = model.idx_vs[j]; c < model.idx_vs[j] + model.nvs[j]; ++c) {
        ws.angular_acceleration.noalias() += J.col(c).tail<3>() * ar[c];
      }
    }
  }
  for (std::size_t j = k; j > 0; j = model.parents[j]) {
    for (int c = model.idx_vs[j]; c < model.idx_vs[j] + model.nvs[j]; ++c) {
      const auto S = J.col(c);
      out.Y_m[c] = S.head<3>().dot(ws.point_acceleration) + S.tail<3>().dot(moment);
      out.Y_I[c] = S.tail<3>().dot(ws.angular_acceleration);
    }
  }
}

}  // namespace apfc
