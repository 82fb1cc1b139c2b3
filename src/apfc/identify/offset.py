"""The payload with its centre of mass unknown (docs/method.md §11, (20b);
docs/identification.md, "The payload offset").

The payload is a point of mass m at the offset c (in the payload frame) with an isotropic
inertia I about it: the body whose dynamics (4) splits into m Y_m + I Y_I at a KNOWN c. With
c unknown, the payload's torque is linear in its ten dynamic parameters in the parent
joint's frame,

    tau_payload = Y_body(q, q', q'') pi(m, c, I)                                  (20b)
    pi = (m, m c_j, I E + m (|c_j|^2 E - c_j c_j^T))      c_j = P c  (P: the frame's placement)

with Y_body the ten columns of that joint's body in pinocchio's joint-torque regressor
(`computeJointTorqueRegressor`, rnea's regressor: gravity included). (m, c, I) is the
nonlinear least squares of (20b) over the fit's dynamic rows, with the friction found by
the joint fit removed and the rows' weights of that fit; its standard errors are
sqrt(diag((J^T J)^-1)) of the weighted Jacobian (inf for a direction of c the motion does
not excite: the SCARA's vertical offset, which no rotation about a horizontal axis sees).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio
from scipy.optimize import least_squares

from apfc.identify import stribeck

REACH = 2.0  # m: the offset is sought within this of its start

@dataclass
class PayloadWithOffset:
    mass: float
    offset: np.ndarray        # in the payload frame, m
    inertia: float
    mass_error: float
    offset_error: np.ndarray
    inertia_error: float
    rows: int


class BodyRegressor:
    """Y_body of (20b) for the robot's payload body: the ten columns of the payload frame's
    parent joint in pinocchio's joint-torque regressor, and pi(m, c, I)."""

    def __init__(self, robot):
        self.model = robot.pinocchio_model()
        self.data = self.model.createData()
        frame = self.model.frames[self.model.getFrameId(robot.payload_frame)]
        self.placement = frame.placement
        self.columns = slice(10 * (frame.parentJoint - 1), 10 * frame.parentJoint)

    def rows(self, q, v, a) -> np.ndarray:
        """(nv, 10) at one state."""
        full = pinocchio.computeJointTorqueRegressor(self.model, self.data, q, v, a)
        return np.array(full[:, self.columns])

    def parameters(self, mass, offset, inertia) -> np.ndarray:
        """pi(m, c, I) of (20b) in pinocchio's order (m, m c, Ixx, Ixy, Iyy, Ixz, Iyz, Izz):
        the inertia about the joint's origin by the parallel-axis theorem (written out, so
        that it holds for any trial value the solver takes; pinocchio.Inertia refuses a
        non-positive one)."""
        c = self.placement.act(np.asarray(offset, dtype=float))
        about_origin = inertia * np.eye(3) + mass * (c @ c * np.eye(3) - np.outer(c, c))
        return np.array([mass, *(mass * c), about_origin[0, 0], about_origin[0, 1],
                         about_origin[1, 1], about_origin[0, 2], about_origin[1, 2],
                         about_origin[2, 2]])


def fit(body: BodyRegressor, Y: np.ndarray, target: np.ndarray, weights: np.ndarray,
        start: tuple[float, np.ndarray, float]) -> PayloadWithOffset:
    """(m, c, I) minimising |W (Y pi(m, c, I) - target)|^2 from `start`, with Y the rows of
    Y_body (one per dynamic row: that joint's row at that sample) and target the torque
    with the arm's model (Y_R) and the friction removed."""
    w = np.asarray(weights, dtype=float)
    A = Y * w[:, None]
    b = np.asarray(target, dtype=float) * w
    x0 = np.array([start[0], *start[1], start[2]], dtype=float)
    scale = np.array([max(abs(x0[0]), 1e-3), 0.1, 0.1, 0.1, max(abs(x0[4]), 1e-4)])

    def parameters(x):
        p = x * scale
        return body.parameters(p[0], p[1:4], p[4])

    def jacobian_of_parameters(x):
        step = 1e-6
        return np.column_stack([(parameters(x + step * e) - parameters(x - step * e))
                                / (2 * step) for e in np.eye(5)])

    # m, I >= 0 and c within REACH of the start: a direction the motion does not see (the
    # SCARA's vertical offset) would otherwise wander off without bound
    lower = np.array([0.0, *(x0[1:4] - REACH), 0.0]) / scale
    upper = np.array([np.inf, *(x0[1:4] + REACH), np.inf]) / scale
    result = least_squares(lambda x: A @ parameters(x) - b, np.clip(x0 / scale, lower, upper),
                           jac=lambda x: A @ jacobian_of_parameters(x), bounds=(lower, upper),
                           x_scale="jac", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=200)
    p = result.x * scale
    covariance, determined = stribeck.covariance_of(result.jac / scale)
    errors = np.sqrt(np.maximum(np.diag(covariance), 0.0))
    errors[~determined] = np.inf
    p[~determined] = x0[~determined]  # what the motion does not see stays the start's
    return PayloadWithOffset(mass=float(p[0]), offset=p[1:4].copy(), inertia=float(p[4]),
                             mass_error=float(errors[0]), offset_error=errors[1:4].copy(),
                             inertia_error=float(errors[4]), rows=len(b))
