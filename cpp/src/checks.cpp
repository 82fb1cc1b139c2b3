#include "apfc/checks.hpp"

#include <charconv>
#include <cmath>

namespace apfc::check {

void fail(const std::string& message) { throw InvalidArgument(message); }

std::string number(double x) {
  char text[32];
  const auto end = std::to_chars(text, text + sizeof text, x).ptr;
  return std::string(text, end);
}

void jointCount(long long nv, const char* what, bool allow_zero) {
  if (nv < (allow_zero ? 0 : 1) || nv > kMaxJoints) {
    fail(std::string(what) + " = " + std::to_string(nv) + " joints: must be " +
         (allow_zero ? "0" : "1") + " to " + std::to_string(kMaxJoints));
  }
}

void euclidean(int nq, int nv, const char* what) {
  if (nq != nv) {
    fail(std::string(what) +
         " needs nq == nv (no continuous, spherical or free joints), got nq = " +
         std::to_string(nq) + ", nv = " + std::to_string(nv));
  }
}

void count(long long n, const char* what, long long max) {
  if (n < 0 || n > max) {
    fail(std::string(what) + " = " + std::to_string(n) + ": must be 0 to " + std::to_string(max));
  }
}

void step(double h, const char* what) {
  if (!(std::isfinite(h) && h > 0.0 && h <= kMaxStep)) {
    fail(std::string(what) + " = " + number(h) +
         " s: must be finite, > 0 and <= " + number(kMaxStep) + " s");
  }
}

void memory(double bytes, const char* what) {
  if (!(bytes <= kMaxAllocationBytes)) {
    const double gib = 1024.0 * 1024.0 * 1024.0;
    fail(std::string(what) + " would take " + number(bytes / gib) + " GiB, above the limit of " +
         number(kMaxAllocationBytes / gib) + " GiB");
  }
}

void interval(double h, const char* what) {
  if (!(std::isfinite(h) && h >= 0.0)) {
    fail(std::string(what) + " = " + number(h) + " s: must be finite and >= 0");
  }
}

void finite(double x, const char* what) {
  if (!std::isfinite(x)) fail(std::string(what) + " = " + number(x) + ": must be finite");
}

void size(Eigen::Index got, Eigen::Index expected, const char* what) {
  if (got != expected) {
    fail(std::string(what) + " has " + std::to_string(got) + " entries, expected " +
         std::to_string(expected));
  }
}

void finiteVector(const VectorCRef& x, Eigen::Index expected, const char* what) {
  size(x.size(), expected, what);
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x[i])) {
      fail(std::string(what) + "[" + std::to_string(i) + "] = " + number(x[i]) +
           ": must be finite");
    }
  }
}

void rows(Eigen::Index got, Eigen::Index nv, const char* what) {
  if (got != nv) {
    fail(std::string(what) + " has " + std::to_string(got) + " rows, expected one per joint (" +
         std::to_string(nv) + ")");
  }
}

void estimateRows(Eigen::Index theta_FS_rows, Eigen::Index theta_FD_rows, Eigen::Index nv,
                  const char* what) {
  if (theta_FS_rows != nv || theta_FD_rows != nv) {
    fail(std::string(what) + ": theta_FS has " + std::to_string(theta_FS_rows) +
         " rows and theta_FD " + std::to_string(theta_FD_rows) + ", expected one per joint (" +
         std::to_string(nv) + ")");
  }
}

}  // namespace apfc::check
