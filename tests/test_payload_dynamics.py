"""Payload-separated dynamics, docs/method.md §1 eq. (4) and §4 eqs. (15)-(16).

Every expectation is computed here with pinocchio's Python API, independently of apfc:
- the augmented model = the arm with a body (m, I*eye(3) about its COM) appended at the
  payload point, built with `Model.appendBodyToJoint`;
- Jacobians of the payload point / frame with `computeFrameJacobian` (LOCAL_WORLD_ALIGNED)
  and their time derivatives with `getFrameJacobianTimeVariation`;
- H by `crba`, D by `computeGeneralizedGravity`, C q' by `rnea(q, v, 0) - D`.
"""

import numpy as np
import pinocchio as pin
import pytest

import apfc

DRAWS = range(3)  # independent random draws (state, payload) per robot
PARTS = ("R", "m", "I")


# --------------------------------------------------------------------------- helpers


def assert_close(actual, expected, rel=1e-10):
    """|actual - expected| <= rel * max(1, max|expected|), element-wise."""
    expected = np.asarray(expected, dtype=float)
    atol = rel * max(1.0, float(np.max(np.abs(expected), initial=0.0)))
    np.testing.assert_allclose(np.asarray(actual, dtype=float), expected, rtol=0.0, atol=atol)


def sym(M):
    """crba fills the upper triangle only: mirror it."""
    return np.triu(M) + np.triu(M, 1).T


def draw_payload(rng):
    m = rng.uniform(0.5, 3.0)
    inertia = rng.uniform(1e-3, 5e-2)
    offset = rng.uniform(-0.15, 0.15, size=3)
    return m, inertia, offset


def with_offset(robot, offset):
    """The same arm and payload frame, with another payload offset."""
    return apfc.Robot.from_pinocchio(robot.pinocchio_model(), robot.payload_frame, offset)


def payload_point(model, frame_name, offset):
    """(parent joint, placement of the payload COM in the parent joint frame)."""
    frame = model.frames[model.getFrameId(frame_name)]
    placement = frame.placement * pin.SE3(np.eye(3), np.asarray(offset, dtype=float))
    return frame.parentJoint, placement


def augmented_model(model, frame_name, offset, m, inertia):
    """The arm with the payload (m, inertia*eye(3) about its COM) rigidly appended."""
    aug = pin.Model(model)
    joint, placement = payload_point(model, frame_name, offset)
    c = placement.translation  # == frame.placement.act(offset)
    aug.appendBodyToJoint(joint, pin.Inertia(m, c, inertia * np.eye(3)), pin.SE3.Identity())
    return aug


class Reference:
    """Pinocchio-only reference quantities of the arm and its payload point."""

    def __init__(self, model, frame_name, offset):
        self.model = pin.Model(model)
        joint, placement = payload_point(model, frame_name, offset)
        parent = model.getFrameId(frame_name)
        self.fid = self.model.addFrame(
            pin.Frame("apfc_test_payload_com", joint, parent, placement, pin.FrameType.OP_FRAME)
        )
        self.data = self.model.createData()
        self.g0 = np.array(model.gravity.linear)

    def H(self, q):
        return sym(pin.crba(self.model, self.data, q))

    def D(self, q):
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def Cv(self, q, v):
        return pin.rnea(self.model, self.data, q, v, np.zeros(self.model.nv)) - self.D(q)

    def C(self, q, v):
        return pin.computeCoriolisMatrix(self.model, self.data, q, v).copy()

    def jacobians(self, q):
        """(Jv, Jw): world linear Jacobian of the payload COM, world angular Jacobian."""
        J = pin.computeFrameJacobian(self.model, self.data, q, self.fid, pin.LOCAL_WORLD_ALIGNED)
        return J[:3].copy(), J[3:].copy()

    def jacobian_rates(self, q, v):
        """(Jv', Jw') along the motion (q, v)."""
        pin.computeJointJacobiansTimeVariation(self.model, self.data, q, v)
        pin.updateFramePlacements(self.model, self.data)
        dJ = pin.getFrameJacobianTimeVariation(
            self.model, self.data, self.fid, pin.LOCAL_WORLD_ALIGNED
        )
        return dJ[:3].copy(), dJ[3:].copy()


