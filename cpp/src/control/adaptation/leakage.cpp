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

}  // namespace apfc
