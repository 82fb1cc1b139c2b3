"""Fuzzed calls of every `apfc._core` entry point, and the measurement of issue 18: N calls
with random shapes and values (NaN, inf, 1e308, 5e-324, negative and huge counts, wrong
sizes), each batch in a subprocess so that a crash is counted, not fatal.

Every call has one of the allowed outcomes:
  returned     the call completed, and what it returned passed the entry point's check (a
               step with status ok has a finite torque; a closed loop that returns has a
               finite state and torque);
  refused      ValueError (apfc.errors.CoreInputError) or TypeError (nanobind's argument
               conversion, e.g. an int that does not fit);
  diverged     SimulationDiverged from a closed loop;
and anything else is an error: another exception type, a returned value that fails the
check (counted as "unexpected"), or a dead process ("crashes", with its signal).

    python -m apfc.studies.fuzz_core --calls 20000 --json out/fuzz_core.json
    make test-asan-fuzz    # the same under AddressSanitizer and UBSan (docs/reliability.md ("The C++ core"))

The same catalog serves tests/test_core_fuzz.py, where hypothesis draws the values.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from collections import Counter
from functools import lru_cache
from pathlib import Path
from typing import Callable, Protocol, Sequence

import numpy as np

# Values that broke or could break a core written for well-behaved input.
SPECIAL_REALS = (0.0, -0.0, 1.0, -1.0, 1e-3, 0.5, 2.0, 1e9, -1e9, 1e10, 1e308, -1e308, 5e-324,
                 -5e-324, 1e-300, np.nan, np.inf, -np.inf)
# Counts: small ones that run, and ones that must be refused (negative, beyond a limit, or
# beyond the C int nanobind converts to).
SPECIAL_COUNTS = (-1, 0, 1, 2, 3, 10, 1000, 10**6, 10**9, 2**31 - 1, 2**31, 2**63 - 1, -2**31)


class Draw(Protocol):
    """Where a case gets its choices: numpy (the measurement) or hypothesis (the tests)."""

    def integer(self, low: int, high: int) -> int: ...
    def choice(self, options: Sequence): ...
    def real(self) -> float: ...  # an ordinary value, in [-1, 1]
    def bad(self) -> bool: ...    # whether this choice is adversarial


class NumpyDraw:
    """Choices from one seeded numpy generator: a (case, seed) pair replays a call. Each call
    has its own share of adversarial choices (none in a quarter of the calls, so that they
    reach the deep code paths; up to one in two)."""

    def __init__(self, seed: int):
        self.rng = np.random.default_rng(seed)
        self.level = float(self.rng.choice((0.0, 0.03, 0.1, 0.3, 0.5)))

    def integer(self, low: int, high: int) -> int:
        return int(self.rng.integers(low, high, endpoint=True))

    def choice(self, options: Sequence):
        return options[int(self.rng.integers(len(options)))]

    def real(self) -> float:
        return float(self.rng.uniform(-1.0, 1.0))

    def bad(self) -> bool:
        return bool(self.rng.random() < self.level)


# --- shapes and values ---------------------------------------------------------------------

def value(draw: Draw) -> float:
    """An ordinary value, or an adversarial one (NaN, inf, 1e308, 5e-324, ...)."""
    return float(draw.choice(SPECIAL_REALS)) if draw.bad() else draw.real()


def size(draw: Draw, n: int) -> int:
    """The right size n, or (adversarial) 0, one off, or far off."""
    return draw.choice((0, n - 1, n + 1, 2 * n, 1000)) if draw.bad() else n


def vector(draw: Draw, n: int) -> np.ndarray:
    """A vector of n entries, or of a wrong size; adversarial entries here and there."""
    length = max(size(draw, n), 0)
    if length > 16:  # one value everywhere (the way to big arrays)
        return np.full(length, value(draw))
    return np.array([value(draw) for _ in range(length)])


def matrix(draw: Draw, rows: int, cols: int) -> np.ndarray:
    if draw.bad():
        shape = (draw.choice((0, rows - 1, rows + 1, 5, 1000, 100000)), draw.choice((cols, 0)))
        return np.full(shape, value(draw))
    return np.array([[value(draw) for _ in range(cols)] for _ in range(rows)]).reshape(rows, cols)


def count(draw: Draw, usual: int) -> int:
    return draw.choice(SPECIAL_COUNTS) if draw.bad() else usual


def around(draw: Draw, n: int, usual: float) -> np.ndarray:
    """A per-joint parameter that should be > 0: usual to 1.5 usual, or an adversarial vector."""
    if draw.bad():
        return vector(draw, n)
    return usual * (1.0 + 0.5 * np.abs(np.array([draw.real() for _ in range(n)])))


def positive(draw: Draw, usual: float) -> float:
    """A parameter that should be > 0: a sane multiple of `usual`, or an adversarial value."""
    return float(draw.choice(SPECIAL_REALS)) if draw.bad() else usual * draw.choice((0.5, 1.0, 2.0))


# --- the objects the calls need (made once per process) -----------------------------------

class Context:
    def __init__(self):
        import apfc
        from apfc import _core
        from apfc.simulation import mujoco_model
        self.core = _core
        self.robot = apfc.robot.builtin.load("scara")
        self.n = self.robot.nv
        self.urdf = str(Path(apfc.robot.builtin.__file__).parent / "data" / "scara.urdf")
        self.mjcf = mujoco_model.build_mjcf(self.robot, 1.0, 0.01)
        self.payload_body = mujoco_model.PAYLOAD_BODY
        side = _core.DirectionalFriction(1.0, 1.5, 0.05, 0.4)
        self.lugre = _core.LuGreCore(1e4, 100.0, side, side)


@lru_cache(maxsize=1)
def context() -> Context:
    return Context()


def lugre(draw: Draw, c: Context):
    core = c.core
    sides = []
    for _ in range(2):
        Fc = positive(draw, 1.0)
        sides.append(core.DirectionalFriction(Fc, Fc + positive(draw, 0.5), positive(draw, 0.05),
                                              positive(draw, 0.4)))
    return core.LuGreCore(positive(draw, 1e4), positive(draw, 100.0), *sides)


def adaptive_gains(draw: Draw, c: Context):
    g = c.core.AdaptiveGains()
    n = c.n
    for name, usual in (("Lambda", 5.0), ("K_S", 10.0), ("Phi", 0.05), ("D_FM", 0.1)):
        setattr(g, name, around(draw, n, usual))
    positive_side, negative_side = around(draw, n, 0.05), around(draw, n, 0.05)
    if np.shape(positive_side) == np.shape(negative_side) and np.ndim(positive_side) == 1:
        g.v_sw = np.column_stack([positive_side, negative_side])  # (+, -) per joint
    else:
        g.v_sw = positive_side
    g.gamma_m, g.gamma_I = positive(draw, 2.0), positive(draw, 3.0)
    g.Gamma_FS = np.full((n, 8), 1.5) if not draw.bad() else matrix(draw, n, 8)
    g.Gamma_FD = np.full((n, 2), 0.5) if not draw.bad() else matrix(draw, n, 2)
    g.adaptation = draw.choice((c.core.Adaptation.paper, c.core.Adaptation.robust))
    g.regressor = draw.choice((c.core.Regressor.measured, c.core.Regressor.desired))
    law = draw.choice(("gradient", "composite", "friction", "least_squares"))
    if law != "gradient":
        g.composite.composite = True
        g.composite.composite_time_constant = positive(draw, 0.05)
        g.composite.composite_friction = law in ("friction", "least_squares")
        g.gain.composite_gain = (c.core.CompositeGain.least_squares if law == "least_squares"
                                 else c.core.CompositeGain.gradient)
        g.gain.composite_forgetting = positive(draw, 0.1)
        applied = draw.integer(0, 1)
        g.composite.composite_input = (c.core.CompositeInput.applied if applied
                                       else c.core.CompositeInput.commanded)
        # the first-order hold rides on that draw (no draw of its own: the seeds of
        # REGRESSIONS keep their inputs)
        g.composite.composite_signal_hold = (c.core.CompositeHold.first_order if applied
                                             else c.core.CompositeHold.zero_order)
        # ... and so do the second-order filter and the event gate (2026-12-18)
        g.composite.composite_filter = (c.core.CompositeFilterOrder.second_order if applied
                                        else c.core.CompositeFilterOrder.first_order)
        g.composite.composite_event_gate = bool(applied)
        # ... and the instrument (2026-12-18), where the friction rows are at q_d' (else it
        # is a ValueError, and the draw would test only that)
        instrumented = applied and g.regressor == c.core.Regressor.desired
        g.composite.composite_regression = (c.core.CompositeRegression.instrument if instrumented
                                            else c.core.CompositeRegression.measured)
    if draw.integer(0, 3) == 0:
        g.box.m_bounds = c.core.Bounds(*sorted((value(draw), value(draw))))
    if draw.integer(0, 3) == 0:
        g.dead_zone.dead_zone = np.abs(vector(draw, n)) * 0.01
    if draw.integer(0, 3) == 0:
        g.leakage.leakage = draw.choice((c.core.Leakage.sigma, c.core.Leakage.e))
        g.leakage.sigma_m, g.leakage.sigma_FS = positive(draw, 0.01), positive(draw, 0.01)
    if draw.integer(0, 3) == 0:
        g.box.theta_FS_bounds = c.core.RowBounds(-np.abs(matrix(draw, n, 8)),
                                                 np.abs(matrix(draw, n, 8)))
    return g


def controller(draw: Draw, c: Context):
    core, n = c.core, c.n
    kind = draw.choice(("pid", "model_based", "adaptive", "adaptive"))
    if kind == "pid":
        g = core.PidGains()
        g.Kp, g.Ki, g.Kd = around(draw, n, 30.0), around(draw, n, 2.0), around(draw, n, 3.0)
        g.integral_limit = np.full(n, np.inf)
        return core.PidController(g, positive(draw, 1e-3))
    if kind == "model_based":
        g = core.SlidingGains()
        g.Lambda, g.K_S = around(draw, n, 5.0), around(draw, n, 10.0)
        if draw.integer(0, 1):  # with friction feedforward: one model per joint, or not
            models = [lugre(draw, c) for _ in range(min(max(size(draw, n), 0), 9))]
            return core.FrictionFeedforwardController(c.robot.core, g, models)
        return core.ModelBasedController(c.robot.core, g)
    return core.AdaptiveController(c.robot.core, adaptive_gains(draw, c), positive(draw, 1e-3))


def good_controller(c: Context):
    from apfc import controllers

    return controllers.adaptive(c.robot, Lambda=5.0, K_S=10.0, Phi=0.05, D_FM=0.1,
                                gamma_m=2.0, gamma_I=3.0, Gamma_FS=1.5, Gamma_FD=0.5,
                                v_sw=0.05, dt=1e-3)


def plant(draw: Draw, c: Context):
    core, n = c.core, c.n
    friction = [] if draw.integer(0, 1) else [lugre(draw, c) for _ in range(min(size(draw, n), 9))]
    if draw.integer(0, 3) == 0:
        return core.MujocoPlant(c.mjcf, list(c.robot.joint_names), friction,
                                positive(draw, 1e-4), c.payload_body)
    return core.PinocchioPlant(c.robot.core, positive(draw, 1.0), positive(draw, 0.01), friction,
                               positive(draw, 1e-4))


def reset_plant(p, c: Context):
    p.reset(c.robot.neutral_configuration(), np.zeros(c.n))
    return p


def sensing_settings(draw: Draw, c: Context):
    s = c.core.SensingSettings()
    if draw.integer(0, 1):
        s.encoder_resolution = np.abs(vector(draw, c.n)) * 1e-4
    if draw.integer(0, 1):
        s.position_noise = np.abs(vector(draw, c.n)) * 1e-4
    if draw.integer(0, 1):
        s.velocity_filter = np.abs(vector(draw, c.n)) * 50 if not draw.bad() else vector(draw, c.n)
    s.velocity = draw.choice((c.core.VelocityEstimate.exact, c.core.VelocityEstimate.difference))
    s.seed = draw.choice((0, 1, 2**63, 2**64 - 1))
    # the lag compensation, of first or second order, rides on the seed's draw (no draw of
    # its own: the seeds of REGRESSIONS keep their inputs; 2026-12-18)
    s.velocity_lag_compensation = s.seed >= 2**63
    s.velocity_lag_order = 2 if s.seed == 2**64 - 1 else 1
    s.delay = count(draw, draw.integer(0, 3))
    return s


def actuation_settings(draw: Draw, c: Context):
    a = c.core.ActuationSettings()
    if draw.integer(0, 1):
        a.torque_limit = around(draw, c.n, 5.0)
    if draw.integer(0, 1):
        a.torque_rate_limit = around(draw, c.n, 500.0)
    return a


# --- the cases: one _core call each, and the check of what it returned ---------------------

def check_step(result, c: Context):
    tau, status = result
    assert status != c.core.StepStatus.ok or np.all(np.isfinite(tau)), "ok with a non-finite torque"


def case_robot_from_pinocchio(draw, c):
    import pinocchio

    model = pinocchio.Model() if draw.bad() else c.robot.pinocchio_model()
    frame = draw.choice(("universe", "no_such_frame", "")) if draw.bad() else "tool_flange"
    c.core.RobotCore.from_pinocchio(model, frame, 0.1 * vector(draw, 3))


def case_robot_from_urdf(draw, c):
    path = draw.choice(("/dev/null", "/nonexistent.urdf", "/etc/hostname", "")) if draw.bad() \
        else c.urdf
    c.core.RobotCore.from_urdf(path, "tool_flange", 0.1 * vector(draw, 3))


def case_terms(draw, c):
    c.robot.core.terms(vector(draw, c.n), vector(draw, c.n))


def case_momentum(draw, c):
    c.robot.core.momentum(vector(draw, c.n), vector(draw, c.n))


def case_regressors(draw, c):
    c.robot.core.regressors(*(vector(draw, c.n) for _ in range(4)))


def case_lugre(draw, c):
    f = lugre(draw, c)
    method = draw.choice(("g", "static_torque", "static_torque_slope", "steady_state_z"))
    getattr(f, method)(vector(draw, 5))
    f.torque(value(draw) * 1e-4, value(draw))


def case_lugre_steps(draw, c):
    f = c.lugre if draw.integer(0, 1) else lugre(draw, c)
    f.step_z(value(draw) * 1e-4, value(draw), positive(draw, 1e-4))
    f.linearize_step(value(draw) * 1e-4, value(draw), positive(draw, 1e-4))


def case_lugre_simulate(draw, c):
    n = draw.choice((0, 1, 2, 10, 50))
    t = np.cumsum(np.abs(vector(draw, n)) * 1e-2 + 1e-3) if not draw.bad() else vector(draw, n)
    c.lugre.simulate(t, vector(draw, n), value(draw) * 1e-4)


def case_piecewise(draw, c):
    c.core.piecewise_from_lugre(lugre(draw, c), positive(draw, 0.5), positive(draw, 0.5))
    c.core.xi_FS(vector(draw, 8), positive(draw, 0.05), positive(draw, 0.05))


def case_controller_construct(draw, c):
    controller(draw, c)


def case_controller_step(draw, c):
    ctrl = controller(draw, c)
    for k in range(draw.integer(1, 4)):
        args = [vector(draw, c.n) * draw.choice((1.0, 10.0)) for _ in range(5)]
        check_step(ctrl.step(1e-3 * k, *args), c)
        if draw.integer(0, 1):
            ctrl.observe_applied_torque(vector(draw, c.n))
    ctrl.estimates_vector()
    if draw.integer(0, 3) == 0:
        ctrl.reset()


def case_parameter_lyapunov(draw, c):
    ctrl = good_controller(c) if draw.integer(0, 1) else controller(draw, c)
    if not hasattr(ctrl, "parameter_lyapunov"):
        return
    ctrl.parameter_lyapunov(value(draw), value(draw), matrix(draw, c.n, 8), matrix(draw, c.n, 2))
    ctrl.composite_regressor, ctrl.prediction_error, ctrl.estimates  # noqa: B018


def case_plant(draw, c):
    p = plant(draw, c)
    p.reset(vector(draw, c.n) + c.robot.neutral_configuration(), vector(draw, c.n),
            vector(draw, c.n) * 1e-4)
    for _ in range(draw.integer(0, 3)):
        p.substep(10 * vector(draw, c.n))
    if draw.integer(0, 1):
        p.set_payload(positive(draw, 1.0), positive(draw, 0.01), 0.1 * vector(draw, 3))
    p.mass_matrix(), p.q, p.v, p.z, p.friction_torque  # noqa: B018
    tally = p.step_tally  # a StepTally (zeros without a tolerance)
    tally.substeps, tally.steps, tally.missed, tally.worst_error  # noqa: B018


def friction_drift(draw: Draw, c: Context):
    """A FrictionDrift (docs/method.md §12): thermal models, events and wear of random
    counts, joints and values."""
    core = c.core
    drift = core.FrictionDrift()
    thermal = []
    for _ in range(min(max(size(draw, c.n), 0), 9) if draw.integer(0, 1) else 0):
        joint = core.JointThermal()
        joint.time_constant, joint.resistance = positive(draw, 1200.0), positive(draw, 5.0)
        joint.ambient, joint.initial, joint.reference = value(draw), value(draw), value(draw)
        joint.copper_loss = positive(draw, 0.01) if draw.integer(0, 1) else 0.0
        joint.beta = core.FrictionScales(*(positive(draw, 0.01) for _ in range(4)))
        thermal.append(joint)
    drift.thermal = thermal
    events = []
    for _ in range(draw.integer(0, 3)):
        event = core.FrictionEvent()
        event.time = positive(draw, 0.01)
        event.joint = draw.choice((0, c.n - 1, -1, c.n, 2**31 - 1)) if draw.bad() else 0
        event.factors = core.FrictionScales(*(positive(draw, 1.0) for _ in range(4)))
        events.append(event)
    drift.events = events
    drift.wear = [core.FrictionScales(*(value(draw) * 0.1 for _ in range(4)))
                  for _ in range(min(max(size(draw, c.n), 0), 9) if draw.integer(0, 1) else 0)]
    drift.refresh_every = count(draw, 1)
    drift.refresh_tolerance = value(draw) * 1e-5 if draw.integer(0, 1) else 0.0
    return drift


def case_friction_drift(draw, c):
    """The drift's checks, the shared friction step with a drift, and a plant with one."""
    core = c.core
    drift = friction_drift(draw, c)
    which = draw.choice(("check", "check_run", "joint_friction", "plant"))
    if which == "check":
        core.check_friction_drift(drift, count(draw, c.n))
    elif which == "check_run":
        core.check_friction_drift_run(drift, value(draw))
    elif which == "joint_friction":
        joints = [lugre(draw, c) for _ in range(min(max(size(draw, c.n), 0), 9))]
        friction = core.JointFrictionCore(joints, count(draw, c.n), positive(draw, 1e-3))
        friction.set_drift(drift)
        friction.reset(vector(draw, c.n), vector(draw, c.n))
        for _ in range(draw.integer(0, 4)):
            friction.end_substep(vector(draw, c.n), vector(draw, c.n))
        friction.restart()
        for name in ("temperature", "scales", "torque"):
            assert np.all(np.isfinite(getattr(friction, name))), f"non-finite {name}"
        friction.models, friction.nominal, friction.time, friction.drifting  # noqa: B018
    else:
        p = plant(draw, c)
        p.set_friction_drift(drift)
        p.reset(c.robot.neutral_configuration(), np.zeros(c.n), np.zeros(c.n))
        for _ in range(draw.integer(0, 3)):
            p.substep(10 * vector(draw, c.n))
        p.temperature, p.friction_scales, p.friction_time, p.friction_drifting  # noqa: B018


