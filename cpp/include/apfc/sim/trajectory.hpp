// The paper-style back-and-forth reference (docs/method.md §8), the same profile as
// apfc.trajectory.back_and_forth in Python, for C++ programs that embed the core.
#pragma once

#include "apfc/sim/simulation.hpp"

namespace apfc {

// Every joint goes from start[i] to start[i] + amplitude[i] in [0, T/2] and back in
// [T/2, T], T = duration: a raised-cosine acceleration phase of accel_fraction * T/2, a
// cruise, and the mirrored deceleration, in both directions. Samples t_k = k dt,
// k = 0..T/dt (dt must divide T). Throws apfc::InvalidArgument for mismatched sizes,
// non-finite values, duration or dt <= 0, dt not dividing T, accel_fraction outside (0, 0.5].
ReferenceSamples backAndForth(const VectorCRef& start, const VectorCRef& amplitude, double duration,
                              double dt, double accel_fraction = 0.25);

}  // namespace apfc