def split_H(t, part):
    return {"R": t.H_R, "m": t.H_m, "I": t.H_I}[part]


def split_C(t, part):
    return {"R": t.C_R, "m": t.C_m, "I": t.C_I}[part]


# --------------------------------------------------------------------------- tests


@pytest.mark.parametrize("draw", DRAWS)
def test_augmented_model_equals_split_terms(robot, rng, draw_state, draw):
    """docs/method.md (4): appending (m, I) at p gives H_R + m H_m + I H_I, D_R + m D_m and
    C q' = (C_R + m C_m + I C_I) q' exactly (~1e-12)."""
    m, inertia, offset = draw_payload(rng)
    r = with_offset(robot, offset)
    aug = Reference(augmented_model(r.pinocchio_model(), r.payload_frame, offset, m, inertia),
                    r.payload_frame, offset)
    q, v, _ = draw_state(aug.model)
    t = r.terms(q, v)

    assert_close(t.H_R + m * t.H_m + inertia * t.H_I, aug.H(q))
    assert_close(t.D_R + m * t.D_m, aug.D(q))
    assert_close((t.C_R + m * t.C_m + inertia * t.C_I) @ v, aug.Cv(q, v))


@pytest.mark.parametrize("draw", DRAWS)
def test_arm_terms_match_pinocchio(robot, draw_state, draw):
    """H_R, D_R and C_R q' are the arm's own terms (model without payload)."""
    ref = Reference(robot.pinocchio_model(), robot.payload_frame, robot.payload_offset)
    q, v, _ = draw_state(ref.model)
    t = robot.terms(q, v)

    assert_close(t.H_R, ref.H(q))
    assert_close(t.D_R, ref.D(q))
    assert_close(t.C_R @ v, ref.Cv(q, v))


@pytest.mark.parametrize("draw", DRAWS)
def test_payload_terms_match_jacobians(robot, rng, draw_state, draw):
    """docs/method.md §1: H_m = Jv^T Jv, C_m = Jv^T Jv', D_m = -Jv^T g0, H_I = Jw^T Jw,
    C_I = Jw^T Jw' (C_m, C_I are fully specified matrices, not only C q')."""
    _, _, offset = draw_payload(rng)
    r = with_offset(robot, offset)
    ref = Reference(r.pinocchio_model(), r.payload_frame, offset)
    q, v, _ = draw_state(ref.model)
    Jv, Jw = ref.jacobians(q)
    dJv, dJw = ref.jacobian_rates(q, v)
    t = r.terms(q, v)

    assert_close(t.H_m, Jv.T @ Jv)
    assert_close(t.C_m, Jv.T @ dJv)
    assert_close(t.D_m, -Jv.T @ ref.g0)
    assert_close(t.H_I, Jw.T @ Jw)
    assert_close(t.C_I, Jw.T @ dJw)


@pytest.mark.parametrize("draw", DRAWS)
def test_regressors_with_actual_motion_equal_rnea_of_augmented_model(robot, rng, draw_state, draw):
    """Y_R + m Y_m + I Y_I with vr = v, ar = a is the inverse dynamics of arm + payload."""
    m, inertia, offset = draw_payload(rng)
    r = with_offset(robot, offset)
    aug = augmented_model(r.pinocchio_model(), r.payload_frame, offset, m, inertia)
    q, v, a = draw_state(aug)
    Y_R, Y_m, Y_I = r.regressors(q, v, v, a)

    assert_close(Y_R + m * Y_m + inertia * Y_I, pin.rnea(aug, aug.createData(), q, v, a))