def case_sensing(draw, c):
    settings = sensing_settings(draw, c)
    nv = count(draw, c.n)
    if draw.integer(0, 1):
        settings.check(nv, positive(draw, 1e-3))
    s = c.core.Sensing(settings, nv, positive(draw, 1e-3))
    for _ in range(draw.integer(0, 3)):
        s.measure(vector(draw, c.n), vector(draw, c.n))
    s.filter_coefficients(count(draw, 0))


def case_actuation(draw, c):
    settings = actuation_settings(draw, c)
    nv = count(draw, c.n)
    if draw.integer(0, 1):
        settings.check(nv)
    a = c.core.Actuation(settings, nv, count(draw, 1), positive(draw, 1e-3))
    for _ in range(draw.integer(0, 3)):
        a.apply(vector(draw, c.n))


def case_payload_events(draw, c):
    events = []
    for _ in range(draw.integer(0, 3)):
        e = c.core.PayloadEvent()
        e.time, e.mass, e.inertia = positive(draw, 0.5), positive(draw, 1.0), positive(draw, 0.01)
        e.offset = 0.1 * vector(draw, 3)
        events.append(e)
    c.core.check_payload_events(events, positive(draw, 1.0))


def case_back_and_forth(draw, c):
    c.core.back_and_forth(vector(draw, c.n), vector(draw, c.n), positive(draw, 1.0),
                          positive(draw, 0.01), positive(draw, 0.25))


