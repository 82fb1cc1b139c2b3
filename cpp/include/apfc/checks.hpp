// The argument checks at the core's entry points (docs/cpp.md, "Errors"), one line each at
// the top of a public constructor or function. Every check throws apfc::InvalidArgument,
// whose one-line message names the argument, its value and the rule it breaks; the
// bindings raise it as apfc.errors.CoreInputError (a ValueError).
//
// The checks run where data enters (constructors, setters, whole-run functions, the
// bindings): the per-step functions of a real-time loop (Controller::step, Plant::substep)
// never throw; Controller::step reports a bad sample through its StepStatus instead.
#pragma once

#include <stdexcept>
#include <string>

#include "apfc/types.hpp"

namespace apfc {

// Bad input to the core. A std::invalid_argument, so code that catches that still works.
class InvalidArgument : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// The longest step (a plant substep, a control period, a LuGre step h) the core accepts,
// in seconds. No arm is controlled or simulated at steps of seconds; far above it the
// products h * stiffness of the implicit friction step overflow (h = 1e308 gave inf).
inline constexpr double kMaxStep = 1.0;
// The largest |entry| of a state or reference sample (rad, m, rad/s, m/s, rad/s^2, m/s^2)
// that Controller::step computes with; beyond it the step returns
// StepStatus::kInputOutOfRange and changes nothing. The laws are of degree 2 in the
// velocities (Coriolis terms, the regressors' v vr), so 1e9 keeps every product below
// 1e27 with unit gains: one wild sample cannot overflow the estimates (v = 1e308 left them
// NaN for good).
inline constexpr double kMaxStepInput = 1e9;
// The most joints (velocity coordinates) a core object is sized for: it bounds the n^2
// workspaces (and the least-squares law's (2 + 8 n)^2 gain) at a few hundred MB.
inline constexpr int kMaxJoints = 1000;
// The most memory one allocation made from arguments may take (a reference's samples, a
// run's logs), in bytes: 4 GiB. Above it the core says how much it would take, where an
// allocation would fail (MemoryError) or take the machine's memory.
inline constexpr double kMaxAllocationBytes = 4.0 * 1024.0 * 1024.0 * 1024.0;

namespace check {

// Throws InvalidArgument with `message` (out of line: the checks stay small inline).
[[noreturn]] void fail(const std::string& message);
// Formats a double as the shortest text that reads back as it (1e+308, nan, -inf).
std::string number(double x);

// A joint count nv: 1 <= nv <= kMaxJoints (0 too when allow_zero, for "no joints yet").
void jointCount(long long nv, const char* what, bool allow_zero = false);
// A robot whose configuration has one entry per velocity coordinate (nq == nv): the
// controllers take q of nv entries (a continuous or free joint made them read past q).
void euclidean(int nq, int nv, const char* what);
// A count of samples, rows, periods...: 0 <= n <= max.
void count(long long n, const char* what, long long max);
// A step or period h in seconds: finite, > 0 and <= kMaxStep.
void step(double h, const char* what);
// `bytes` (a double: no overflow) at most kMaxAllocationBytes; `what` says what it is for
// and how to make it smaller.
void memory(double bytes, const char* what);
// A time interval in seconds: finite and >= 0 (LuGre's exact step holds for any length).
void interval(double h, const char* what);
// A finite number (a model parameter, a time, a state entry).
void finite(double x, const char* what);
// A vector of `expected` entries.
void size(Eigen::Index got, Eigen::Index expected, const char* what);
// A vector of `expected` entries, all finite.
void finiteVector(const VectorCRef& x, Eigen::Index expected, const char* what);
// An estimates block (theta_FS, theta_FD): one row per joint.
void rows(Eigen::Index got, Eigen::Index nv, const char* what);
// Adapted parameters (theta_FS rows, theta_FD rows) against nv; `what` names them
// ("truth", "initial estimates"). Allocates nothing unless it throws.
void estimateRows(Eigen::Index theta_FS_rows, Eigen::Index theta_FD_rows, Eigen::Index nv,
                  const char* what);

}  // namespace check

}  // namespace apfc
