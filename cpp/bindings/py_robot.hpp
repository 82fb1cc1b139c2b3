// The Python-side robot: a shared description plus one workspace for convenience calls.
#pragma once

#include <memory>

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>

#include "apfc/model/payload_dynamics.hpp"
#include "apfc/model/payload_momentum.hpp"

namespace nb = nanobind;

namespace apfc {

// A robot description together with one workspace, for the convenience calls from Python.
// The description is shared (controllers and plants made later hold the same one).
class PyRobot {
 public:
  explicit PyRobot(RobotModel model)
      : model_(std::make_shared<const RobotModel>(std::move(model))),
        workspace_(*model_),
        terms_(model_->nv()),
        regressors_(model_->nv()) {}

  const std::shared_ptr<const RobotModel>& model() const { return model_; }

  nb::tuple terms(const VectorCRef& q, const VectorCRef& v) {
    model_->checkConfiguration(q, "q");
    model_->checkTangent(v, "v");
    computePayloadTerms(*model_, workspace_, q, v, terms_);
    return nb::make_tuple(terms_.H_R, terms_.C_R, terms_.D_R, terms_.H_m, terms_.C_m, terms_.D_m,
                          terms_.H_I, terms_.C_I);
  }

  // (H_x v, D_x - C_x^T v) for x = R, m, I as nv x 3 columns, by the O(n) momentum pass.
  nb::tuple momentum(const VectorCRef& q, const VectorCRef& v) {
    model_->checkConfiguration(q, "q");
    model_->checkTangent(v, "v");
    workspace_.pass.keep_momentum_terms = true;
    computePayloadRegressors(*model_, workspace_, q, v, v, Vector::Zero(v.size()), regressors_);
    Matrix momentum(v.size(), 3), bias(v.size(), 3);
    computePayloadMomentum(*model_, workspace_, v, momentum, bias);
    return nb::make_tuple(momentum, bias);
  }

  nb::tuple regressors(const VectorCRef& q, const VectorCRef& v, const VectorCRef& vr,
                       const VectorCRef& ar) {
    model_->checkConfiguration(q, "q");
    model_->checkTangent(v, "v");
    model_->checkTangent(vr, "vr");
    model_->checkTangent(ar, "ar");
    computePayloadRegressors(*model_, workspace_, q, v, vr, ar, regressors_);
    return nb::make_tuple(regressors_.Y_R, regressors_.Y_m, regressors_.Y_I);
  }

 private:
  std::shared_ptr<const RobotModel> model_;
  DynamicsWorkspace workspace_;
  PayloadTerms terms_;
  PayloadRegressors regressors_;
};

}  // namespace apfc
