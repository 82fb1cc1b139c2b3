"""The identification motion (docs/identification.md): friction segments, then an
exciting trajectory for the payload.

*Friction segments.* Per joint, with every other joint held at the home posture (the
scenario reference's start), runs out and back at constant speed, at SPEEDS log-spaced
speeds from a third of the smallest prior Stribeck velocity up to the largest speed the
scenario's reference commands for that joint. Each run is `trajectory.back_and_forth`
with a ramp of RAMP s and a cruise of CRUISE s (shorter at high speed, where the joint's
range caps the distance, never below MIN_CRUISE s).

*Payload segment.* A finite Fourier series per joint (Swevers, Ganseman, Tukel, De
Schutter and Van Brussel, IEEE Trans. Robotics and Automation 13(5), 1997),

    q_j(t) = c_j + s_j sum_l (a_jl sin(l w t) + b_jl cos(l w t)) / (l w)

with HARMONICS harmonics of the base frequency w = 2 pi / PERIOD, played for REPEATS
periods inside a smooth envelope (so that it starts and ends at rest). s_j scales each
joint onto its limits (position with a margin, SPEED_FRACTION of the velocity limit,
ACCELERATION_LIMIT); the shape (a, b) minimises the condition number of the payload
regressor [m0 Y_m, I0 Y_I] stacked over the samples and joints (the columns scaled by a
nominal payload so that the number does not depend on units), over random starts and a
Nelder-Mead refinement.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from apfc import trajectory
from apfc.errors import ScenarioError

SPEEDS = 7
RAMP = 0.25  # s
CRUISE = 3.0  # s: a coarse-sensing run's mean torque converges with the cruise's length
MIN_CRUISE = 0.6  # s
MAX_SWEEP = {"revolute": 3.0, "prismatic": 0.3}  # rad / m: the longest run (capped by the range)
MARGIN = {"revolute": 0.1, "prismatic": 0.005}  # rad / m kept free at each limit
SPEED_FRACTION = 0.8  # of the velocity limit
ACCELERATION_LIMIT = {"revolute": 8.0, "prismatic": 1.0}  # rad/s^2 / m/s^2
HARMONICS = 3
PERIOD = 8.0  # s
REPEATS = 2
ENVELOPE = 1.5  # s of smooth ramp at each end of the payload segment
CANDIDATES = 12
REFINEMENT = 150  # Nelder-Mead evaluations
GRID = 48  # samples per period for the condition number
DEFAULT_VS = 0.05
# The pre-sliding segment (docs/identification.md, "The pre-sliding segment"): per joint a
# sinusoid of this frequency (Hz; sigma1 x' is then 10-40 % of sigma0 x on the shipped arms,
# and it stays far below the 8 Hz filter of apfc identify), for this many cycles, whose
# motion reaches this fraction of the prior break-away displacement, with holds of
# PRESLIDING_HOLD s before and after.
PRESLIDING_FREQUENCY = 2.0
PRESLIDING_CYCLES = 12
PRESLIDING_FRACTION = 0.3
PRESLIDING_HOLD = 1.0
PRESLIDING_RAMP = 3  # cycles over which the amplitude rises (and falls): a joint that rests
                     # with its friction loaded (a vertical joint after a move) unloads it
PRESLIDING_SETTLE = 3.0  # s held before the first segment when the segments are alone
UNBOUNDED = 4 * math.pi + 0.1


@dataclass
class Excitation:
    reference: trajectory.Reference
    segments: list[tuple[str, float, float]]  # (label, t0, t1)
    speeds: dict[str, list[float]]
    condition_number: float
    random_condition_number: float
    home: np.ndarray


def joint_limits(robot):
    """(kind, lower, upper, velocity limit) per joint from the robot's model; unbounded
    revolute joints get -pi..pi."""
    model = robot.pinocchio_model()
    out = []
    for joint_id in range(1, model.njoints):
        joint = model.joints[joint_id]
        kind = "prismatic" if "P" in joint.shortname().replace("JointModel", "") else "revolute"
        i = joint.idx_v
        lo, hi = float(model.lowerPositionLimit[i]), float(model.upperPositionLimit[i])
        if not (math.isfinite(lo) and math.isfinite(hi)) or hi - lo > UNBOUNDED:
            lo, hi = -math.pi, math.pi
        speed = float(model.velocityLimit[i])
        if not (math.isfinite(speed) and speed > 0):
            speed = math.inf
        out.append((kind, lo + MARGIN[kind], hi - MARGIN[kind], speed))
    return out


def _smoothstep(x):
    """The quintic 10x^3 - 15x^4 + 6x^5 and its first two derivatives (in x)."""
    x = np.clip(x, 0.0, 1.0)
    return (x**3 * (10 - 15 * x + 6 * x**2), 30 * x**2 * (1 - x) ** 2,
            60 * x * (1 - x) * (1 - 2 * x))


def _move(q0, q1, speed_limits, dt):
    """A rest-to-rest quintic move from q0 to q1, at most half the velocity limits."""
    distance = np.abs(q1 - q0)
    with np.errstate(divide="ignore", invalid="ignore"):
        needed = np.where(np.isfinite(speed_limits), 1.875 * distance / (0.5 * speed_limits), 0)
    duration = max(1.0, float(np.max(needed)), float(np.sqrt(5.8 * np.max(distance) / 2.0)))
    steps = int(math.ceil(duration / dt))
    t = np.arange(steps + 1) * dt
    s, ds, dds = _smoothstep(t / (steps * dt))
    T = steps * dt
    return (q0 + np.outer(s, q1 - q0), np.outer(ds / T, q1 - q0), np.outer(dds / T**2, q1 - q0))


def _fourier(coefficients, t, w):
    """u, u', u'' of the unit series sum_l (a_l sin(l w t) + b_l cos(l w t)) / (l w)."""
    L = coefficients.shape[-1] // 2
    a, b = coefficients[..., :L], coefficients[..., L:]
    l = np.arange(1, L + 1)
    phase = np.outer(t, l * w)
    sin, cos = np.sin(phase), np.cos(phase)
    u = (sin @ (a / (l * w)).T) + (cos @ (b / (l * w)).T)
    du = (cos @ a.T) - (sin @ b.T)
    ddu = -(sin @ (a * l * w).T) - (cos @ (b * l * w).T)
    return u, du, ddu


