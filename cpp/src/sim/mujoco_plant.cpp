#include "apfc/sim/mujoco_plant.hpp"
#include "apfc/checks.hpp"

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <mujoco/mujoco.h>

namespace apfc {

namespace {

constexpr int kBadStateWarnings[] = {mjWARN_BADQPOS, mjWARN_BADQVEL, mjWARN_BADQACC};

mjModel* compile(const std::string& mjcf) {
  char error[1024] = "";
  mjSpec* spec = mj_parseXMLString(mjcf.c_str(), nullptr, error, sizeof(error));
  if (!spec) throw std::invalid_argument(std::string("MuJoCo cannot parse the model: ") + error);
  mjModel* model = mj_compile(spec, nullptr);
  const std::string message = model ? "" : mjs_getError(spec);
  mj_deleteSpec(spec);
  if (!model) throw std::invalid_argument("MuJoCo cannot compile the model: " + message);
  return model;
}

}  // namespace

void MujocoPlant::ModelDeleter::operator()(mjModel* m) const { mj_deleteModel(m); }
void MujocoPlant::DataDeleter::operator()(mjData* d) const { mj_deleteData(d); }

MujocoPlant::MujocoPlant(const std::string& mjcf, const std::vector<std::string>& joint_names,
                         std::vector<LuGre> friction, double step, const std::string& payload_body,
                         PlantMethod method)
    : model_(compile(mjcf)),
      nv_(static_cast<int>(joint_names.size())),
      joint_names_(joint_names),
      friction_(std::move(friction), nv_, step),
      h_(step),
      method_(method),
      rosenbrock_(nv_, nv_) {
  mjModel* m = model_.get();
  if (mj_version() != mjVERSION_HEADER) {
    throw std::invalid_argument("libmujoco " + std::string(mj_versionString()) +
                                " is not the version apfc was built against");
  }
  check::step(step, "plant step");
  check::jointCount(nv_, "the robot's joint_names");
  if (m->nv != nv_ || m->nq != nv_) {
    std::ostringstream msg;
    msg << "the MuJoCo model has nq = " << m->nq << ", nv = " << m->nv << ", but the robot has "
        << nv_ << " joints (hinge and slide joints only)";
    throw std::invalid_argument(msg.str());
  }
  joint_of_dof_.assign(static_cast<std::size_t>(nv_), -1);
  for (int i = 0; i < nv_; ++i) {
    const std::string& name = joint_names_[static_cast<std::size_t>(i)];
    const int id = mj_name2id(m, mjOBJ_JOINT, name.c_str());
    if (id < 0) throw std::invalid_argument("the MuJoCo model has no joint '" + name + "'");
    const int type = m->jnt_type[id];
    if (type != mjJNT_HINGE && type != mjJNT_SLIDE) {
      throw std::invalid_argument("MuJoCo joint '" + name + "' is not a hinge or slide joint");
    }
    const int dof = m->jnt_dofadr[id];
    if (m->jnt_qposadr[id] != dof || joint_of_dof_[static_cast<std::size_t>(dof)] >= 0) {
      throw std::invalid_argument("MuJoCo joint '" + name +
                                  "' has a qpos index != its dof index,"
                                  " or shares its dof with another joint");
    }
    dofs_.push_back(dof);
    joint_of_dof_[static_cast<std::size_t>(dof)] = i;
  }
  payload_body_ = mj_name2id(m, mjOBJ_BODY, payload_body.c_str());
  if (payload_body_ <= 0) {
    throw std::invalid_argument("the MuJoCo model has no payload body '" + payload_body + "'");
  }

  m->opt.timestep = h_;
  // The implicit friction step needs MuJoCo's implicit damping (see the header).
  m->opt.integrator = mjINT_IMPLICITFAST;
  m->opt.disableflags |= mjDSBL_AUTORESET;
  // setPayload moves the payload's centre of mass: the compiler's shortcut for a body whose
  // inertial frame is its own frame would then be wrong.
  m->body_sameframe[payload_body_] = mjSAMEFRAME_NONE;
  m->body_simple[payload_body_] = 0;
  for (int i = 0; i < m->nv; ++i) m->dof_damping[i] = 0.0;

  data_.reset(mj_makeData(m));
  scratch_.reset(mj_makeData(m));
  if (!data_ || !scratch_) throw std::runtime_error("MuJoCo could not allocate its data");

  q_ = Vector::Zero(nv_);
  for (int i = 0; i < nv_; ++i) q_[i] = m->qpos0[dofs_[static_cast<std::size_t>(i)]];
  v_ = Vector::Zero(nv_);
  M_ = Matrix::Zero(nv_, nv_);
  dense_.assign(static_cast<std::size_t>(nv_) * static_cast<std::size_t>(nv_), 0.0);
  reset(q_, v_, Vector::Zero(nv_));
}

MujocoPlant::~MujocoPlant() = default;

void MujocoPlant::armWarnings() {
  for (int w : kBadStateWarnings) data_->warning[w].number = 1;
}

int MujocoPlant::flaggedJoint() {
  for (int w : kBadStateWarnings) {
    if (data_->warning[w].number > 1) {
      const int info = data_->warning[w].lastinfo;  // the qpos or dof index
      const int joint =
          (info >= 0 && info < nv_) ? joint_of_dof_[static_cast<std::size_t>(info)] : 0;
      return joint >= 0 ? joint : 0;
    }
  }
  return -1;
}

void MujocoPlant::reset(const VectorCRef& q, const VectorCRef& v, const VectorCRef& z) {
  checkState(q, v, z);
  mjModel* m = model_.get();
  mjData* d = data_.get();
  mj_resetData(m, d);
  for (int i = 0; i < nv_; ++i) {
    const int dof = dofs_[static_cast<std::size_t>(i)];
    d->qpos[dof] = q[i];
    d->qvel[dof] = v[i];
    m->dof_damping[dof] = 0.0;
  }
  armWarnings();
  q_ = q;
  v_ = v;
  position_at_q_ = false;
  friction_.restart();
  friction_.reset(z, v_);
  rosenbrock_.resetTally();  // a run's accuracy report starts here
}

void MujocoPlant::substep(const VectorCRef& tau) {
  if (method_ == PlantMethod::kRosenbrock2) {
    substepRosenbrock(tau);
  } else {
    substepSemiImplicitEuler(tau);
  }
  position_at_q_ = false;         // q_ moved
  friction_.endSubstep(tau, v_);  // drift (docs/method.md §12); nothing without it
}

void MujocoPlant::setTolerance(double tolerance) {
  checkTolerance(method_, tolerance);
  tolerance_ = tolerance;
}

void MujocoPlant::evaluate(const Vector& q, const Vector& v, Matrix& M, Vector& bias) {
  mjModel* m = model_.get();
  mjData* d = data_.get();
  // The first evaluation of a substep is at q_ itself: the position stage may be there.
  const bool reuse = position_at_q_ && &q == &q_;
  position_at_q_ = false;  // any other evaluation overwrites it
  for (int i = 0; i < nv_; ++i) {
    const int dof = dofs_[static_cast<std::size_t>(i)];
    d->qpos[dof] = q[i];
    d->qvel[dof] = v[i];
  }
  if (!reuse) mj_fwdPosition(m, d);  // kinematics, CRB: qM (armature included)
  mj_fwdVelocity(m, d);              // RNE with zero acceleration: qfrc_bias = C v + D
  mj_fullM(m, d, dense_.data());
  for (int i = 0; i < nv_; ++i) {
    const int di = dofs_[static_cast<std::size_t>(i)];
    bias[i] = d->qfrc_bias[di];
    for (int j = 0; j < nv_; ++j) {
      M(i, j) = dense_[static_cast<std::size_t>(di * m->nv + dofs_[static_cast<std::size_t>(j)])];
    }
  }
}

void MujocoPlant::integrate(const Vector& q, const Vector& dq, Vector& q_out) {
  q_out = q + dq;  // hinge and slide joints only
}

void MujocoPlant::substepRosenbrock(const VectorCRef& tau) {
  last_pieces_ = rosenbrock_.advance(*this, friction_, tau, h_, tolerance_, q_, v_);
  // d holds the end state, for massMatrix() and the next step.
  mjData* d = data_.get();
  for (int i = 0; i < nv_; ++i) {
    const int dof = dofs_[static_cast<std::size_t>(i)];
    d->qpos[dof] = q_[i];
    d->qvel[dof] = v_[i];
  }
}

void MujocoPlant::substepSemiImplicitEuler(const VectorCRef& tau) {
  mjModel* m = model_.get();
  mjData* d = data_.get();
  // 1.-2. Friction affine in the end velocity, as MuJoCo's implicit damping and a force
  // (both zero without friction).
  friction_.linearize(v_);
  for (int i = 0; i < nv_; ++i) {
    const int dof = dofs_[static_cast<std::size_t>(i)];
    m->dof_damping[dof] = friction_.c1()[i];
    d->qfrc_applied[dof] = tau[i] - friction_.c0()[i];
  }
  mj_step(m, d);

  for (int i = 0; i < nv_; ++i) {
    const int dof = dofs_[static_cast<std::size_t>(i)];
    q_[i] = d->qpos[dof];
    v_[i] = d->qvel[dof];
  }
  const int flagged = flaggedJoint();
  if (flagged >= 0) {
    // MuJoCo found a NaN or a value beyond 1e10 in this step: a divergence.
    v_[flagged] = std::numeric_limits<double>::quiet_NaN();
  }

  // 3. Friction torque, bristle state, and the coefficients of the next linearization.
  friction_.advance(v_);
}

const Matrix& MujocoPlant::massMatrix() {
  if (position_at_q_) return M_;
  mjModel* m = model_.get();
  mjData* d = data_.get();
  // d holds q_ already (the step's end state); the position stage refreshes M there.
  mj_fwdPosition(m, d);
  mj_fullM(m, d, dense_.data());
  for (int i = 0; i < nv_; ++i) {
    for (int j = 0; j < nv_; ++j) {
      M_(i, j) = dense_[static_cast<std::size_t>(dofs_[static_cast<std::size_t>(i)] * m->nv +
                                                 dofs_[static_cast<std::size_t>(j)])];
    }
  }
  position_at_q_ = true;  // for the next Rosenbrock substep's first evaluation (header)
  return M_;
}

void MujocoPlant::setPayload(double mass, double inertia, const Vector3& offset) {
  checkPayload(mass, inertia, offset);
  position_at_q_ = false;  // M changes with the payload
  mjModel* m = model_.get();
  const int b = payload_body_;
  m->body_mass[b] = mass;
  for (int k = 0; k < 3; ++k) {
    m->body_inertia[3 * b + k] = inertia;
    m->body_ipos[3 * b + k] = offset[k];
  }
  // Subtree masses and the qpos0 inverse weights follow the masses (mjxmacro.h lists what
  // mj_setConst reads and writes); it works in the scratch data, the state is d's.
  mj_setConst(m, scratch_.get());
}

}  // namespace apfc