@pytest.mark.parametrize("draw", DRAWS)
def test_regressors_consistent_with_terms(robot, rng, draw_state, draw):
    """docs/method.md (15)-(16) for vr != v: Y_R = H_R ar + C_R vr + D_R, Y_m = H_m ar + C_m vr + D_m,
    Y_I = H_I ar + C_I vr, with the matrices from robot.terms(q, v)."""
    _, _, offset = draw_payload(rng)
    r = with_offset(robot, offset)
    q, v, _ = draw_state(r.pinocchio_model())
    vr, ar = rng.normal(size=r.nv), rng.normal(size=r.nv)
    t = r.terms(q, v)
    Y_R, Y_m, Y_I = r.regressors(q, v, vr, ar)

    assert_close(Y_R, t.H_R @ ar + t.C_R @ vr + t.D_R)
    assert_close(Y_m, t.H_m @ ar + t.C_m @ vr + t.D_m)
    assert_close(Y_I, t.H_I @ ar + t.C_I @ vr)


@pytest.mark.parametrize("draw", DRAWS)
def test_regressors_match_pinocchio_for_reference_motion(robot, rng, draw_state, draw):
    """vr != v: Y_R = crba ar + computeCoriolisMatrix(q, v) vr + gravity, and
    Y_m, Y_I from the payload Jacobians (Jv' and Jw' along the actual motion v).

    Note: C_R vr for vr != v depends on the factorization of C_R; this pins C_R to
    pinocchio's (Christoffel-consistent) computeCoriolisMatrix.
    """
    _, _, offset = draw_payload(rng)
    r = with_offset(robot, offset)
    ref = Reference(r.pinocchio_model(), r.payload_frame, offset)
    q, v, _ = draw_state(ref.model)
    vr, ar = rng.normal(size=r.nv), rng.normal(size=r.nv)
    Jv, Jw = ref.jacobians(q)
    dJv, dJw = ref.jacobian_rates(q, v)
    Y_R, Y_m, Y_I = r.regressors(q, v, vr, ar)

    assert_close(Y_R, ref.C(q, v) @ vr + ref.H(q) @ ar + ref.D(q))
    assert_close(Y_m, Jv.T @ (Jv @ ar + dJv @ vr - ref.g0))
    assert_close(Y_I, Jw.T @ (Jw @ ar + dJw @ vr))


@pytest.mark.parametrize("part", PARTS)
@pytest.mark.parametrize("draw", range(2))
def test_H_dot_equals_C_plus_C_transpose(robot, rng, draw_state, part, draw):
    """P.2 per part: H_x' = C_x + C_x^T, H_x' by central differences along
    q(t) = q0 (+) (v t + a t^2 / 2)."""
    _, _, offset = draw_payload(rng)
    r = with_offset(robot, offset)
    model = r.pinocchio_model()
    q0, v, a = draw_state(model)
    h = 1e-6

    def H_at(t):
        return split_H(r.terms(pin.integrate(model, q0, v * t + a * t**2 / 2), v), part)

    H_dot = (H_at(h) - H_at(-h)) / (2 * h)
    C = split_C(r.terms(q0, v), part)
    assert_close(C + C.T, H_dot, rel=1e-6)


@pytest.mark.parametrize("draw", DRAWS)
def test_inertia_matrices_positive_definite(robot, rng, draw_state, draw):
    """P.1: H_R and H = H_R + m H_m + I H_I are symmetric positive definite;
    H_m and H_I are Gram matrices (symmetric, positive semi-definite)."""
    m, inertia, offset = draw_payload(rng)
    r = with_offset(robot, offset)
    q, v, _ = draw_state(r.pinocchio_model())
    t = r.terms(q, v)
    H = t.H_R + m * t.H_m + inertia * t.H_I
    scale = max(1.0, np.abs(H).max())

    for M in (t.H_R, t.H_m, t.H_I, H):
        assert_close(M, M.T, rel=1e-12)
    assert np.linalg.eigvalsh(t.H_R).min() > 0
    assert np.linalg.eigvalsh(H).min() > 0
    assert np.linalg.eigvalsh(t.H_m).min() > -1e-12 * scale
    assert np.linalg.eigvalsh(t.H_I).min() > -1e-12 * scale


