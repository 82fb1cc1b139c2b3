// Common Eigen types of the apfc core.
#pragma once

#include <Eigen/Core>

namespace apfc {

using Vector = Eigen::VectorXd;
using Matrix = Eigen::MatrixXd;
using Vector3 = Eigen::Vector3d;
// The argument type for which libpinocchio ships precompiled algorithms. Passing anything
// else (a plain VectorXd, an expression) recompiles the whole algorithm in the caller's
// translation unit (docs/build.md).
using VectorCRef = Eigen::Ref<const Eigen::VectorXd>;
using VectorRef = Eigen::Ref<Eigen::VectorXd>;

}  // namespace apfc