class PayloadDesign:
    """The exciting trajectory's shape, scaled onto the limits, and its condition number."""

    def __init__(self, robot, limits, dt, nominal):
        self.robot, self.limits = robot, limits
        self.n = robot.nv
        self.w = 2 * math.pi / PERIOD
        self.center = np.array([(lo + hi) / 2 for _, lo, hi, _ in limits])
        self.half_range = np.array([(hi - lo) / 2 for _, lo, hi, _ in limits])
        self.speed = np.array([SPEED_FRACTION * s for *_, s in limits])
        self.accel = np.array([ACCELERATION_LIMIT[k] for k, *_ in limits])
        self.grid = np.linspace(0.0, PERIOD, GRID + 1)[:-1]
        self.nominal = nominal

    def scaled(self, coefficients, t):
        u, du, ddu = _fourier(coefficients, self.grid, self.w)
        offset = u.mean(axis=0)
        u = u - offset
        with np.errstate(divide="ignore"):
            s = np.min([self.half_range / np.abs(u).max(axis=0),
                        self.speed / np.abs(du).max(axis=0),
                        self.accel / np.abs(ddu).max(axis=0)], axis=0)
        u, du, ddu = _fourier(coefficients, t, self.w)
        return self.center + s * (u - offset), s * du, s * ddu

    def condition_number(self, coefficients) -> float:
        q, v, a = self.scaled(coefficients, self.grid)
        return regressor_condition(self.robot, q, v, a, self.nominal)

    def optimise(self, rng):
        shape = (self.n, 2 * HARMONICS)
        best, best_cond = None, math.inf
        random_cond = None
        for k in range(CANDIDATES):
            candidate = rng.normal(size=shape)
            cond = self.condition_number(candidate)
            if k == 0:
                random_cond = cond
            if cond < best_cond:
                best, best_cond = candidate, cond
        result = minimize(lambda x: math.log(self.condition_number(x.reshape(shape))),
                          best.ravel(), method="Nelder-Mead",
                          options={"maxfev": REFINEMENT, "xatol": 1e-4, "fatol": 1e-6})
        if math.exp(result.fun) < best_cond:
            best, best_cond = result.x.reshape(shape), math.exp(result.fun)
        return best, best_cond, random_cond


