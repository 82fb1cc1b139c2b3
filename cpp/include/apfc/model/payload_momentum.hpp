// The composite filter's products of the split dynamics (4) (docs/method.md §1, §9.3) at
// (q, v), in O(n) and without forming a matrix: for the columns x = R, m, I of `momentum`
// and `bias` (nv x 3),
//
//   momentum.col(x) = H_x v,   bias.col(x) = D_x - C_x^T v   (D_I = 0).
//
// The arm (world frame, as in world_recursion.hpp): with h_k = I_k v_k, M_i its sum over the
// subtree of joint i and G_i that of I_k (-g),
//   (H_R v)_c = S_c . M_i (+ armature_c v_c),  D_R,c = S_c . G_i,
//   (C_R^T v)_c = (v_i x S_c) . M_i,
// since C_R = sum_k J_k^T (I_k J_k' + B_k(v_k) J_k) and B_k(v)^T v = 0 (the three terms of
// B_k(v) w in world_recursion.hpp pair with v to (v x* I v).w - (v x* I v).w + 0), so
// C_R^T v = sum_k J_k'^T h_k, with the column c of J_k' equal to v_i x S_c.
// The payload, at its centre of mass p (p' = Jv v, omega = Jw v), column c of joint i on
// its chain with S_c = (s, w):
//   Jv_c = s + w x p,   Jv'_c = (v_i x S_c)_lin + (v_i x S_c)_ang x p + w x p',
//   (H_m v)_c = Jv_c . p',  (C_m^T v)_c = Jv'_c . p',  D_m,c = -Jv_c . g0,
//   (H_I v)_c = w . omega,  (C_I^T v)_c = (v_i x S_c)_ang . omega.
// The sums differ from the matrix products' in their rounding only.
#pragma once

#include "apfc/model/payload_dynamics.hpp"

namespace apfc {

// Needs `ws` as computePayloadRegressors(robot, ws, q, v, ...) with Y_R left it at the same
// (q, v): data.oMi and data.J at q, pass.ov, pass.oI, and the pass's I_k v_k and J_c' (kept
// for this when ws.pass.keep_momentum_terms is set: body_momentum, column_rate) at v; throws
// std::logic_error if that flag is not set. Allocates nothing.
void computePayloadMomentum(const RobotModel& robot, DynamicsWorkspace& ws, const VectorCRef& v,
                            Matrix& momentum, Matrix& bias);

// The payload's columns m, I alone (nv x 2 each), from the forward motions only: data.oMi and
// data.J at q and pass.ov at v, as any pass of computePayloadRegressors leaves them (with or
// without Y_R). The composite instrument's (docs/method.md (9.5e)) at the desired state.
void computePayloadColumns(const RobotModel& robot, const DynamicsWorkspace& ws,
                           Eigen::Ref<Matrix> momentum, Eigen::Ref<Matrix> bias);

}  // namespace apfc
