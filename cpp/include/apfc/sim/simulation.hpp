// The closed loop: a controller sampled at the control period with zero-order hold,
// driving the plant over substeps. One call runs a whole experiment and fills
// preallocated logs; nothing is allocated inside the loop.
#pragma once

#include <stdexcept>
#include <string>

#include "apfc/control/adaptive_controller.hpp"
#include "apfc/control/controller.hpp"
#include "apfc/sim/plant.hpp"

namespace apfc {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// The reference sampled at the control instants t_k = k dt, one row per instant.
struct ReferenceSamples {
  RowMatrix q, v, a;
};

// One row per control instant t_k. q, v, tau_F, z are the plant state at t_k; tau is the
// torque held over [t_k, t_k+1); S is the controller's sliding variable at t_k; V the
// Lyapunov function (19) at t_k when a truth is given (else 0); estimates the controller's
// adapted parameters at t_k, before that step's update.
struct SimulationLog {
  Vector t, V;
  RowMatrix q, v, q_d, tau, tau_F, S, estimates;
  void resize(Eigen::Index samples, int nv, int num_estimates);
};

struct SimulationSettings {
  double control_period = 1e-3;
  int substeps = 10;              // plant steps per control period
  double runaway_speed = 1e3;     // |q'| above this (rad/s or m/s) counts as divergence
};

// Thrown when the plant state stops being finite or runs away. The message names the
// time and the joint.
class SimulationDiverged : public std::runtime_error {
 public:
  SimulationDiverged(const std::string& what, double time, int joint)
      : std::runtime_error(what), time_(time), joint_(joint) {}
  double time() const { return time_; }
  int joint() const { return joint_; }

 private:
  double time_;
  int joint_;
};

// Runs from the plant's current state. `truth` (optional) gives the true parameters for
// V; the controller must then be an AdaptiveController for the parameter part.
// Throws std::invalid_argument for inconsistent sizes, SimulationDiverged on divergence.
void runClosedLoop(Plant& plant, Controller& controller, const ReferenceSamples& reference,
                   const SimulationSettings& settings, SimulationLog& log,
                   const AdaptiveEstimates* truth = nullptr);

}  // namespace apfc
