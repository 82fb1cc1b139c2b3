// The simulated arm, behind one interface: the closed loop (simulation.hpp) drives any
// Plant, and knows nothing of how it integrates. Two plants implement it:
//   PinocchioPlant (pinocchio_plant.hpp): crba/RNEA with the implicit LuGre step;
//   MujocoPlant    (mujoco_plant.hpp):    MuJoCo's C API with the same friction coupling.
// A plant holds the arm with its true payload and the true LuGre friction of every
// joint. `substep` allocates nothing, nor does `setPayload`: a payload event (pick-up,
// drop) happens inside the loop.
#pragma once

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "apfc/friction/joint_friction.hpp"
#include "apfc/types.hpp"

namespace apfc {

class Plant {
 public:
  virtual ~Plant() = default;

  virtual int nq() const = 0;
  virtual int nv() const = 0;
  virtual double step() const = 0;  // the substep length h
  virtual bool hasFriction() const = 0;
  // One name per velocity coordinate, in the robot's joint order (for messages).
  virtual const std::vector<std::string>& jointNames() const = 0;

  // Sets the state: q (nq), v and the LuGre bristle states z (nv). Throws
  // std::invalid_argument for a wrong size or a non-finite entry.
  virtual void reset(const VectorCRef& q, const VectorCRef& v, const VectorCRef& z) = 0;
  // The same with relaxed bristles, z = 0.
  void reset(const VectorCRef& q, const VectorCRef& v) { reset(q, v, Vector::Zero(nv())); }

  // Advances the state by one substep under the joint torque tau (nv), held constant.
  virtual void substep(const VectorCRef& tau) = 0;

  // Replaces the true payload: mass m, isotropic inertia I about its centre of mass, the
  // centre of mass at `offset` in the payload frame. The state is kept.
  virtual void setPayload(double mass, double inertia, const Vector3& offset) = 0;

  virtual const Vector& q() const = 0;
  virtual const Vector& v() const = 0;
  virtual const Vector& z() const = 0;
  // The friction torque acting at the current state.
  virtual const Vector& frictionTorque() const = 0;
  // The mass matrix at the current q (full symmetric), computed on demand.
  virtual const Matrix& massMatrix() = 0;

  // The friction of every joint, with its drift (docs/method.md §12): temperatures and
  // parameter scales now.
  virtual const JointFriction& friction() const = 0;
  // Sets the friction's drift (JointFriction::setDrift: checked, allocates) and restarts
  // it; reset() restarts it too (time 0, the initial temperatures).
  virtual void setFrictionDrift(FrictionDrift drift) = 0;

 protected:
  // The argument checks every plant's reset and setPayload make, with one message each.
  void checkState(const VectorCRef& q, const VectorCRef& v, const VectorCRef& z) const {
    if (q.size() != nq() || v.size() != nv() || z.size() != nv()) {
      throw std::invalid_argument("plant reset: q, v or z has the wrong size");
    }
    if (!q.allFinite() || !v.allFinite() || !z.allFinite()) {
      throw std::invalid_argument("plant reset: q, v and z must be finite");
    }
  }
  static void checkPayload(double mass, double inertia, const Vector3& offset) {
    if (!(std::isfinite(mass) && mass >= 0.0) || !(std::isfinite(inertia) && inertia >= 0.0)) {
      throw std::invalid_argument("payload mass and inertia must be finite and >= 0");
    }
    if (!offset.allFinite()) throw std::invalid_argument("payload offset must be finite");
  }
};

}  // namespace apfc