def case_run_closed_loop(draw, c):
    core, n = c.core, c.n
    p = reset_plant(plant(draw, c), c)
    ctrl = good_controller(c) if draw.integer(0, 1) else controller(draw, c)
    rows = draw.choice((1, 2, 5, 20))
    q0 = c.robot.neutral_configuration()
    q_d = np.tile(q0, (rows, 1)) + 0.1 * matrix(draw, rows, n)[:rows]
    v_d, a_d = np.zeros((rows, n)), np.zeros((rows, n))
    if draw.integer(0, 3) == 0:
        v_d = matrix(draw, rows, n)
    truth = None
    if draw.integer(0, 1):
        truth = (positive(draw, 1.0), positive(draw, 0.01), matrix(draw, n, 8), matrix(draw, n, 2))
    kwargs = dict(truth=truth, samples=count(draw, draw.choice((0, rows + 3))),
                  log_every=count(draw, draw.choice((1, 2, 0))),
                  statistics_window=count(draw, draw.choice((0, 3))))
    if kwargs["samples"] > 10**5 or kwargs["statistics_window"] > 10**5:
        kwargs["log_every"] = 1  # a long run must be refused by its log's size, not run
    if draw.integer(0, 1):
        kwargs["sensing"] = sensing_settings(draw, c)
    if draw.integer(0, 1):
        kwargs["actuation"] = actuation_settings(draw, c)
    log = core.run_closed_loop(p, ctrl, q_d, v_d, a_d, positive(draw, 1e-3),
                               count(draw, draw.integer(1, 10)), positive(draw, 1e3), **kwargs)
    for name in ("q", "v", "tau", "tau_applied"):
        assert np.all(np.isfinite(log[name])), f"a returned run has a non-finite {name}"


