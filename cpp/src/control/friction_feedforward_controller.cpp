#include "apfc/control/friction_feedforward_controller.hpp"

#include <string>

#include "apfc/checks.hpp"

namespace apfc {

FrictionFeedforwardController::FrictionFeedforwardController(
    std::shared_ptr<const RobotModel> robot, const SlidingGains& gains,
    std::vector<LuGre> friction_model)
    : ModelBasedController(std::move(robot), gains), friction_model_(std::move(friction_model)) {
  const std::size_t models = friction_model_.size();
  if (models != 0 && models != static_cast<std::size_t>(nv())) {
    check::fail("friction_model has " + std::to_string(models) +
                " LuGre models, expected one per joint (" + std::to_string(nv()) + ") or none");
  }
}

void FrictionFeedforwardController::computeTorque(double t, const VectorCRef& q,
                                                  const VectorCRef& v, const VectorCRef& q_d,
                                                  const VectorCRef& v_d, const VectorCRef& a_d,
                                                  VectorRef tau) {
  ModelBasedController::computeTorque(t, q, v, q_d, v_d, a_d, tau);
  // docs/method.md §7.1: + tau_FS(q_d') of the fixed model, (7) per joint.
  for (std::size_t i = 0; i < friction_model_.size(); ++i) {
    const auto joint = static_cast<Eigen::Index>(i);
    tau[joint] += friction_model_[i].staticTorque(v_d[joint]);
  }
}

}  // namespace apfc
