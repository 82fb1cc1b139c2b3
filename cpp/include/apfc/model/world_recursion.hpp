// One recursive Newton-Euler pass in the world frame, shared by the controllers'
// regressor (Y_R, docs/method.md §4) and the plant's bias forces (docs/method.md (1)).
//
//   tau = H(q) ar + C(q, v) vr + D(q)
//
// Body k with spatial velocity v_k (from v), reference velocity w_k (from vr), reference
// acceleration a_k = J_k ar + J_k'(v) vr - g and inertia I_k (world frame) carries
//   f_k = I_k a_k + B_k(v_k) w_k,  B_k(v) w = 1/2 [ v x* (I_k w) - I_k (v x w) + w x* (I_k v) ],
// and tau_i = S_i^T (sum of f over the subtree of i). B_k is the body-level factorization of
// pinocchio's computeCoriolisMatrix (Echeandia & Wensing 2021), so C is that matrix, with
// H' = C + C^T. With vr = v and ar = 0 the pass gives the bias C(q, v) v + D(q), where
// B_k(v) v reduces to v x* (I_k v), the plain RNEA body force.
#pragma once

#include <initializer_list>

#include <vector>

#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>

#include "apfc/types.hpp"

namespace apfc {

// Per-joint storage of the pass, allocated once for a model.
struct WorldRecursion {
  explicit WorldRecursion(const pinocchio::Model& model);
  // Per joint, world frame: spatial velocity from v, reference velocity from vr,
  // reference acceleration, and the force on the subtree.
  std::vector<pinocchio::Motion> ov, ow, oa;
  std::vector<pinocchio::Force> of;
  // The body's inertia in the world frame (a pass with forces), and the subtree sums of the
  // momentum pass (payload_momentum.hpp).
  std::vector<pinocchio::Inertia> oI;
  std::vector<pinocchio::Force> subtree_momentum, subtree_gravity;
  // Kept by a pass with forces (slotineLiTorque) when keep_momentum_terms is set, for the
  // momentum pass (payload_momentum.hpp), which would compute them again: per body its
  // momentum I_k v_k, per column c of joint i J_c' = v_i x S_c (world frame). Off by default,
  // so that a law without the momentum pass stores nothing more.
  bool keep_momentum_terms = false;
  std::vector<pinocchio::Force> body_momentum;
  std::vector<pinocchio::Motion> column_rate;
};

// Whether every joint of the model (the universe aside) is of one of `kinds`, pinocchio's
// shortnames ("JointModelRX", ...).
bool everyJointIsOneOf(const pinocchio::Model& model, std::initializer_list<const char*> kinds);

// Whether every joint's motion subspace is constant in its own frame (revolute,
// prismatic, helical, translation kinds), so that the bias from the pass equals rnea's.
bool hasConstantMotionSubspace(const pinocchio::Model& model);

// tau = H ar + C(q, v) vr + D. Needs data.oMi and data.J at q (computeJointJacobians, or
// crba with Convention::WORLD). Allocates nothing.
void slotineLiTorque(const pinocchio::Model& model, const pinocchio::Data& data,
                     const VectorCRef& v, const VectorCRef& vr, const VectorCRef& ar,
                     WorldRecursion& pass, VectorRef tau);

// The forward half of slotineLiTorque alone: pass.ov, ow, oa (no forces, no torque), for
// the payload's regressors Y_m, Y_I without Y_R. The same motions bit for bit.
void slotineLiMotions(const pinocchio::Model& model, const pinocchio::Data& data,
                      const VectorCRef& v, const VectorCRef& vr, const VectorCRef& ar,
                      WorldRecursion& pass);

// tau = C(q, v) v + D, the same pass with vr = v and ar = 0, at the cost of an RNEA.
void biasTorque(const pinocchio::Model& model, const pinocchio::Data& data, const VectorCRef& v,
                WorldRecursion& pass, VectorRef tau);

}  // namespace apfc
