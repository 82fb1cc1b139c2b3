// The leakage of the adaptation law toward a nominal x_0 (docs/method.md §9.3):
// sigma-modification -sigma gamma (x^ - x_0) (Ioannou & Kokotovic 1984) or e-modification
// -sigma |S_delta| gamma (x^ - x_0) (Narendra & Annaswamy 1987; the 2-norm of S_delta for the
// payload, |S_delta,i| for joint i's friction). x_0 = (m_nominal, I_nominal, 0, 0).
// Each term is taken at the estimates of the step's start.
#pragma once

#include "apfc/control/adaptation/options.hpp"

namespace apfc {

class LeakageTerm {
 public:
  // Throws std::invalid_argument naming a negative sigma or a non-finite nominal.
  explicit LeakageTerm(const LeakageOptions& options);
  bool active() const { return options_.leakage != Leakage::kNone; }
  // The factor on sigma: 1 (sigma-modification) or |S_delta| (e-modification), for the
  // payload (the 2-norm over the joints) and for joint i's friction (|S_delta,i|).
  double payloadScale(const Vector& S_delta) const {
    return options_.leakage == Leakage::kSigma ? 1.0 : S_delta.norm();
  }
  double jointScale(double S_delta_i) const {
    return options_.leakage == Leakage::kSigma ? 1.0 : std::abs(S_delta_i);
  }
  // sigma scale (x - x_0) of m^ and I^: the rate before the gain.
  double massRate(double m, double scale) const {
    return active() ? options_.sigma_m * scale * (m - options_.m_nominal) : 0.0;
  }
  double inertiaRate(double I, double scale) const {
    return active() ? options_.sigma_I * scale * (I - options_.I_nominal) : 0.0;
  }
  // The step dt sigma scale Gamma_i o theta_i of joint i's theta_FS or theta_FD (x_0 = 0),
  // of theta's fixed size (no allocation: gain is a row of a dynamic-size matrix).
  template <class Gain, class Theta>
  Eigen::Matrix<double, Theta::RowsAtCompileTime, Theta::ColsAtCompileTime> frictionStep(
      double dt, double sigma, double scale, const Gain& gain, const Theta& theta) const {
    static_assert(Theta::SizeAtCompileTime != Eigen::Dynamic, "theta must be fixed-size");
    return (dt * sigma * scale) * gain.cwiseProduct(theta);
  }
  // The leakage's step on the linear estimates x = (m, I, theta_FS) of the least-squares
  // gains, which keep it on the diagonal gains (gamma_m, gamma_I, Gamma_FS) as without P
  // (docs/method.md §9.5): x -= dt sigma scale gamma (x_k - x_0), at the step's start x_k.
  // x and x_k have 2 + 8 nv entries; nothing is allocated.
  void stepLinear(double dt, double gamma_m, double gamma_I, const Matrix& Gamma_FS,
                  const Vector& S_delta, const Vector& x_k, Vector& x) const;
  const LeakageOptions& options() const { return options_; }

 private:
  LeakageOptions options_;
};

}  // namespace apfc
