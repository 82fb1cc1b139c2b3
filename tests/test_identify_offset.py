"""The payload with its centre of mass unknown (apfc.identify.offset, docs/method.md (20b)):
its body regressor against pinocchio's rnea of the arm with the payload appended, its fit
against exact synthetic rows, and `apfc identify --fit-offset` on a noise-free log whose
payload sits at another offset than the scenario says."""

import numpy as np
import pinocchio
import pytest

from apfc import Scenario
from apfc.identify import identify
from apfc.identify import offset
from apfc.robot import Robot
from apfc.scenario.shipped import PANDA, PAPER_SCARA


@pytest.fixture(scope="module")
def panda():
    return Scenario.from_toml(PANDA).robot_model()


def _state(model, rng):
    return (pinocchio.randomConfiguration(model), rng.normal(size=model.nv),
            rng.normal(size=model.nv))


def test_body_regressor_is_the_payload_part_of_rnea(panda):
    """Y_body pi(m, c, I) is rnea of the arm with a payload body (m, c, I) appended
    (Robot.augmented_model, pinocchio's own appendBodyToJoint) minus rnea without it, at
    another offset than the robot's; and at the robot's offset it is m Y_m + I Y_I (4)."""
    rng = np.random.default_rng(2)
    body = offset.BodyRegressor(panda)
    m, c, I = 1.7, np.array([0.05, -0.03, 0.08]), 0.02
    moved = Robot.from_pinocchio(panda.pinocchio_model(), panda.payload_frame, c)
    with_payload = moved.augmented_model(m, I)
    plain = panda.pinocchio_model()
    for _ in range(5):
        q, v, a = _state(plain, rng)
        expected = (pinocchio.rnea(with_payload, with_payload.createData(), q, v, a)
                    - pinocchio.rnea(plain, plain.createData(), q, v, a))
        np.testing.assert_allclose(body.rows(q, v, a) @ body.parameters(m, c, I), expected,
                                   rtol=1e-9, atol=1e-9)
        Y = panda.regressors(q, v, v, a)
        np.testing.assert_allclose(
            body.rows(q, v, a) @ body.parameters(m, panda.payload_offset, I),
            m * Y.Y_m + I * Y.Y_I, rtol=1e-9, atol=1e-9)


def test_offset_fit_recovers_mass_offset_and_inertia(panda):
    """Exact rows at random states: (m, c, I) to 1e-6 from a start with the offset at 0 and
    m, I 20 % off; the standard errors are finite."""
    rng = np.random.default_rng(5)
    body = offset.BodyRegressor(panda)
    m, c, I = 2.5, np.array([0.03, 0.05, -0.02]), 0.05
    rows, target = [], []
    for _ in range(60):
        B = body.rows(*_state(body.model, rng))
        rows.append(B)
        target.append(B @ body.parameters(m, c, I))
    fit = offset.fit(body, np.vstack(rows), np.concatenate(target), np.ones(60 * 7),
                     (2.0, np.zeros(3), 0.04))
    assert fit.mass == pytest.approx(m, rel=1e-6)
    np.testing.assert_allclose(fit.offset, c, atol=1e-6)
    assert fit.inertia == pytest.approx(I, rel=1e-6)
    assert np.all(np.isfinite([fit.mass_error, fit.inertia_error, *fit.offset_error]))


def _scara_log_with_offset(scenario, true_offset, mass=2.34, inertia=0.0243):
    """The SCARA's excitation with the exact torque of a payload at `true_offset` (noise
    free, every 2nd control sample, the effort sampled): the scenario's robot says (0, 0, 0)."""
    from test_identify import _synthetic_log

    model = scenario.robot_model()
    moved = Robot.from_pinocchio(model.pinocchio_model(), model.payload_frame, true_offset)

    class Moved:  # the scenario with the moved payload, for the synthetic log's torque
        def __getattr__(self, name):
            return getattr(scenario, name)

        def robot_model(self):
            return moved

    return _synthetic_log(Moved(), stride=2, mass=mass, inertia=inertia)


TRUE_OFFSET = (0.04, -0.02, 0.03)


@pytest.fixture(scope="module")
def offset_log():
    """The paper SCARA and its noise-free log with the payload at TRUE_OFFSET, made once
    for the two tests that fit it (110,000 samples of the regressors: seconds each)."""
    scenario = Scenario.from_toml(PAPER_SCARA)
    return scenario, _scara_log_with_offset(scenario, np.array(TRUE_OFFSET))


