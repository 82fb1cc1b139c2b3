// The dynamics split into the arm's part and the payload's part (docs/method.md §1, eq. (4)),
// and the Slotine-Li regressors built from it (docs/method.md §4).
//
//   H = H_R + m H_m + I H_I,   C = C_R + m C_m + I C_I,   D = D_R + m D_m
//   H_m = Jv^T Jv,  C_m = Jv^T Jv',  D_m = -Jv^T g0,  H_I = Jw^T Jw,  C_I = Jw^T Jw'
//
// Jv is the world-frame linear Jacobian of the payload's centre of mass, Jw the angular
// Jacobian of the payload frame. C_I is kept even though the paper drops it: it vanishes
// for a SCARA, not for a 7-DOF arm.
#pragma once

#include <vector>

#include "apfc/model/robot_model.hpp"
#include "apfc/model/world_recursion.hpp"

namespace apfc {

// Preallocated scratch space for one RobotModel. Not shared between threads.
struct DynamicsWorkspace {
  explicit DynamicsWorkspace(const RobotModel& robot);

  pinocchio::Data data;
  pinocchio::Data::Matrix6x J;           // payload COM frame Jacobian, LOCAL_WORLD_ALIGNED (terms)
  pinocchio::Data::Matrix6x dJ;          // its time derivative along the current motion (terms)
  Eigen::Vector3d point_acceleration;    // Jv ar + Jv' vr - g0 (regressors)
  Eigen::Vector3d angular_acceleration;  // Jw ar + Jw' vr, or Jw ar without C_I (regressors)
  WorldRecursion pass;                   // the recursive pass of Y_R (regressors)
};

// The terms of (4), each a full matrix (crba's lower triangle is filled in).
struct PayloadTerms {
  explicit PayloadTerms(int nv);
  Matrix H_R, C_R, H_m, C_m, H_I, C_I;
  Vector D_R, D_m;
};

// The regressor vectors of docs/method.md §4, for a reference velocity vr = qr' and
// acceleration ar = qr'':
//   Y_R = H_R ar + C_R(q,v) vr + D_R,  Y_m = H_m ar + C_m vr + D_m,  Y_I = H_I ar + C_I vr
struct PayloadRegressors {
  explicit PayloadRegressors(int nv);
  Vector Y_R, Y_m, Y_I;
};

// Fills `terms` at (q, v). Inputs are assumed checked (see RobotModel::check*).
void computePayloadTerms(const RobotModel& robot, DynamicsWorkspace& ws, const VectorCRef& q,
                         const VectorCRef& v, PayloadTerms& terms);

// Fills `out` at (q, v, vr, ar). Allocates nothing. Inputs are assumed checked.
//
// Y_R is one O(n) recursive pass in the world frame after pinocchio's joint Jacobians
// (slotineLiTorque, world_recursion.hpp): it equals crba ar + computeCoriolisMatrix(q, v) vr
// + gravity without forming any matrix. Y_m and Y_I use the payload point's velocity and
// acceleration from the same pass.
// include_C_I = false gives the paper's Y_I = H_I ar (no C_I vr term). with_Y_R = false
// leaves out.Y_R as it was and skips the pass's forces (the payload's Y_m, Y_I alone, the
// same bit for bit: desired compensation reads only those at the desired state).
void computePayloadRegressors(const RobotModel& robot, DynamicsWorkspace& ws, const VectorCRef& q,
                              const VectorCRef& v, const VectorCRef& vr, const VectorCRef& ar,
                              PayloadRegressors& out, bool include_C_I = true,
                              bool with_Y_R = true);

}  // namespace apfc
