#include "apfc/model/payload_momentum.hpp"

#include <stdexcept>

namespace apfc {

namespace {

// The arm's columns R of momentum and bias (payload_momentum.hpp).
void armMomentum(const pinocchio::Model& model, const pinocchio::Data& data, const VectorCRef& v,
                 WorldRecursion& pass, Matrix& momentum, Matrix& bias) {
  using pinocchio::Force;
  using pinocchio::Motion;
  const std::size_t njoints = model.joints.size();
  const Motion base_acceleration = -model.gravity;
  for (std::size_t i = 1; i < njoints; ++i) {
    pass.subtree_momentum[i] = pass.body_momentum[i];  // oI[i] * ov[i], from the pass
    pass.subtree_gravity[i] = pass.oI[i] * base_acceleration;
  }
  for (std::size_t i = njoints - 1; i > 0; --i) {
    const Force& M = pass.subtree_momentum[i];
    const Force& G = pass.subtree_gravity[i];
    for (int c = model.idx_vs[i]; c < model.idx_vs[i] + model.nvs[i]; ++c) {
      const Motion S(data.J.col(c));
      momentum(c, 0) = S.dot(M);
      bias(c, 0) = S.dot(G) - pass.column_rate[static_cast<std::size_t>(c)].dot(M);
    }
    const std::size_t parent = model.parents[i];
    if (parent > 0) {
      pass.subtree_momentum[parent] += M;
      pass.subtree_gravity[parent] += G;
    }
  }
  // The rotors: H_R gains diag(armature), as in pinocchio's crba.
  if (!(model.armature.array() == 0.0).all()) {
    momentum.col(0).array() += model.armature.array() * v.array();
  }
}

}  // namespace

void computePayloadMomentum(const RobotModel& robot, DynamicsWorkspace& ws, const VectorCRef& v,
                            Matrix& momentum, Matrix& bias) {
  WorldRecursion& pass = ws.pass;
  if (!pass.keep_momentum_terms) {
    throw std::logic_error(
        "computePayloadMomentum needs ws.pass.keep_momentum_terms set before the pass");
  }
  armMomentum(robot.arm(), ws.data, v, pass, momentum, bias);
  auto payload_momentum = momentum.rightCols<2>();
  auto payload_bias = bias.rightCols<2>();
  computePayloadColumns(robot, ws, payload_momentum, payload_bias);
}

void computePayloadColumns(const RobotModel& robot, const DynamicsWorkspace& ws,
                           Eigen::Ref<Matrix> momentum, Eigen::Ref<Matrix> bias) {
  using pinocchio::Motion;
  const pinocchio::Model& model = robot.arm();
  const pinocchio::Data& data = ws.data;
  const WorldRecursion& pass = ws.pass;
  momentum.setZero();
  bias.setZero();
  const std::size_t k = robot.payloadJoint();
  if (k == 0) return;  // a payload fixed to the world has no effect on the joints
  const Vector3 p = data.oMi[k].act(model.frames[robot.payloadComFrame()].placement.translation());
  const Vector3 omega = pass.ov[k].angular();
  const Vector3 p_dot = pass.ov[k].linear() + omega.cross(p);
  const Vector3 g0 = robot.gravity();
  for (std::size_t j = k; j > 0; j = model.parents[j]) {
    for (int c = model.idx_vs[j]; c < model.idx_vs[j] + model.nvs[j]; ++c) {
      const Motion S(data.J.col(c));
      // J_c' = ov[j] x S: the pass's column_rate, the same product (so the same bits).
      const Motion S_dot = pass.ov[j].cross(S);
      const Vector3 Jv = S.linear() + S.angular().cross(p);
      const Vector3 Jv_dot = S_dot.linear() + S_dot.angular().cross(p) + S.angular().cross(p_dot);
      momentum(c, 0) = Jv.dot(p_dot);
      bias(c, 0) = -Jv.dot(g0) - Jv_dot.dot(p_dot);
      momentum(c, 1) = S.angular().dot(omega);
      bias(c, 1) = -S_dot.angular().dot(omega);
    }
  }
}

}  // namespace apfc
