// URDF loading kept in its own translation unit: the parser headers are heavy.
#include <fstream>
#include <stdexcept>

#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/model.hpp>
#include <pinocchio/parsers/urdf.hpp>

#include "apfc/checks.hpp"
#include "apfc/model/robot_model.hpp"

namespace apfc {

namespace {

pinocchio::Model loadUrdf(const std::string& urdf_path) {
  if (!std::ifstream(urdf_path).good()) {
    throw InvalidArgument("URDF file '" + urdf_path + "' does not exist or is unreadable");
  }
  pinocchio::Model arm;
  try {
    pinocchio::urdf::buildModel(urdf_path, arm);
  } catch (const std::exception& e) {
    throw InvalidArgument("'" + urdf_path + "' is not a valid URDF: " + e.what());
  }
  return arm;
}

}  // namespace

RobotModel RobotModel::fromUrdf(const std::string& urdf_path, const std::string& payload_frame,
                                const Vector3& payload_offset) {
  return RobotModel(loadUrdf(urdf_path), payload_frame, payload_offset);
}

RobotModel RobotModel::fromUrdf(const std::string& urdf_path, const std::string& payload_frame,
                                const Vector3& payload_offset,
                                const std::vector<std::string>& locked_joints) {
  const pinocchio::Model full = loadUrdf(urdf_path);
  std::vector<pinocchio::JointIndex> locked;
  for (const std::string& name : locked_joints) {
    if (!full.existJointName(name)) {
      throw InvalidArgument("cannot lock joint '" + name + "': '" + urdf_path +
                            "' has no such joint");
    }
    locked.push_back(full.getJointId(name));
  }
  const Eigen::VectorXd neutral = pinocchio::neutral(full);
  return RobotModel(pinocchio::buildReducedModel(full, locked, neutral), payload_frame,
                    payload_offset);
}

}  // namespace apfc