def case_bench(draw, c):
    bench = c.core.bench
    n = c.n
    q = matrix(draw, 2, n)[:1000]
    # small, or beyond the core's limits (a count it accepts but that times 1e6 calls would
    # make the fuzz run minutes long; the limits themselves are tested in test_core_input)
    repeats = draw.choice((-1, 0, 3, 10**5, 2**31 - 1, 2**31)) if draw.bad() else 1
    iterations = draw.choice((-1, 0, 2, 10**8, 10**9, 2**31 - 1)) if draw.bad() else 5
    which = draw.choice(("rnea", "aba", "step", "substep"))
    if which == "rnea":
        bench.rnea_us(c.robot.core, q, q, q, repeats, iterations)
    elif which == "aba":
        bench.aba_us(c.robot.core, q, q, q, draw.real(), repeats, iterations)
    elif which == "step":
        bench.controller_step_us(controller(draw, c), q, q, q, q, q, repeats, iterations)
    else:
        bench.plant_substep_us(plant(draw, c), vector(draw, n), vector(draw, n), vector(draw, n),
                               repeats, iterations)


def estimates(draw: Draw, n: int):
    """(m, I, theta_FS, theta_FD) with n rows, or of a wrong size; adversarial entries."""
    return value(draw), value(draw), matrix(draw, size(draw, n), 8), matrix(draw, size(draw, n), 2)


