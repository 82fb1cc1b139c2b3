"""MuJoCo as the plant: `build_plant` writes the arm with its true payload as MJCF
(apfc.simulation.mujoco_model) and hands it to the C++ plant `_core.MujocoPlant`
(cpp/include/apfc/sim/mujoco_plant.hpp), which steps MuJoCo through its C API with LuGre
friction on every joint. It is a `_core.Plant`: `_core.run_closed_loop` drives it as it
drives the Pinocchio plant, with nothing in Python per substep.

The friction step is the Pinocchio plant's, done by MuJoCo: before each step, for every
joint, (c0, c1) = LuGre linearization makes the end-of-step friction torque affine,
tau_F = c0 + c1 v1. With `dof_damping = c1`, `qfrc_applied = tau - c0` and the
`implicitfast` integrator, MuJoCo solves

    (M + h diag(c1)) v1 = M v + h (tau - bias - c0),

the Pinocchio plant's implicit friction step (its passive damping force -c1 v is evaluated
at the start velocity, and the implicit correction (M + hD)^-1 turns it into -c1 v1). Then z
advances with MuJoCo's new qvel; positions follow q1 = q + h v1 in both plants. Only the
rigid-body algorithms (CRB, RNE, LDL) differ: MuJoCo's own. tests/test_mujoco_plant.py
checks one step against the Pinocchio plant to round-off, the closed loop, and the time
discretization against MuJoCo's RK4.

With `method = "rosenbrock2"` the plant takes instead the second-order step both plants
share (cpp/include/apfc/sim/plant_step.hpp, docs/method.md §2.1) on MuJoCo's mass matrix
and bias force; tests/test_plant_step.py checks it against the Pinocchio plant's.

A divergence of the MuJoCo plant is `apfc.SimulationDiverged`, as on the Pinocchio plant:
MuJoCo's automatic reset on a bad state is off, and the plant leaves NaN in the velocity of
the joint MuJoCo flagged, which the core loop reports.
"""

from __future__ import annotations

from apfc import _core
from apfc.simulation import mujoco_model as mm
def build_plant(robot, mass: float, inertia: float, friction, step: float, *,
                armature=None, method: str = "semi_implicit_euler") -> _core.MujocoPlant:
    """The arm of `robot` with the true payload (mass, inertia at `robot.payload_offset`),
    LuGre friction (`friction`: one `LuGreCore` per joint, or [] for none) and the joints'
    armature (default: the robot's pinocchio model's), stepped by MuJoCo at `step` with the
    plant step `method` (docs/method.md §2, §2.1). ValueError on bad input."""
    xml = mm.build_mjcf(robot, mass, inertia, timestep=step, armature=armature)
    return _core.MujocoPlant(xml, list(robot.joint_names), list(friction), float(step),
                             mm.PAYLOAD_BODY, method)


__all__ = ["build_plant"]
