// The LuGre friction of every joint of a plant, stepped with it (docs/method.md §2). Both
// plants (PinocchioPlant, MujocoPlant) use it in the same two halves of a substep:
//   linearize(v):  each joint's end-of-step friction torque made affine in the end
//                  velocity, tau_F,i = c0_i + c1_i v1_i (LuGre::linearizeStep);
//   advance(v1):   with the end velocity known, the friction torque, the LuGre
//                  coefficients at v1 (those of the next linearize, at the same velocity)
//                  and the bristle states z advanced exactly for the frozen v1.
// Without friction models every torque and coefficient stays zero. No allocation after
// construction.
#pragma once

#include <vector>

#include "apfc/friction/lugre.hpp"
#include "apfc/types.hpp"

namespace apfc {

class JointFriction {
 public:
  // One LuGre per joint (nv of them), or none for a frictionless plant; h is the substep.
  // Throws std::invalid_argument for any other number of models.
  JointFriction(std::vector<LuGre> joints, int nv, double h);

  bool empty() const { return joints_.empty(); }

  // A new state: the bristle states z and the velocities v (both nv). Sets z and the
  // friction torque there; the next linearize computes its coefficients afresh.
  void reset(const VectorCRef& z, const VectorCRef& v);
  // The start of a substep at the velocities v: fills c0() and c1().
  void linearize(const VectorCRef& v);
  // The end of the substep, at the end velocities v1.
  void advance(const VectorCRef& v1);

  // The continuous-time friction of every joint at (z, v), for the Rosenbrock plant step
  // (docs/method.md §2.1): the torque, z', the rate a and the partials d tau/dz, d tau/dv,
  // d z'/dv (LuGre::local). All zero without friction models. No allocation.
  void evaluate(const VectorCRef& z, const VectorCRef& v, VectorRef tau, VectorRef dz, VectorRef a,
                VectorRef dtau_dz, VectorRef dtau_dv, VectorRef ddz_dv) const;
  // Clamps each z_i into |z_i| <= its LuGre's zBound (the exact solution's invariant set).
  void clampToBound(VectorRef z) const;
  // Joint k's zBound (1 without friction models).
  double zBound(Eigen::Index k) const {
    return empty() ? 1.0 : joints_[static_cast<std::size_t>(k)].zBound();
  }

  const Vector& z() const { return z_; }
  const Vector& torque() const { return tau_F_; }
  const Vector& c0() const { return c0_; }
  const Vector& c1() const { return c1_; }

 private:
  std::vector<LuGre> joints_;
  double h_;
  Vector z_, tau_F_, c0_, c1_;
  std::vector<StepCoefficients> coefficients_;  // at the last velocity, when valid
  bool coefficients_valid_ = false;
};

}  // namespace apfc