def law_inputs(draw: Draw, c: Context, n: int):
    parts = c.core.adaptation
    return parts.LawInputs(vector(draw, n), vector(draw, n), vector(draw, n), matrix(draw, n, 8),
                           vector(draw, n), matrix(draw, n, 2), vector(draw, n),
                           matrix(draw, n, 8), vector(draw, n))


def case_adaptation_parts(draw, c):
    """The adaptive law's parts, bound for their own tests (_core.adaptation): built for n
    joints, then called with inputs and estimates of other sizes."""
    core, parts = c.core, c.core.adaptation
    n = max(size(draw, c.n), 0) if draw.bad() else c.n
    gains = adaptive_gains(draw, c)
    adaptation = draw.choice((core.Adaptation.paper, core.Adaptation.robust))
    which = draw.choice(("dead_zone", "box", "leakage", "diagonal", "least_squares",
                         "composite"))
    if which == "dead_zone":
        zone = parts.DeadZone(gains.dead_zone, adaptation, vector(draw, n), count(draw, n))
        zone.apply(vector(draw, n))
    elif which == "box":
        box = parts.ParameterBox(gains.box, adaptation, count(draw, n))
        box.clip(*estimates(draw, n))
        # a metric for at most 16 joints: the right size for n <= 16, a wrong one beyond
        # (a 2 + 8 n square of Python floats for n = 1000 would take the harness minutes)
        width = 2 + 8 * min(max(n, 0), 16)
        box.project_in_metric(vector(draw, width), matrix(draw, width, width))
    elif which == "leakage":
        leak = parts.LeakageTerm(gains.leakage)
        scale = leak.payload_scale(vector(draw, n))
        leak.joint_scale(value(draw))
        leak.mass_rate(value(draw), scale)
        leak.inertia_rate(value(draw), value(draw))
    elif which in ("diagonal", "least_squares"):
        leak = parts.LeakageTerm(gains.leakage)
        inputs = law_inputs(draw, c, size(draw, n))
        if which == "diagonal":
            parts.DiagonalGain(gains, positive(draw, 1e-3)).step(inputs, leak, *estimates(draw, n))
        else:
            box = parts.ParameterBox(gains.box, adaptation, count(draw, n))
            law = parts.LeastSquaresGain(gains, positive(draw, 1e-3))
            law.step(inputs, leak, box, *estimates(draw, n))
    else:
        filt = parts.CompositeFilter(c.robot.core, gains.composite, positive(draw, 1e-3))
        filt.update(vector(draw, n), vector(draw, n), matrix(draw, n, 8), *estimates(draw, n))
        filt.record_torque(vector(draw, n), vector(draw, n))
        for name in ("W", "eps", "phi", "row_weight"):  # inputs in range: outputs finite
            assert np.all(np.isfinite(getattr(filt, name))), f"a returned filter has a non-finite {name}"