@pytest.mark.parametrize("robot", ["scara"], indirect=True)
def test_scara_rotational_payload_terms(robot, draw_state):
    """SCARA: Jw is constant (all rotation axes vertical), so C_I = 0 and H_I is the
    same at every configuration -- the case where the paper may omit C_I."""
    model = robot.pinocchio_model()
    states = [draw_state(model)[:2] for _ in range(4)]
    terms = [robot.terms(q, v) for q, v in states]
    for (_, v), t in zip(states, terms):
        assert np.linalg.norm(v) > 1e-3
        np.testing.assert_allclose(t.C_I, 0.0, atol=1e-12)
        assert_close(t.H_I, terms[0].H_I, rel=1e-12)
    # and H_I is not trivially zero: the revolute joints turn the payload
    assert np.abs(terms[0].H_I).max() > 0.5


@pytest.mark.parametrize("robot", ["panda", "ur5"], indirect=True)
def test_general_arm_has_nonzero_C_I(robot, rng, draw_state):
    """Panda / UR5: C_I != 0 at a random state with v != 0 (the paper's omission)."""
    q, v, _ = draw_state(robot.pinocchio_model())
    assert np.linalg.norm(v) > 1e-3
    t = robot.terms(q, v)
    assert np.linalg.norm(t.C_I) > 1e-3
    assert np.linalg.norm(t.C_I @ v) > 1e-3


def test_terms_do_not_depend_on_payload_values_but_H_m_follows_offset(robot, rng, draw_state):
    """Terms are per unit mass / inertia: with two payload offsets, the arm terms and
    the rotational terms are identical, while H_m, C_m, D_m follow the offset point as
    Jv(p) = Jv(frame) - [R p]x Jw predicts."""
    offsets = [rng.uniform(-0.15, 0.15, size=3) for _ in range(2)]
    robots = [with_offset(robot, p) for p in offsets]
    model = robot.pinocchio_model()
    q, v, _ = draw_state(model)
    terms = [r.terms(q, v) for r in robots]

    for name in ("H_R", "C_R", "D_R", "H_I", "C_I"):
        assert_close(getattr(terms[1], name), getattr(terms[0], name), rel=1e-12)

    # frame origin Jacobians and rotation, from pinocchio
    ref0 = Reference(model, robot.payload_frame, np.zeros(3))
    Jv0, Jw = ref0.jacobians(q)
    pin.framesForwardKinematics(ref0.model, ref0.data, q)
    R = ref0.data.oMf[ref0.fid].rotation
    for p, t in zip(offsets, terms):
        Jv = Jv0 - pin.skew(R @ p) @ Jw
        assert_close(t.H_m, Jv.T @ Jv)
        assert_close(t.D_m, -Jv.T @ np.array(model.gravity.linear))
    assert np.abs(terms[1].H_m - terms[0].H_m).max() > 1e-6


def test_gravity_of_pinocchio_model_is_used(robot, rng, draw_state):
    """from_pinocchio uses model.gravity: D_R and D_m = -Jv^T g0 follow a changed g0."""
    model = robot.pinocchio_model()
    g0 = rng.normal(size=3) * 5.0
    model.gravity = pin.Motion(g0, np.zeros(3))
    _, _, offset = draw_payload(rng)
    r = apfc.Robot.from_pinocchio(model, robot.payload_frame, offset)
    ref = Reference(model, robot.payload_frame, offset)
    q, v, _ = draw_state(model)
    t = r.terms(q, v)
    Jv, _ = ref.jacobians(q)

    assert_close(t.D_R, ref.D(q))
    assert_close(t.D_m, -Jv.T @ g0)
