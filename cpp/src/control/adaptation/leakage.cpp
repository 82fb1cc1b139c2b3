#include "apfc/control/adaptation/leakage.hpp"

#include <cmath>
#include <stdexcept>

#include "apfc/control/controller.hpp"

namespace apfc {

LeakageTerm::LeakageTerm(const LeakageOptions& options) : options_(options) {
  checkGain(options.sigma_m, "sigma_m", false);
  checkGain(options.sigma_I, "sigma_I", false);
  checkGain(options.sigma_FS, "sigma_FS", false);
  checkGain(options.sigma_FD, "sigma_FD", false);
  if (!std::isfinite(options.m_nominal) || !std::isfinite(options.I_nominal)) {
    throw std::invalid_argument("m_nominal and I_nominal must be finite");
  }
}

void LeakageTerm::stepLinear(double dt, double gamma_m, double gamma_I, const Matrix& Gamma_FS,
                             const Vector& S_delta, const Vector& x_k, Vector& x) const {
  const LeakageOptions& o = options_;
  const double payload_scale = payloadScale(S_delta);
  x[0] -= dt * gamma_m * o.sigma_m * payload_scale * (x_k[0] - o.m_nominal);
  x[1] -= dt * gamma_I * o.sigma_I * payload_scale * (x_k[1] - o.I_nominal);
  for (Eigen::Index i = 0; i < S_delta.size(); ++i) {
    x.segment<8>(2 + 8 * i) -= frictionStep(dt, o.sigma_FS, jointScale(S_delta[i]),
                                            Gamma_FS.row(i).transpose(), x_k.segment<8>(2 + 8 * i));
  }
}

}  // namespace apfc