def regressor_condition(robot, q, v, a, nominal) -> float:
    """cond([m0 Y_m, I0 Y_I]) over the samples and joints (docs/method.md (16) at
    qr' = q', qr'' = q'')."""
    rows = []
    for qk, vk, ak in zip(q, v, a):
        Y = robot.regressors(qk, vk, vk, ak)
        rows.append(np.column_stack([nominal[0] * Y.Y_m, nominal[1] * Y.Y_I]))
    s = np.linalg.svd(np.vstack(rows), compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else math.inf


class _Timeline:
    """The motion being built: pieces of (q, v, a) at the control period, and the labelled
    segments' times."""

    def __init__(self, home, dt):
        self.dt = dt
        self.q, self.v, self.a = [home[None]], [np.zeros((1, len(home)))], \
            [np.zeros((1, len(home)))]
        self.segments = []
        self.clock = 0.0

    def append(self, q, v, a, label=None):
        start = self.clock
        self.q.append(q[1:])
        self.v.append(v[1:])
        self.a.append(a[1:])
        self.clock += (len(q) - 1) * self.dt
        if label:
            self.segments.append((label, start, self.clock))

    def reference(self) -> trajectory.Reference:
        Q, V, A = np.vstack(self.q), np.vstack(self.v), np.vstack(self.a)
        return trajectory.Reference(np.arange(len(Q)) * self.dt, Q, V, A)


def design(scenario, seed: int = 0, presliding: str | None = None) -> Excitation:
    """The identification motion for the scenario's arm, sampled at its control period.
    presliding: None (none), "append" (the pre-sliding segments after the payload segment)
    or "only" (the pre-sliding segments alone: no friction runs, no payload segment, and
    condition numbers NaN)."""
    if presliding not in (None, "append", "only"):
        raise ValueError(f"presliding must be None, 'append' or 'only', got {presliding!r}")
    robot = scenario.robot_model()
    dt = scenario.timing.control_period
    limits = joint_limits(robot)
    reference = scenario.reference_samples()
    home = np.array([np.clip(x, lo, hi) for x, (_, lo, hi, _) in zip(reference.q[0], limits)])
    timeline = _Timeline(home, dt)
    speeds, cond, random_cond = {}, math.nan, math.nan
    if presliding != "only":
        speeds = _friction_runs(timeline, scenario, robot.joint_names, limits, home,
                                trajectory.peak_speed(reference))
        nominal = (max(scenario.payload.mass, 1.0), max(scenario.payload.inertia, 0.01))
        payload = PayloadDesign(robot, limits, dt, nominal)
        coefficients, cond, random_cond = payload.optimise(np.random.default_rng(seed))
        _payload_segment(timeline, payload, coefficients, home, limits)
    if presliding == "only":  # the controller settles on the arm's load first
        steps = int(math.ceil(PRESLIDING_SETTLE / dt))
        rest = np.zeros((steps + 1, len(home)))
        timeline.append(np.repeat(home[None], steps + 1, axis=0), rest, rest, "settle")
    if presliding:
        _presliding_segments(timeline, scenario, robot, home)
    return Excitation(timeline.reference(), timeline.segments, speeds, cond, random_cond, home)


def presliding_amplitude(scenario, robot, home, j) -> tuple[float, float]:
    """(reference amplitude, expected motion amplitude) of joint j's pre-sliding segment
    (docs/identification.md, "The pre-sliding segment"). In pre-sliding the LuGre friction
    (docs/method.md §2) is, for |z| well below its bound, a spring and a damper,
    tau_F ~ sigma0 x + (sigma1 + Fv) x', so with the scenario's PID
    (tau = Kp e + Kd e' + Ki int e) the joint of inertia J (H_jj at home, with the
    scenario's payload) follows the reference r by

        x / r = (Kp + Kd s + Ki / s) / (J s^2 + (sigma1 + Fv + Kd) s + sigma0 + Kp + Ki / s)

    at s = i 2 pi PRESLIDING_FREQUENCY. The motion is to reach PRESLIDING_FRACTION of the
    prior break-away displacement max Fs / sigma0, which keeps the bristles near their
    linear range and the torque well below Fc."""
    prior = {f.joint: f for f in scenario.friction}
    name = robot.joint_names[j]
    if name in prior:
        spec = prior[name]
        sigma0, sigma1 = spec.sigma0, spec.sigma1
        Fs, Fv = max(np.atleast_1d(spec.Fs)), max(np.atleast_1d(spec.Fv))
    else:  # apfc init's class rule: break-away at 0.2 mrad
        sigma0, sigma1, Fs, Fv = 1e4, 200.0, 2.0, 0.0
    pid = scenario.controllers.pid
    Kp, Kd, Ki = (float(np.broadcast_to(np.asarray(g, dtype=float), (robot.nv,))[j])
                  for g in (pid.Kp, pid.Kd, pid.Ki))
    J = float(robot.terms(home, np.zeros(robot.nv)).H(scenario.payload.mass,
                                                      scenario.payload.inertia)[j, j])
    s = 2j * math.pi * PRESLIDING_FREQUENCY
    controller = Kp + Kd * s + Ki / s
    gain = abs(controller / (J * s * s + (sigma1 + Fv) * s + sigma0 + controller))
    motion = PRESLIDING_FRACTION * Fs / sigma0
    return motion / gain, motion


def _presliding_segments(timeline: _Timeline, scenario, robot, home) -> None:
    """Per joint, the others held at home: a hold of PRESLIDING_HOLD s, then a sinusoid of
    PRESLIDING_FREQUENCY about home, its amplitude raised over the first cycle and lowered
    over the last by a raised cosine (PRESLIDING_CYCLES cycles in all), then a hold again."""
    dt = timeline.dt
    for j, name in enumerate(robot.joint_names):
        amplitude, _ = presliding_amplitude(scenario, robot, home, j)
        period = 1.0 / PRESLIDING_FREQUENCY
        total = 2 * PRESLIDING_HOLD + PRESLIDING_CYCLES * period
        steps = int(math.ceil(total / dt))
        t = np.arange(steps + 1) * dt
        u = np.clip(t - PRESLIDING_HOLD, 0.0, PRESLIDING_CYCLES * period)
        w = 2 * math.pi * PRESLIDING_FREQUENCY
        inside = (t > PRESLIDING_HOLD) & (t < PRESLIDING_HOLD + PRESLIDING_CYCLES * period)
        # envelope e(u): 0 -> 1 over the first PRESLIDING_RAMP cycles, 1, 1 -> 0 over the
        # last ones (raised cosines)
        ramp = PRESLIDING_RAMP * period
        rise = np.clip(u / ramp, 0.0, 1.0)
        fall = np.clip((PRESLIDING_CYCLES * period - u) / ramp, 0.0, 1.0)
        e = 0.5 * (1 - np.cos(np.pi * rise)) * 0.5 * (1 - np.cos(np.pi * fall))
        de = (0.5 * np.pi / ramp * np.sin(np.pi * rise) * (rise < 1) * 0.5 * (1 - np.cos(np.pi * fall))
              - 0.5 * (1 - np.cos(np.pi * rise)) * 0.5 * np.pi / ramp * np.sin(np.pi * fall)
              * (fall < 1))
        dde = np.gradient(de, dt)
        x, dx, ddx = np.sin(w * u), w * np.cos(w * u), -w * w * np.sin(w * u)
        q = np.repeat(home[None], len(t), axis=0)
        v, a = np.zeros_like(q), np.zeros_like(q)
        q[:, j] += amplitude * e * x
        v[:, j] = amplitude * (de * x + e * dx) * inside
        a[:, j] = amplitude * (dde * x + 2 * de * dx + e * ddx) * inside
        timeline.append(q, v, a, f"presliding {name}")


def _friction_runs(timeline: _Timeline, scenario, names, limits, home, peak) -> dict:
    """Per joint, the back-and-forth runs at SPEEDS log-spaced speeds (the module's
    docstring), each from the same start; then back home. Returns the speeds per joint."""
    dt = timeline.dt
    prior_vs = {f.joint: min(np.atleast_1d(f.vs)) for f in scenario.friction}
    speed_limits = np.array([s for *_, s in limits])
    speeds = {}
    current = home.copy()
    for j, (kind, lo, hi, vlim) in enumerate(limits):
        if hi - lo <= 0:
            raise ScenarioError(f"joint {names[j]}: its limits leave no room for motion")
        v_hi = min(float(peak[j]), SPEED_FRACTION * vlim)
        v_lo = prior_vs.get(names[j], DEFAULT_VS if kind == "revolute" else 0.01) / 3
        if not v_hi > v_lo:
            v_hi = 10 * v_lo
        sweep_max = min(MAX_SWEEP[kind], hi - lo)
        v_hi = min(v_hi, sweep_max / (MIN_CRUISE + 2 * RAMP))
        joint_speeds = np.geomspace(v_lo, v_hi, SPEEDS)
        speeds[names[j]] = joint_speeds.tolist()
        for speed in joint_speeds:
            ramp = max(RAMP, speed / ACCELERATION_LIMIT[kind] * 2)
            # (less two periods: `half` below is rounded up to an even number of periods)
            cruise = min(CRUISE, sweep_max / speed - ramp - 2 * dt)
            # one way: ramp, cruise, ramp; trajectory.back_and_forth's Ta = fraction x half
            half = 2 * dt * math.ceil((2 * ramp + cruise) / (2 * dt))
            start = current.copy()  # every run starts at the same place: no move between
            start[j] = np.clip(home[j] - sweep_max / 2, lo, hi - sweep_max)
            if np.any(np.abs(start - current) > 1e-12):
                timeline.append(*_move(current, start, speed_limits, dt))
                current = start
            amplitude = np.zeros(len(home))
            amplitude[j] = speed * (half - ramp)
            run = trajectory.back_and_forth(start, amplitude, duration=2 * half, dt=dt,
                                            accel_fraction=ramp / half)
            timeline.append(run.q, run.v, run.a, f"friction {names[j]} {speed:.4g}")
        timeline.append(*_move(current, home, speed_limits, dt))
        current = home.copy()
    return speeds


def _payload_segment(timeline: _Timeline, payload: PayloadDesign, coefficients, home,
                     limits) -> None:
    """The exciting trajectory inside its smooth envelope e(t) (0 -> 1 over ENVELOPE, 1,
    1 -> 0 over the last ENVELOPE), shrunk back onto the limits that the envelope's own
    rate would pass, with the moves to its centre and back home."""
    dt = timeline.dt
    speed_limits = np.array([s for *_, s in limits])
    total = 2 * ENVELOPE + REPEATS * PERIOD
    steps = int(math.ceil(total / dt))
    t = np.arange(steps + 1) * dt
    q_f, v_f, a_f = payload.scaled(coefficients, t - ENVELOPE)
    rise, drise, ddrise = _smoothstep(t / ENVELOPE)
    fall, dfall, ddfall = _smoothstep((total - t) / ENVELOPE)
    e = rise * fall
    de = drise / ENVELOPE * fall - rise * dfall / ENVELOPE
    dde = ddrise / ENVELOPE**2 * fall - 2 * drise * dfall / ENVELOPE**2 + rise * ddfall / ENVELOPE**2
    centre = payload.center
    x, dx, ddx = q_f - centre, v_f, a_f
    v = de[:, None] * x + e[:, None] * dx
    a = dde[:, None] * x + 2 * de[:, None] * dx + e[:, None] * ddx
    with np.errstate(divide="ignore"):
        shrink = min(1.0, float(np.min(payload.speed / np.abs(v).max(axis=0))),
                     float(np.min(payload.accel / np.abs(a).max(axis=0))))
    q = centre + shrink * e[:, None] * x
    v, a = shrink * v, shrink * a
    timeline.append(*_move(home, centre, speed_limits, dt))
    timeline.append(q, v, a, "payload")
    timeline.append(*_move(centre, home, speed_limits, dt))
