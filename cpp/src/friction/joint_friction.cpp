#include "apfc/friction/joint_friction.hpp"

#include <algorithm>
#include <sstream>
#include <stdexcept>

namespace apfc {

JointFriction::JointFriction(std::vector<LuGre> joints, int nv, double h)
    : joints_(std::move(joints)),
      h_(h),
      z_(Vector::Zero(nv)),
      tau_F_(Vector::Zero(nv)),
      c0_(Vector::Zero(nv)),
      c1_(Vector::Zero(nv)),
      coefficients_(joints_.size()) {
  if (!joints_.empty() && static_cast<int>(joints_.size()) != nv) {
    std::ostringstream msg;
    msg << "the plant needs one friction model per joint (" << nv << "), got "
        << joints_.size();
    throw std::invalid_argument(msg.str());
  }
}

void JointFriction::reset(const VectorCRef& z, const VectorCRef& v) {
  z_ = z;
  coefficients_valid_ = false;
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    tau_F_[k] = joints_[i].torque(z_[k], v[k]);
  }
  if (empty()) tau_F_.setZero();
}

void JointFriction::linearize(const VectorCRef& v) {
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    if (!coefficients_valid_) coefficients_[i] = joints_[i].stepCoefficients(v[k], h_);
    const TorqueLinearization lin = joints_[i].linearizeStep(z_[k], v[k], coefficients_[i]);
    c0_[k] = lin.c0;
    c1_[k] = lin.c1;
  }
}

void JointFriction::advance(const VectorCRef& v1) {
  if (empty()) return;
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    tau_F_[k] = c0_[k] + c1_[k] * v1[k];
    coefficients_[i] = joints_[i].stepCoefficients(v1[k], h_);
    z_[k] = LuGre::advanceZ(z_[k], v1[k], coefficients_[i]);
  }
  coefficients_valid_ = true;
}

void JointFriction::evaluate(const VectorCRef& z, const VectorCRef& v, VectorRef tau,
                             VectorRef dz, VectorRef a, VectorRef dtau_dz,
                             VectorRef dtau_dv, VectorRef ddz_dv) const {
  if (empty()) {
    for (VectorRef* out : {&tau, &dz, &a, &dtau_dz, &dtau_dv, &ddz_dv}) out->setZero();
    return;
  }
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    const LocalFriction f = joints_[i].local(z[k], v[k]);
    tau[k] = f.tau;
    dz[k] = f.dz;
    a[k] = f.a;
    dtau_dz[k] = f.dtau_dz;
    dtau_dv[k] = f.dtau_dv;
    ddz_dv[k] = f.ddz_dv;
  }
}

void JointFriction::clampToBound(VectorRef z) const {
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    const double bound = joints_[i].zBound();
    z[k] = std::clamp(z[k], -bound, bound);
  }
}

}  // namespace apfc
