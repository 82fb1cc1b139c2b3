#include "apfc/model/robot_model.hpp"

#include "apfc/checks.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace apfc {

namespace {
constexpr const char* kPayloadComFrameName = "apfc_payload_com";
}

void checkVector(const VectorCRef& x, Eigen::Index expected, const char* what) {
  if (x.size() != expected) {
    std::ostringstream msg;
    msg << what << " has " << x.size() << " entries, expected " << expected;
    throw InvalidArgument(msg.str());
  }
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x[i])) {
      std::ostringstream msg;
      msg << what << "[" << i << "] is not finite (" << x[i] << ")";
      throw InvalidArgument(msg.str());
    }
  }
}

RobotModel::RobotModel(const pinocchio::Model& arm, const std::string& payload_frame,
                       const Vector3& payload_offset)
    : arm_(arm), payload_frame_name_(payload_frame), payload_offset_(payload_offset) {
  // A model with no joints (pinocchio.Model()) has nothing to control: its empty
  // workspaces made the dynamics read out of bounds.
  if (arm_.nv < 1 || arm_.nv > kMaxJoints) {
    check::fail("robot '" + arm_.name + "' has nv = " + std::to_string(arm_.nv) +
                " velocity coordinates: apfc needs 1 to " + std::to_string(kMaxJoints) + " joints");
  }
  if (!payload_offset.allFinite()) {
    throw InvalidArgument("payload_offset must be finite");
  }
  // The reflected rotor inertia (docs/method.md §1): crba and rnea add diag(armature).
  for (int i = 0; i < arm_.nv; ++i) {
    const double a = arm_.armature[i];
    if (!(std::isfinite(a) && a >= 0.0)) {
      std::ostringstream msg;
      msg << "armature[" << i << "] must be finite and >= 0 (kg m^2 or kg), got " << a;
      throw InvalidArgument(msg.str());
    }
  }
  if (!arm_.existFrame(payload_frame)) {
    std::ostringstream msg;
    msg << "payload_frame '" << payload_frame << "' is not a frame of robot '" << arm_.name << "'";
    throw InvalidArgument(msg.str());
  }
  if (arm_.existFrame(kPayloadComFrameName)) {
    throw InvalidArgument(std::string("the arm model already has a frame named '") +
                          kPayloadComFrameName + "', which apfc reserves");
  }
  payload_frame_ = arm_.getFrameId(payload_frame);
  const pinocchio::Frame& frame = arm_.frames[payload_frame_];
  const pinocchio::SE3 com_in_frame(Eigen::Matrix3d::Identity(), payload_offset_);
  payload_com_frame_ =
      arm_.addFrame(pinocchio::Frame(kPayloadComFrameName, frame.parentJoint, payload_frame_,
                                     frame.placement * com_in_frame, pinocchio::OP_FRAME),
                    /*append_inertia=*/false);
}

pinocchio::Model RobotModel::withPayload(double mass, double inertia) const {
  if (!(std::isfinite(mass) && mass >= 0.0)) {
    throw InvalidArgument("payload mass must be finite and >= 0");
  }
  if (!(std::isfinite(inertia) && inertia >= 0.0)) {
    throw InvalidArgument("payload inertia must be finite and >= 0");
  }
  pinocchio::Model model = arm_;
  const pinocchio::Frame& com = arm_.frames[payload_com_frame_];
  const pinocchio::Inertia body(mass, com.placement.translation(),
                                inertia * Eigen::Matrix3d::Identity());
  model.appendBodyToJoint(com.parentJoint, body, pinocchio::SE3::Identity());
  return model;
}

void RobotModel::checkConfiguration(const VectorCRef& q, const char* what) const {
  checkVector(q, arm_.nq, what);
}

void RobotModel::checkTangent(const VectorCRef& v, const char* what) const {
  checkVector(v, arm_.nv, what);
}

}  // namespace apfc