def case_plant_method_order(draw, c):
    name = draw.choice(("semi_implicit_euler", "rosenbrock2", "", "Rosenbrock2", "rk4",
                        "rosenbrock2\0", "é" * 1000, "x" * 100000))
    assert c.core.plant_method_order(name) in (1, 2)


CASES: dict[str, Callable] = {
    name.removeprefix("case_"): function for name, function in sorted(globals().items())
    if name.startswith("case_")
}


def run_case(name: str, draw: Draw) -> str:
    """One fuzzed call: its outcome ("returned", "refused", "diverged"), or raises what the
    core must never raise (the caller reports it)."""
    c = context()
    try:
        CASES[name](draw, c)
    except c.core.SimulationDiverged:
        return "diverged"
    except (ValueError, TypeError):
        return "refused"
    return "returned"


# --- the measurement: batches in subprocesses ----------------------------------------------

def run_batch(first_seed: int, calls: int) -> dict:
    """Runs seeds first_seed .. first_seed + calls - 1 in this process (the worker)."""
    names = sorted(CASES)
    outcomes: Counter = Counter()
    unexpected = []
    for seed in range(first_seed, first_seed + calls):
        name = names[seed % len(names)]
        print(f"{name} {seed}", file=sys.stderr, flush=True)  # the last line names a crash
        try:
            outcomes[run_case(name, NumpyDraw(seed))] += 1
        except Exception as error:  # noqa: BLE001 (counted and reported)
            outcomes["unexpected"] += 1
            unexpected.append(dict(case=name, seed=seed, error=f"{type(error).__name__}: {error}"))
    return dict(outcomes=dict(outcomes), unexpected=unexpected)


