// The MuJoCo plant: the arm with its true payload as a MuJoCo model (MJCF, written by
// apfc/mujoco_model.py), stepped through MuJoCo's C API, with LuGre friction on every joint
// coupled exactly as in the Pinocchio plant (pinocchio_plant.hpp, docs/method.md §2).
//
// One substep of length h:
//   1. for each joint, the end-of-step friction torque made affine in the end velocity,
//      tau_F,i = c0_i + c1_i v1_i (LuGre::linearizeStep);
//   2. dof_damping_i = c1_i, qfrc_applied_i = tau_i - c0_i, and one mj_step under the
//      implicitfast integrator, which solves
//        (M + h diag(c1)) v1 = M v + h (tau - bias - c0),   q1 = q + h v1,
//      the Pinocchio plant's implicit friction step (MuJoCo's damping force -c1 v, taken at
//      the start velocity, becomes -c1 v1 through its implicit correction (M + h D)^-1);
//   3. z advanced exactly for the frozen v1 (LuGre::advanceZ) with MuJoCo's new qvel.
// Only the rigid-body algorithms differ from the Pinocchio plant: MuJoCo's own. That is the
// method "semi_implicit_euler". With "rosenbrock2" the plant takes the step both plants
// share (plant_step.hpp, docs/method.md §2.1) on MuJoCo's mass matrix (mj_fwdPosition,
// mj_fullM) and bias force (mj_fwdVelocity's qfrc_bias), with no damping in the model.
//
// Divergence: MuJoCo's automatic reset on a bad qpos, qvel or qacc (NaN or beyond 1e10) is
// switched off; when MuJoCo flags one, v() holds NaN at that joint, which the closed loop
// reports as a divergence. The plant never silently restarts from qpos0.
//
// MuJoCo's model is owned by the plant (it rewrites dof_damping every substep and the
// payload body on setPayload). Nothing is allocated after construction: MuJoCo works in
// the arena that mj_makeData preallocates.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "apfc/friction/joint_friction.hpp"
#include "apfc/sim/plant.hpp"
#include "apfc/sim/plant_step.hpp"

struct mjModel_;
struct mjData_;

namespace apfc {

class MujocoPlant final : public Plant, private RigidBodyTerms {
 public:
  // `mjcf`: the MJCF text of the arm with its payload body. `joint_names`: the robot's
  // joints in its order, each a MuJoCo hinge or slide joint, covering all of MuJoCo's dofs.
  // `friction`: one LuGre per joint, or empty. `step`: the substep h (it replaces the
  // model's timestep; the integrator is set to implicitfast). `payload_body`: the name of
  // the body that setPayload rewrites; its inertial frame is the payload frame, so the
  // payload's centre of mass sits at body_ipos. Throws std::invalid_argument when MuJoCo
  // rejects the model, a joint or the body is missing, or a size or the step is wrong.
  MujocoPlant(const std::string& mjcf, const std::vector<std::string>& joint_names,
              std::vector<LuGre> friction, double step, const std::string& payload_body,
              PlantMethod method = PlantMethod::kSemiImplicitEuler);
  ~MujocoPlant() override;
  MujocoPlant(const MujocoPlant&) = delete;
  MujocoPlant& operator=(const MujocoPlant&) = delete;

  int nq() const override { return nv_; }
  int nv() const override { return nv_; }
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

  using Plant::reset;
  void reset(const VectorCRef& q, const VectorCRef& v, const VectorCRef& z) override;
  void substep(const VectorCRef& tau) override;
  // Rewrites the payload body's mass, inertia and centre of mass, then MuJoCo's constants
  // that depend on them (mj_setConst, on a scratch mjData: the state is untouched).
  void setPayload(double mass, double inertia, const Vector3& offset) override;

  const Vector& q() const override { return q_; }
  const Vector& v() const override { return v_; }
  const Vector& z() const override { return friction_.z(); }
  const Vector& frictionTorque() const override { return friction_.torque(); }
  const JointFriction& friction() const override { return friction_; }
  void setFrictionDrift(FrictionDrift drift) override { friction_.setDrift(std::move(drift)); }
  // mj_fwdPosition at the current q, then mj_fullM (armature included).
  const Matrix& massMatrix() override;

  // MuJoCo's model (for the bench's bare mj_step on the same model) and the MuJoCo dof of
  // each robot joint.
  const mjModel_* mujocoModel() const { return model_.get(); }
  const std::vector<int>& dofs() const { return dofs_; }
  int payloadBody() const { return payload_body_; }

 private:
  struct ModelDeleter {
    void operator()(mjModel_* m) const;
  };
  struct DataDeleter {
    void operator()(mjData_* d) const;
  };
  // Arms the divergence watch: the bad-state warning counters start at 1, so MuJoCo prints
  // nothing (it prints a warning's first occurrence only) and any increase is a divergence.
  void armWarnings();
  // The joint MuJoCo flagged in this step, or -1.
  int flaggedJoint();
  // RigidBodyTerms, for the Rosenbrock step: MuJoCo's M and bias at (q, v), in d.
  void evaluate(const Vector& q, const Vector& v, Matrix& M, Vector& bias) override;
  void integrate(const Vector& q, const Vector& dq, Vector& q_out) override;
  void substepSemiImplicitEuler(const VectorCRef& tau);
  void substepRosenbrock(const VectorCRef& tau);

  std::unique_ptr<mjModel_, ModelDeleter> model_;
  std::unique_ptr<mjData_, DataDeleter> data_;
  std::unique_ptr<mjData_, DataDeleter> scratch_;  // for mj_setConst
  int nv_;
  std::vector<std::string> joint_names_;
  std::vector<int> dofs_;
  std::vector<int> joint_of_dof_;  // MuJoCo dof -> robot joint
  int payload_body_;
  JointFriction friction_;
  double h_;
  Vector q_, v_;
  Matrix M_;
  std::vector<double> dense_;  // mj_fullM's row-major output
  PlantMethod method_;
  Rosenbrock2Step rosenbrock_;
  double tolerance_ = 0.0;
  int last_pieces_ = 1;
  // d's position stage (and M_) are at q_: set by massMatrix(), read by the next Rosenbrock
  // substep's first evaluation at q_ instead of a second mj_fwdPosition (the same numbers);
  // any substep, reset or setPayload clears it.
  bool position_at_q_ = false;
};

}  // namespace apfc
