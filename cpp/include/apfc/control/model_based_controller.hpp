// The paper's model-based controller: tau = Y_R - K_S S (docs/method.md §7), the arm's model
// without payload or friction.
#pragma once

#include <memory>

#include "apfc/control/controller.hpp"
#include "apfc/model/payload_dynamics.hpp"

namespace apfc {

struct SlidingGains {
  Vector Lambda;  // diagonal of Lambda, > 0
  Vector K_S;     // diagonal of K_S, > 0
};

class ModelBasedController : public Controller {
 public:
  ModelBasedController(std::shared_ptr<const RobotModel> robot, const SlidingGains& gains);

  int nv() const override { return robot_->nv(); }

 protected:
  // FrictionFeedforwardController adds its feedforward to this torque.
  void computeTorque(double t, const VectorCRef& q, const VectorCRef& v, const VectorCRef& q_d,
                     const VectorCRef& v_d, const VectorCRef& a_d, VectorRef tau) override;

 private:
  std::shared_ptr<const RobotModel> robot_;
  SlidingGains gains_;
  DynamicsWorkspace workspace_;
  PayloadRegressors regressors_;
  TrackingError error_;
};

}  // namespace apfc