def measure(calls: int, batch: int, python: str, env: dict | None = None) -> dict:
    """`calls` fuzzed calls in batches of `batch`, each batch in a fresh `python` process. A
    batch whose process dies is counted as one crash (its last call named from stderr) and
    the rest of the batch is rerun after the crashing call."""
    totals: Counter = Counter()
    crashes, unexpected = [], []
    seed, end = 0, calls
    start = time.perf_counter()
    while seed < end:
        count_ = min(batch, end - seed)
        done = subprocess.run([python, "-m", "apfc.studies.fuzz_core", "--worker", str(seed),
                               str(count_)], capture_output=True, text=True, env=env)
        if done.returncode == 0:
            result = json.loads(done.stdout.splitlines()[-1])
            totals.update(result["outcomes"])
            unexpected += result["unexpected"]
            seed += count_
            continue
        lines = [line for line in done.stderr.splitlines() if line.count(" ") == 1
                 and line.split()[0] in CASES]
        name, crashed = (lines[-1].split() if lines else ("?", str(seed)))
        crashed = int(crashed)
        signal_name = (signal.Signals(-done.returncode).name if done.returncode < 0
                       else f"exit {done.returncode}")
        report = [line for line in done.stderr.splitlines() if "ERROR" in line or "runtime error"
                  in line][:3]
        crashes.append(dict(case=name, seed=crashed, signal=signal_name, report=report))
        totals["crashes"] += 1
        totals["completed_before_crash"] += crashed - seed
        seed = crashed + 1
    outcomes = {k: v for k, v in totals.items() if k != "completed_before_crash"}
    # The calls of a crashed batch before the crash were run but not classified.
    return dict(calls=calls, batch=batch, seconds=round(time.perf_counter() - start, 1),
                outcomes=outcomes, unclassified_before_crash=totals["completed_before_crash"],
                crashes=crashes, unexpected=unexpected, cases=sorted(CASES))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--calls", type=int, default=20000)
    parser.add_argument("--batch", type=int, default=500)
    parser.add_argument("--json", type=Path)
    parser.add_argument("--worker", nargs=2, type=int, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        print(json.dumps(run_batch(*args.worker)))
        return 0
    result = measure(args.calls, args.batch, sys.executable, dict(os.environ))
    text = json.dumps(result, indent=2)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(text + "\n")
    print(json.dumps({k: result[k] for k in ("calls", "seconds", "outcomes")}))
    return 0 if not result["crashes"] and not result["unexpected"] else 1


if __name__ == "__main__":
    sys.exit(main())
