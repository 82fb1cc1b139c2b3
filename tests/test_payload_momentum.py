"""The composite filter's O(n) momentum pass (cpp/include/apfc/model/payload_momentum.hpp,
docs/method.md §9.3): the columns x = R, m, I of H_x q' and D_x - C_x^T q' without forming a
matrix.

The expectations come from pinocchio's Python API, independently of apfc: the arm with the
payload appended as a body (Model.appendBodyToJoint), whose crba gives H, whose
computeCoriolisMatrix gives C and computeGeneralizedGravity D. Any C with H' = C + C^T has
the same C^T q' = H' q' - C q', so the split's C_m = Jv^T Jv', C_I = Jw^T Jw' and
pinocchio's own factorization agree on it. The split's own matrices (robot.terms) are a
second expectation, column by column.
"""

import numpy as np
import pinocchio as pin
import pytest

from test_payload_dynamics import assert_close, augmented_model, draw_payload, sym, with_offset


@pytest.mark.parametrize("draw", range(3))
def test_momentum_pass_is_the_appended_payload(robot, rng, draw_state, draw):
    m, inertia, offset = draw_payload(rng)
    r = with_offset(robot, offset)
    model = augmented_model(r.pinocchio_model(), r.payload_frame, offset, m, inertia)
    data = model.createData()
    q, v, _ = draw_state(model)
    momentum, bias = r.core.momentum(q, v)

    H = sym(pin.crba(model, data, q))
    C = pin.computeCoriolisMatrix(model, data, q, v).copy()
    D = pin.computeGeneralizedGravity(model, data, q).copy()
    assert_close(momentum @ [1.0, m, inertia], H @ v)
    assert_close(bias @ [1.0, m, inertia], D - C.T @ v)


@pytest.mark.parametrize("draw", range(3))
def test_momentum_pass_equals_the_split_matrices(robot, draw_state, draw):
    q, v, _ = draw_state(robot.pinocchio_model())
    t = robot.terms(q, v)
    momentum, bias = robot.core.momentum(q, v)
    for column, (H, C, D) in enumerate([(t.H_R, t.C_R, t.D_R), (t.H_m, t.C_m, t.D_m),
                                        (t.H_I, t.C_I, np.zeros(robot.nv))]):
        assert_close(momentum[:, column], H @ v)
        assert_close(bias[:, column], D - C.T @ v)


def test_momentum_pass_with_rotor_inertia(draw_state):
    """The rotors' diag(armature) is in H_R q' (as in crba), not in C_R."""
    import apfc

    arm = apfc.robots.load("scara")
    model = arm.pinocchio_model()
    model.armature = np.array([0.32, 0.075, 3.9, 0.004])
    robot = apfc.Robot.from_pinocchio(model, arm.payload_frame, arm.payload_offset)
    q, v, _ = draw_state(model)
    data = model.createData()
    momentum, bias = robot.core.momentum(q, v)
    assert_close(momentum[:, 0], sym(pin.crba(model, data, q)) @ v)
    assert_close(bias[:, 0], pin.computeGeneralizedGravity(model, data, q)
                 - pin.computeCoriolisMatrix(model, data, q, v).T @ v)
