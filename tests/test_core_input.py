"""The C++ core's input checks (issue 18): every reproducer of a crash or of a silent wrong
result, as a regression test.

Each bad input must raise apfc.errors.CoreInputError (a ValueError) with a one-line
message that names the argument, leave the object it was given to as it was, and the same
call with good input must still give the independent expectation (a numpy formula or a
twin object that never saw the bad input).
"""

import numpy as np
import pinocchio as pin
import pytest

import apfc
from apfc import _core, controllers
from apfc.errors import ApfcInputError, CoreInputError

# The SCARA: its nv and a frictionless plant are all these tests need.


@pytest.fixture(scope="module")
def scara():
    return apfc.robot.builtin.load("scara")


@pytest.fixture(scope="module")
def panda():
    return apfc.robot.builtin.load("panda")


def adaptive(robot, **options):
    """A paper-style adaptive controller with unit gains (options: the modifications)."""
    return controllers.adaptive(robot, Lambda=5.0, K_S=10.0, Phi=0.05, D_FM=0.1,
                                gamma_m=2.0, gamma_I=3.0, Gamma_FS=1.5, Gamma_FD=0.5,
                                v_sw=0.05, dt=1e-3, **options)


def least_squares(robot):
    return adaptive(robot, composite=True, composite_friction=True,
                    composite_gain="least_squares", composite_forgetting=0.1)


def raises_input_error(*names):
    """pytest.raises for CoreInputError whose one-line message names each of `names`."""

    class Check:
        def __enter__(self):
            self.context = pytest.raises(CoreInputError)
            self.info = self.context.__enter__()
            return self.info

        def __exit__(self, *exc):
            handled = self.context.__exit__(*exc)
            message = str(self.info.value)
            assert "\n" not in message, message
            for name in names:
                assert name in message, (name, message)
            return handled

    return Check()


def test_core_input_error_is_an_apfc_value_error():
    assert issubclass(CoreInputError, ApfcInputError)
    assert issubclass(CoreInputError, ValueError)
    with raises_input_error("h"):
        _core.LuGreCore(1e5, 300.0, _core.DirectionalFriction(1, 2, 0.1, 0.5),
                        _core.DirectionalFriction(1, 2, 0.1, 0.5)).step_z(0.0, 0.1, -1.0)


# ------------------------------------------------- estimates' rows against nv (segfaults)

BAD_ROWS = [0, 1, 3, 5, 1000, 100000]


def v_parameters(gains, truth):
    """(19)'s estimation-error part at the initial (zero) estimates, in numpy."""
    m, I, theta_FS, theta_FD = truth
    return (m**2 / (2 * gains.gamma_m) + I**2 / (2 * gains.gamma_I)
            + 0.5 * np.sum(np.asarray(theta_FS) ** 2 / np.asarray(gains.Gamma_FS))
            + 0.5 * np.sum(np.asarray(theta_FD) ** 2 / np.asarray(gains.Gamma_FD)))


@pytest.mark.parametrize("rows", BAD_ROWS)
@pytest.mark.parametrize("law", ["gradient", "least_squares"])
def test_parameter_lyapunov_rows(scara, panda, law, rows):
    robot = panda if rows == 3 else scara  # 3 rows on a 7-joint arm read past the buffer
    c = adaptive(robot) if law == "gradient" else least_squares(robot)
    if rows == robot.nv:
        rows += 1
    with raises_input_error("truth", "theta_FS", f"{rows} rows", f"({robot.nv})"):
        c.parameter_lyapunov(1.0, 0.1, np.ones((rows, 8)), np.ones((robot.nv, 2)))
    with raises_input_error("truth", "theta_FD"):
        c.parameter_lyapunov(1.0, 0.1, np.ones((robot.nv, 8)), np.ones((rows, 2)))
    truth = (1.0, 0.1, np.full((robot.nv, 8), 0.3), np.full((robot.nv, 2), 0.2))
    if law == "gradient":
        assert c.parameter_lyapunov(*truth) == pytest.approx(v_parameters(c_gains(robot), truth),
                                                             rel=1e-12)
    else:  # at the start P = P_0, the diagonal gains: the same value
        assert c.parameter_lyapunov(*truth) == pytest.approx(v_parameters(c_gains(robot), truth),
                                                             rel=1e-9)