@pytest.mark.slow
def test_identify_fits_the_offset_on_a_noise_free_log(offset_log):
    """The SCARA log of a payload 4 cm and -2 cm off the frame in x and y: fit_offset
    recovers them, m and I to 1e-6; the vertical offset, which no joint of a SCARA sees,
    has no standard error and keeps the scenario's value. Without the offset fit, I is
    more than 1 % off."""
    scenario, log = offset_log
    robot = scenario.robot_model()
    true_offset = np.array(TRUE_OFFSET)
    ident = identify(log, robot, cutoff=0, effort_held=False, fit_offset=True)
    fit = ident.payload_offset
    np.testing.assert_allclose(fit.offset[:2], true_offset[:2], atol=1e-6)
    assert fit.mass == pytest.approx(2.34, rel=1e-6)
    assert fit.inertia == pytest.approx(0.0243, rel=1e-6)
    assert np.all(np.isfinite(fit.offset_error[:2]))
    assert not np.isfinite(fit.offset_error[2])
    assert fit.offset[2] == robot.payload_offset[2]
    # the joint fit is the one at the fitted offset: its friction is exact too
    assert ident.inertia == pytest.approx(0.0243, rel=1e-6)
    np.testing.assert_allclose(ident.friction[:, :, 0],
                               [spec.Fc for spec in scenario.friction], rtol=1e-6)
    assumed = identify(log, robot, cutoff=0, effort_held=False)  # at the scenario's (0, 0, 0)
    assert abs(assumed.inertia / 0.0243 - 1) > 1e-2


@pytest.mark.slow
def test_init_takes_the_fitted_offset_on_a_round_trip(offset_log, tmp_path):
    """apfc identify --fit-offset on the noise-free SCARA log of a payload 4 cm and -2 cm
    off the frame (the truth), then apfc init --friction: the scenario written carries the
    fitted offset (x, y to 1e-6 of the truth) marked IDENTIFIED, the vertical one (which no
    joint of a SCARA sees) the identifying scenario's value marked PLACEHOLDER, and m, I at
    the fitted offset (to 1e-6). Without --fit-offset, the offset stays the PLACEHOLDER.
    The torque carries 1e-6 N m of white noise: on an exact log the vertical joint 3's rows
    fit to 1e-10 and (weighted by 1/their residual, as the command weighs them) outweigh the
    others by 1e10, below the rank threshold of the offset fit's standard errors."""
    import tomllib

    from apfc.cli import main
    from apfc.logs import JointLog, write_log

    scenario, exact = offset_log
    true_offset = np.array(TRUE_OFFSET)
    noise = 1e-6 * np.random.default_rng(8).normal(size=exact.effort.shape)
    log = write_log(tmp_path / "log.csv", JointLog(exact.joint_names, exact.t, exact.position,
                                                   exact.velocity, exact.effort + noise))
    for fit in (True, False):
        identified = tmp_path / f"identified_{fit}.toml"
        assert main(["identify", str(log), "--scenario", str(PAPER_SCARA), "--cutoff", "0",
                     "--effort-sampled", "-o", str(identified)]
                    + (["--fit-offset"] if fit else [])) == 0
        out = tmp_path / f"scara_{fit}.toml"
        assert main(["init", "--robot", "scara", "--friction", str(identified), "-o",
                     str(out)]) == 0
        written = Scenario.from_toml(out)
        line = next(x for x in out.read_text().splitlines() if x.startswith("payload_offset"))
        if not fit:
            assert list(written.robot.payload_offset) == [0.0, 0.0, 0.0]
            assert "PLACEHOLDER" in line and "IDENTIFIED" not in line
            continue
        offset = np.array(written.robot.payload_offset, dtype=float)
        np.testing.assert_allclose(offset[:2], true_offset[:2], atol=1e-6)
        assert offset[2] == scenario.robot.payload_offset[2]  # not determined: kept
        assert "IDENTIFIED" in line and "PLACEHOLDER on the axes not identified" in line
        assert written.payload.mass == pytest.approx(2.34, rel=1e-6)
        assert written.payload.inertia == pytest.approx(0.0243, rel=1e-6)
        np.testing.assert_allclose(written.robot_model().payload_offset, offset)
        document = tomllib.loads(identified.read_text())
        assert "payload_offset" in document["identification"]["identified"]


def test_init_refuses_a_malformed_fitted_offset(tmp_path, capsys):
    """An identified.toml whose [identification.payload_offset] offset is not 3 finite
    numbers: one line naming the file and the field, and nothing written."""
    from apfc.cli import main

    identified = tmp_path / "identified.toml"
    friction = "\n".join(
        f'[[friction]]\njoint = "{spec.joint}"\nsigma0 = {spec.sigma0}\nsigma1 = {spec.sigma1}\n'
        f"Fc = {list(spec.Fc)}\nFs = {list(spec.Fs)}\nvs = {list(spec.vs)}\nFv = {list(spec.Fv)}\n"
        f"v_max = {list(spec.v_max)}\n" for spec in Scenario.from_toml(PAPER_SCARA).friction)
    identified.write_text('[payload]\nmass = 2.0\ninertia = 0.02\n\n' + friction
                          + '\n[identification]\nidentified = ["mass", "inertia"]\n'
                          '[identification.payload_offset]\noffset = [0.01, nan]\n')
    out = tmp_path / "scara.toml"
    assert main(["init", "--robot", "scara", "--friction", str(identified), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "payload_offset" in err and str(identified) in err
    assert not out.exists()
