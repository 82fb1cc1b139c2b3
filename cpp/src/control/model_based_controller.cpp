#include "apfc/control/model_based_controller.hpp"

#include "apfc/checks.hpp"

#include <stdexcept>

namespace apfc {

ModelBasedController::ModelBasedController(std::shared_ptr<const RobotModel> robot,
                                           const SlidingGains& gains)
    : Controller(robot ? robot->nv() : 0),
      robot_(std::move(robot)),
      gains_(gains),
      workspace_(*robot_),
      regressors_(robot_->nv()),
      error_(robot_->nv()) {
  check::euclidean(robot_->nq(), robot_->nv(), "ModelBasedController");
  checkGain(gains.Lambda, robot_->nv(), "Lambda", true);
  checkGain(gains.K_S, robot_->nv(), "K_S", true);
}

void ModelBasedController::computeTorque(double /*t*/, const VectorCRef& q, const VectorCRef& v,
                                         const VectorCRef& q_d, const VectorCRef& v_d,
                                         const VectorCRef& a_d, VectorRef tau) {
  error_.compute(gains_.Lambda, q, v, q_d, v_d, a_d);
  computePayloadRegressors(*robot_, workspace_, q, v, error_.vr, error_.ar, regressors_);
  // docs/method.md §7: tau = Y_R - K_S S.
  tau = regressors_.Y_R - gains_.K_S.cwiseProduct(error_.S);
  S_ = error_.S;
}

}  // namespace apfc