def c_gains(robot):
    """The gains `adaptive` sets, as arrays (for the numpy expectation)."""

    class G:
        gamma_m, gamma_I = 2.0, 3.0
        Gamma_FS = np.full((robot.nv, 8), 1.5)
        Gamma_FD = np.full((robot.nv, 2), 0.5)

    return G


@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_parameter_lyapunov_non_finite_truth(scara, value):
    c = adaptive(scara)
    with raises_input_error("m"):
        c.parameter_lyapunov(value, 0.1, np.ones((scara.nv, 8)), np.ones((scara.nv, 2)))
    theta = np.ones((scara.nv, 8))
    theta[0, 3] = value
    with raises_input_error("truth", "finite"):
        c.parameter_lyapunov(1.0, 0.1, theta, np.ones((scara.nv, 2)))


def closed_loop_parts(robot, samples=20):
    plant = _core.PinocchioPlant(robot.core, 1.0, 0.01, [], 1e-4)
    q0 = robot.neutral_configuration()
    plant.reset(q0, np.zeros(robot.nv))
    reference = [np.tile(q0, (samples, 1)), np.zeros((samples, robot.nv)),
                 np.zeros((samples, robot.nv))]
    return plant, reference


@pytest.mark.parametrize("rows", [0, 1, 5, 1000])
@pytest.mark.parametrize("law", ["gradient", "least_squares"])
def test_run_closed_loop_truth_rows(scara, law, rows):
    c = adaptive(scara) if law == "gradient" else least_squares(scara)
    plant, reference = closed_loop_parts(scara)
    with raises_input_error("truth", f"{rows} rows"):
        _core.run_closed_loop(plant, c, *reference, 1e-3, 10, 1e3,
                              truth=(1.0, 0.1, np.ones((rows, 8)), np.ones((rows, 2))))
    np.testing.assert_array_equal(plant.q, reference[0][0])  # nothing ran
    log = _core.run_closed_loop(plant, c, *reference, 1e-3, 10, 1e3,
                                truth=(1.0, 0.1, np.zeros((scara.nv, 8)),
                                       np.zeros((scara.nv, 2))))
    assert np.all(np.isfinite(log["V"]))


# ---------------------------------------------------------------- a model with no joints

def test_model_without_joints():
    with raises_input_error("nv = 0", "joints"):
        apfc.Robot.from_pinocchio(pin.Model(), "universe")
    with raises_input_error("nv = 0"):
        _core.RobotCore.from_pinocchio(pin.Model(), "universe", np.zeros(3))


def test_model_with_one_joint_still_works():
    """The smallest arm (one revolute joint): its terms against pinocchio's own crba."""
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "j1")
    model.appendBodyToJoint(joint, pin.Inertia.FromBox(2.0, 0.4, 0.1, 0.1),
                            pin.SE3(np.eye(3), np.array([0.2, 0.0, 0.0])))
    model.addFrame(pin.Frame("tool", joint, 0, pin.SE3(np.eye(3), np.array([0.4, 0, 0])),
                             pin.FrameType.OP_FRAME))
    robot = apfc.Robot.from_pinocchio(model, "tool")
    q = np.array([0.3])
    H_R = robot.terms(q, [0.0]).H_R
    np.testing.assert_allclose(H_R, pin.crba(model, model.createData(), q), rtol=1e-12)


