// The fixed-compensation baseline: the model-based controller plus feedforward of a given
// static friction curve (docs/method.md §7.1):
//
//   tau = Y_R - K_S S + tau_FS(q_d'),   tau_FS,i(v) = g_i(v) sign(v) + Fv,i v   ((7))
//
// The friction model is a LuGre per joint, of which only the static curve (7) is used. It
// is identified once (for instance cold) and given at construction; it never changes.
// The curve is evaluated at the reference velocity q_d', not the measured one: the
// feedforward then carries no measurement noise (sign(v) would switch +-Fs on the noise
// of a joint at rest) and adds no feedback, so the loop is the model-based one.
#pragma once

#include <memory>
#include <vector>

#include "apfc/control/model_based_controller.hpp"
#include "apfc/friction/lugre.hpp"

namespace apfc {

class FrictionFeedforwardController final : public ModelBasedController {
 public:
  // One LuGre per joint (robot->nv() of them): the friction model the feedforward uses;
  // none for a frictionless model (then the law is the model-based one). Throws
  // InvalidArgument for another number of models or invalid gains.
  FrictionFeedforwardController(std::shared_ptr<const RobotModel> robot, const SlidingGains& gains,
                                std::vector<LuGre> friction_model);

  const std::vector<LuGre>& frictionModel() const { return friction_model_; }

 private:
  void computeTorque(double t, const VectorCRef& q, const VectorCRef& v, const VectorCRef& q_d,
                     const VectorCRef& v_d, const VectorCRef& a_d, VectorRef tau) override;

  std::vector<LuGre> friction_model_;
};

}  // namespace apfc
