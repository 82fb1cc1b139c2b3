// The robot description: an arm without payload, and the point where the payload sits.
//
// Following Pinocchio, the description (RobotModel) never changes after construction;
// every per-step computation writes into a workspace made from it (see
// payload_dynamics.hpp), so the hot path allocates nothing.
#pragma once

#include <string>
#include <vector>

#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>

#include "apfc/types.hpp"

namespace apfc {

class RobotModel {
 public:
  // The payload is a small rigid body fixed to `payload_frame`, its centre of mass at
  // `payload_offset`, expressed in that frame (docs/method.md §1). Throws apfc::InvalidArgument
  // naming the frame when it does not exist, or the offset when it is not finite.
  RobotModel(const pinocchio::Model& arm, const std::string& payload_frame,
             const Vector3& payload_offset);

  // Loads the arm from a URDF file (no meshes are needed). Throws apfc::InvalidArgument
  // naming the path when the file is missing or is not a URDF.
  static RobotModel fromUrdf(const std::string& urdf_path, const std::string& payload_frame,
                             const Vector3& payload_offset);
  // The same with some joints locked at their neutral position (e.g. a gripper's fingers),
  // as apfc.robot.builtin.load does for the Panda. Throws apfc::InvalidArgument naming an unknown
  // joint.
  static RobotModel fromUrdf(const std::string& urdf_path, const std::string& payload_frame,
                             const Vector3& payload_offset,
                             const std::vector<std::string>& locked_joints);

  // The arm model, with one extra operational frame at the payload's centre of mass.
  // Frames do not change the dynamics: this is the arm without payload.
  const pinocchio::Model& arm() const { return arm_; }
  const std::string& payloadFrameName() const { return payload_frame_name_; }
  const Vector3& payloadOffset() const { return payload_offset_; }
  pinocchio::FrameIndex payloadFrame() const { return payload_frame_; }
  // The operational frame at the payload's centre of mass (same orientation as the
  // payload frame), whose Jacobian gives Jv and Jw.
  pinocchio::FrameIndex payloadComFrame() const { return payload_com_frame_; }
  pinocchio::JointIndex payloadJoint() const { return arm_.frames[payload_frame_].parentJoint; }
  int nq() const { return arm_.nq; }
  int nv() const { return arm_.nv; }
  Vector3 gravity() const { return arm_.gravity.linear(); }

  // The arm with the payload appended as a body: mass m, isotropic inertia I about its
  // centre of mass at the payload point. This is the plant's model. Throws
  // apfc::InvalidArgument for a negative or non-finite m or I.
  pinocchio::Model withPayload(double mass, double inertia) const;

  // Checks that a configuration (size nq) or a velocity-like vector (size nv) is usable.
  // Throws apfc::InvalidArgument naming `what` for a wrong size or a non-finite entry.
  void checkConfiguration(const VectorCRef& q, const char* what = "q") const;
  void checkTangent(const VectorCRef& v, const char* what) const;

 private:
  pinocchio::Model arm_;
  std::string payload_frame_name_;
  Vector3 payload_offset_;
  pinocchio::FrameIndex payload_frame_ = 0;
  pinocchio::FrameIndex payload_com_frame_ = 0;
};

// Throws apfc::InvalidArgument naming `what` unless `x` has `expected` entries, all finite.
void checkVector(const VectorCRef& x, Eigen::Index expected, const char* what);

}  // namespace apfc