@pytest.mark.parametrize("joint", ["continuous", "free_flyer"])
@pytest.mark.parametrize("kind", ["model_based", "adaptive"])
def test_controllers_need_nq_equal_nv(kind, joint):
    """A continuous (nq 2, nv 1) or free joint: the controllers took q of nv entries and
    pinocchio read nq of them, past the buffer."""
    model = pin.Model()
    joint_model = pin.JointModelRUBZ() if joint == "continuous" else pin.JointModelFreeFlyer()
    j = model.addJoint(0, joint_model, pin.SE3.Identity(), "j1")
    model.appendBodyToJoint(j, pin.Inertia.FromBox(2.0, 0.4, 0.1, 0.1), pin.SE3.Identity())
    model.addFrame(pin.Frame("tool", j, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    robot = apfc.Robot.from_pinocchio(model, "tool")
    assert robot.nq != robot.nv
    robot.terms(pin.neutral(model), np.zeros(model.nv))  # the terms take q of nq: fine
    # controllers.adaptive re-raises the core's error as a plain ValueError with its prefix
    with pytest.raises(ValueError, match=rf"nq == nv.*nq = {model.nq}, nv = {model.nv}"):
        make(kind, robot)


# ---------------------------------------------------------------- counts and sizes

@pytest.mark.parametrize("nv", [-1, 0, 10**6])
def test_sensing_and_actuation_joint_count(nv):
    with raises_input_error("nv", str(nv)):
        _core.Sensing(_core.SensingSettings(), nv, 1e-3)
    with raises_input_error("nv", str(nv)):
        _core.Actuation(_core.ActuationSettings(), nv, 0, 1e-3)


@pytest.mark.parametrize("delay", [-1, 10**9])
def test_actuation_delay(delay):
    with raises_input_error("delay", str(delay)):
        _core.Actuation(_core.ActuationSettings(), 2, delay, 1e-3)
    settings = _core.SensingSettings()
    settings.delay = delay
    with raises_input_error("delay"):
        _core.Sensing(settings, 2, 1e-3)


@pytest.mark.parametrize("period", [0.0, -1e-3, np.nan, np.inf, 1e308])
def test_sensing_control_period(period):
    with raises_input_error("control period"):
        _core.Sensing(_core.SensingSettings(), 2, period)
    with raises_input_error("control period"):
        _core.Actuation(_core.ActuationSettings(), 2, 0, period)


def test_actuation_delay_still_works():
    """A delay of 2 periods: the command of step k is applied at step k + 2."""
    a = _core.Actuation(_core.ActuationSettings(), 2, 2, 1e-3)
    commands = [np.array([k, -k], float) for k in range(1, 6)]
    applied = [np.array(a.apply(c)) for c in commands]
    expected = [commands[0], commands[0], commands[0], commands[1], commands[2]]
    np.testing.assert_array_equal(applied, expected)


# ---------------------------------------------------------------- steps

@pytest.mark.parametrize("step", [1e308, 2.0, 0.0, -1e-4, np.nan, np.inf])
def test_plant_step(scara, step):
    with raises_input_error("plant step"):
        _core.PinocchioPlant(scara.core, 1.0, 0.01, [], step)


def lugre():
    side = _core.DirectionalFriction(Fc=1.0, Fs=1.5, vs=0.05, Fv=0.4)
    return _core.LuGreCore(1e4, 100.0, side, side)


@pytest.mark.parametrize("h", [-1.0, -5e-324, np.nan, np.inf])
def test_step_z_interval(h):
    with raises_input_error("h"):
        lugre().step_z(0.0, 0.1, h)


def test_step_z_zero_interval_is_the_identity():
    assert lugre().step_z(1e-5, 0.3, 0.0) == 1e-5


@pytest.mark.parametrize("h", [-1.0, 0.0, np.nan, 1e308])
def test_linearize_step_step(h):
    with raises_input_error("h"):
        lugre().linearize_step(0.0, 0.1, h)


@pytest.mark.parametrize("where", ["z", "v"])
def test_lugre_steps_non_finite_state(where):
    z, v = (np.nan, 0.1) if where == "z" else (0.0, np.inf)
    with raises_input_error(where):
        lugre().step_z(z, v, 1e-3)
    with raises_input_error(where):
        lugre().linearize_step(z, v, 1e-3)


def test_linearize_step_matches_step_z():
    """tau_F(v1) = c0 + c1 v1 equals torque(step_z(z, v1, h), v1) with a frozen at v0 = v1."""
    f, z, v, h = lugre(), 2e-5, 0.2, 1e-4
    c0, c1 = f.linearize_step(z, v, h)
    z1 = f.step_z(z, v, h)
    expected = f.sigma0 * z1 + f.sigma1 * (v - f.sigma0 * abs(v) / f.g(np.array([v]))[0] * z1) \
        + f.positive.Fv * v
    assert c0 + c1 * v == pytest.approx(expected, rel=1e-9)


def test_lugre_tiny_stribeck_velocity():
    """vs = 5e-324 made (Fs - Fc)/vs infinite: theta_FS held -inf and NaN (issue 18)."""
    tiny = _core.DirectionalFriction(Fc=1.0, Fs=1.5, vs=5e-324, Fv=0.4)
    good = _core.DirectionalFriction(Fc=1.0, Fs=1.5, vs=0.05, Fv=0.4)
    with raises_input_error("vs", "overflows"):
        _core.LuGreCore(1e4, 100.0, tiny, good)


# ------------------------------------------------------- controller steps: status, not NaN

def make(kind, robot):
    if kind == "pid":
        return controllers.pid(robot.nv, 30.0, 2.0, 3.0, integral_limit=1.0, dt=1e-3)
    if kind == "model_based":
        return controllers.model_based(robot, 5.0, 10.0)
    return adaptive(robot)


def sample(robot, k):
    rng = np.random.default_rng(k)
    n = robot.nv
    return (rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), rng.uniform(-1, 1, n),
            rng.uniform(-1, 1, n), rng.uniform(-1, 1, n))


def state(c):
    out = [np.array(c.S), np.array(c.estimates_vector())]
    if hasattr(c, "integral"):
        out.append(np.array(c.integral))
    return out


BAD_INPUTS = [
    # (argument index of (q, v, q_d, v_d, a_d), value, status)
    (2, np.nan, "non_finite_reference"), (4, np.inf, "non_finite_reference"),
    (3, -np.inf, "non_finite_reference"),
    (1, 1e308, "input_out_of_range"), (0, -1e300, "input_out_of_range"),
    (4, 1e10, "input_out_of_range"),
    (0, np.nan, "non_finite_measurement"),
]


@pytest.mark.parametrize("where, value, status", BAD_INPUTS)
@pytest.mark.parametrize("kind", ["pid", "model_based", "adaptive"])
def test_step_refuses_bad_input(scara, kind, where, value, status):
    """The status names the fault, the torque is the last valid one, and the state is as a
    twin's that never saw the sample: the next valid steps agree bit for bit."""
    c, twin = make(kind, scara), make(kind, scara)
    good = [sample(scara, k) for k in range(4)]
    for k in range(2):
        tau, s = c.step(1e-3 * k, *good[k])
        twin_tau, _ = twin.step(1e-3 * k, *good[k])
        assert s == _core.StepStatus.ok
    bad = [np.array(x, float) for x in good[2]]
    bad[where][0] = value
    before = state(c)
    refused, s = c.step(2e-3, *bad)
    assert s == getattr(_core.StepStatus, status)
    np.testing.assert_array_equal(refused, tau)
    for x, y in zip(before, state(c)):
        np.testing.assert_array_equal(x, y)
    for k in (2, 3):
        mine, s = c.step(1e-3 * k, *good[k])
        theirs, _ = twin.step(1e-3 * k, *good[k])
        assert s == _core.StepStatus.ok
        np.testing.assert_array_equal(mine, theirs)


def test_adaptive_step_at_huge_velocity_keeps_estimates(scara):
    """One step at v = 1e308 left the estimates NaN for good (issue 18)."""
    c = adaptive(scara)
    q, v, q_d, v_d, a_d = sample(scara, 0)
    tau, status = c.step(0.0, q, np.full(scara.nv, 1e308), q_d, v_d, a_d)
    assert status == _core.StepStatus.input_out_of_range
    np.testing.assert_array_equal(tau, np.zeros(scara.nv))
    np.testing.assert_array_equal(c.estimates_vector(), np.zeros(c.num_estimates))
    tau, status = c.step(1e-3, q, v, q_d, v_d, a_d)
    assert status == _core.StepStatus.ok
    assert np.all(np.isfinite(tau)) and np.all(np.isfinite(c.estimates_vector()))


def test_step_input_limit_is_inclusive(scara):
    """|x| = 1e9 (kMaxStepInput) is computed with; the next double above it is refused."""
    c = make("pid", scara)
    q, v, q_d, v_d, a_d = sample(scara, 0)
    tau, status = c.step(0.0, np.full(scara.nv, 1e9), v, q_d, v_d, a_d)
    assert status == _core.StepStatus.ok
    np.testing.assert_allclose(tau, -(30.0 * (1e9 - q_d) + 3.0 * (v - v_d)), rtol=1e-12)
    _, status = c.step(0.0, np.full(scara.nv, np.nextafter(1e9, 2e9)), v, q_d, v_d, a_d)
    assert status == _core.StepStatus.input_out_of_range


def test_step_non_finite_torque(scara):
    """Gains so large that the torque overflows: non_finite_torque, the last valid torque."""
    c = controllers.pid(scara.nv, 1e308, 0.0, 1.0, dt=1e-3)
    zero = np.zeros(scara.nv)
    tau, status = c.step(0.0, np.full(scara.nv, 1e-300), zero, zero, zero, zero)
    assert status == _core.StepStatus.ok
    np.testing.assert_allclose(tau, np.full(scara.nv, -1e8), rtol=1e-12)
    big, status = c.step(1e-3, np.full(scara.nv, 10.0), zero, zero, zero, zero)
    assert status == _core.StepStatus.non_finite_torque
    np.testing.assert_array_equal(big, tau)


def test_observe_applied_torque_refuses_non_finite(scara):
    c = adaptive(scara, composite=True, composite_input="applied")
    with raises_input_error("tau[0]", "finite"):
        c.observe_applied_torque(np.array([np.nan] + [0.0] * (scara.nv - 1)))


def test_plant_substep_refuses_non_finite_torque(scara):
    plant, _ = closed_loop_parts(scara)
    q = np.array(plant.q)
    with raises_input_error("tau[1]"):
        plant.substep(np.array([0.0, np.inf] + [0.0] * (scara.nv - 2)))
    np.testing.assert_array_equal(plant.q, q)


# ------------------------------------------------------- work too large to allocate

def test_back_and_forth_too_many_samples():
    with raises_input_error("GiB", "reference"):
        _core.back_and_forth(np.zeros(2), np.ones(2), 1e6, 1e-9)


@pytest.mark.parametrize("samples", [2**40, 2**62])
def test_run_closed_loop_too_many_samples(scara, samples):
    plant, reference = closed_loop_parts(scara)
    with raises_input_error("GiB", "log_every"):
        _core.run_closed_loop(plant, adaptive(scara), *reference, 1e-3, 10, 1e3,
                              samples=samples)


@pytest.mark.parametrize("field, value, name", [
    ("control_period", 1e308, "control_period"), ("control_period", -1e-3, "control_period"),
    ("substeps", 0, "substeps"), ("substeps", 10**9, "substeps"),
    ("runaway_speed", np.nan, "runaway_speed"), ("runaway_speed", -1.0, "runaway_speed"),
])
def test_run_closed_loop_settings(scara, field, value, name):
    plant, reference = closed_loop_parts(scara)
    settings = dict(control_period=1e-3, substeps=10, runaway_speed=1e3)
    settings[field] = value
    with raises_input_error(name):
        _core.run_closed_loop(plant, adaptive(scara), *reference, settings["control_period"],
                              settings["substeps"], settings["runaway_speed"])


@pytest.mark.parametrize("window", [2**63 - 1, 2**62, 21])
def test_run_closed_loop_statistics_window_beyond_the_run(scara, window):
    """Found by the fuzz measurement (seed 12831): statistics_window = 2^63 - 1 overflowed the
    number of windows and crashed. A window longer than the run is one window: the whole
    run's sums, as with statistics_window = 0, against numpy on the logged state."""
    plant, reference = closed_loop_parts(scara)
    c = controllers.model_based(scara, 5.0, 10.0)
    reference[0] = reference[0] + 0.01
    log = _core.run_closed_loop(plant, c, *reference, 1e-3, 4, 1e3, statistics_window=window)
    s = log["statistics"]
    e = log["q"] - log["q_d"]
    assert s["window_abs_error"].shape == (1, scara.nv)
    np.testing.assert_allclose(s["window_abs_error"][0], np.abs(e).sum(axis=0), rtol=1e-12)
    np.testing.assert_array_equal(s["window_samples"], [len(e)])


def test_bench_counts(scara):
    q = np.zeros((1, scara.nv))
    with raises_input_error("iterations"):
        _core.bench.rnea_us(scara.core, q, q, q, 1, 10**9)
    with raises_input_error("extra_armature"):
        _core.bench.aba_us(scara.core, q, q, q, -1.0, 1, 1)


def test_the_adaptive_factory_keeps_the_cores_error_type(scara):
    """controllers.adaptive says where the field lives, and keeps CoreInputError (before, it
    re-raised every core error as a plain ValueError)."""
    with pytest.raises(CoreInputError, match=r"^controllers\.adaptive: .*dt"):
        controllers.adaptive(scara, Lambda=5.0, K_S=10.0, Phi=0.05, D_FM=0.1, gamma_m=2.0,
                             gamma_I=3.0, Gamma_FS=1.5, Gamma_FD=0.5, v_sw=0.05, dt=-1e-3)


def test_the_parts_bindings_check_joint_counts_and_rows(scara):
    """The adaptive law's parts (_core.adaptation, bound for tests) segfaulted on a negative
    joint count and on a step with fewer rows than the law was made for."""
    parts, n = _core.adaptation, scara.nv
    with pytest.raises(CoreInputError, match="nv"):
        parts.ParameterBox(_core.BoxOptions(), _core.Adaptation.paper, -3)
    with pytest.raises(CoreInputError, match="Phi"):
        parts.DeadZone(_core.DeadZoneOptions(), _core.Adaptation.robust, np.full(n - 1, 0.1), n)
    gains = _core.AdaptiveGains()
    gains.Gamma_FS, gains.Gamma_FD = np.ones((n, 8)), np.ones((n, 2))
    gains.gain.composite_forgetting = 0.1
    law = parts.LeastSquaresGain(gains, 1e-3)
    box = parts.ParameterBox(_core.BoxOptions(), _core.Adaptation.paper, n)
    leak = parts.LeakageTerm(_core.LeakageOptions())

    def inputs(rows):
        return parts.LawInputs(np.ones(rows), np.ones(rows), np.ones(rows), np.zeros((rows, 8)),
                               np.zeros(rows), np.zeros((rows, 2)), np.zeros(rows),
                               np.zeros((rows, 8)), np.ones(rows))

    with pytest.raises(CoreInputError, match="S_delta"):
        law.step(inputs(n - 1), leak, box, 1.0, 0.1, np.zeros((n, 8)), np.zeros((n, 2)))
    with pytest.raises(CoreInputError, match="theta_FS"):
        law.step(inputs(n), leak, box, 1.0, 0.1, np.zeros((n - 1, 8)), np.zeros((n - 1, 2)))
    # the same step with matching rows runs: the mass moves by -dt gamma_m S.Y_m (gamma_m 0)
    m, *_ = law.step(inputs(n), leak, box, 1.0, 0.1, np.zeros((n, 8)), np.zeros((n, 2)))
    assert m == 1.0


def test_a_benchmark_call_is_bounded_in_total_work(scara):
    """repeats and iterations each under their limit could still multiply to days of work
    (the sanitized fuzz run stalled on one such call): their product is limited too."""
    q = np.zeros((1, scara.nv))
    with pytest.raises(CoreInputError, match=r"repeats x iterations"):
        _core.bench.rnea_us(scara.core, q, q, q, 1000, 100000)
    assert len(_core.bench.rnea_us(scara.core, q, q, q, 3, 10)) == 3  # within: it runs
