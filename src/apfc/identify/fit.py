"""Friction and payload from a joint log (docs/identification.md; docs/method.md §11, (20)).

The log's applied torque is the rigid-body torque plus the friction (docs/method.md (1),
(4), (16) with qr' = q', qr'' = q''):

    tau = Y_R + m Y_m + I Y_I + tau_F

1. The positions are filtered forward and backward (a 4th-order Butterworth low-pass at
   `cutoff` Hz: no phase lag), and differentiated twice (5-point stencils); the torque is
   filtered the same way (Gautier's parallel filtering). The arm's model is evaluated
   where the effort acts: under a zero-order hold (`effort_held`), at the middle of the
   interval it is held over.
2. *Steady-velocity segments*: runs where one joint slides at a constant speed of one sign
   while every other joint rests. Each gives one point: the speed (the position change
   over the run's cruise less its ends, _kept_part: exact under encoder quantization),
   and the mean over every sample of tau - Y_R - m Y_m - I Y_I (the regressors every
   50 ms, by a cubic spline between), with its HAC standard error (Newey-West, automatic
   bandwidth: the torque is correlated in time; run_error).
3. *Dynamic rows*: every other sample (on a grid of 1/(2 cutoff), about independent after
   the filter) where a joint slides, away from reversals, gives one row per sliding joint.
4. One weighted nonlinear least-squares fit (scipy.optimize.least_squares) of
   (m, I, Fc, Fs, vs, Fv per joint and direction) to the segment points (weight 1/their
   standard error) and the dynamic rows (weight 1/the joint's rms residual), from a start
   found by alternating the per-direction Stribeck fits and the payload's linear least
   squares. At the solution (m, I) is exactly the payload least squares of all rows with
   the fitted friction removed (`payload_least_squares`).
5. Standard errors: sqrt(diag((J^T J)^-1)) of the weighted Jacobian J at the solution,
   after each group of rows is reweighted to unit variance over its degrees of freedom
   (segment groups never below their HAC errors: the Particle Data Group's scale
   factor max(1, sqrt(chi2/dof)); docs/identification.md, "The fit", 5).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares
from scipy.interpolate import CubicSpline
from scipy.signal import butter, savgol_filter, sosfiltfilt

from apfc.errors import ApfcInputError, LogError
from apfc.identify import stribeck

CUTOFF = 8.0  # Hz: the zero-phase low-pass on q and tau
SMOOTHING_WINDOW = 0.25  # s: velocity for the segment detection (Savitzky-Golay)
MIN_DURATION = 2.0  # s: a shorter log cannot hold a single useful segment
MIN_SEGMENT = 0.4  # s: the shortest run that counts as a steady segment
KEEP = (0.3, 0.75)  # the part of a run kept at least (a run with no longer cruise, below)
CRUISE_TOLERANCE = 0.05  # the cruise: the 0.25 s speed within this of the run's (plus 2 counts)
STEADY_TOLERANCE = 0.1  # the two halves' speeds agree within this (plus a count)
REST_FRACTION = 0.01
OFFSET_ROUNDS = 20  # the payload offset's fixed point (_with_offset): at most these steps,
OFFSET_TOLERANCE = 1e-8  # to this relative change (2e-10 m on 2 cm: far below any SE)


@dataclass
class SegmentPoint:
    joint: int
    sign: int
    speed: float       # signed mean velocity
    torque: float      # mean of tau - Y_R over the kept part
    y_m: float         # mean Y_m, Y_I of the joint over it
    y_I: float
    error: float       # standard error of the mean torque
    t0: float
    t1: float


@dataclass
class Identification:
    joint_names: list[str]
    friction: np.ndarray          # (n, 2, 4): joint, direction (+, -), (Fc, Fs, vs, Fv)
    friction_error: np.ndarray    # the same, standard errors
    mass: float
    inertia: float
    mass_error: float
    inertia_error: float
    points: list[SegmentPoint]
    residual_rms: dict
    dynamic_rows: int
    log_duration: float
    notes: list[str] = field(default_factory=list)
    resolution: np.ndarray | None = None  # per joint: the encoder count (or noise level)
    payload_offset: object = None  # apfc.identify.offset.PayloadWithOffset when fitted

    def curve(self, joint: int, direction: int) -> np.ndarray:
        """(Fc, Fs, vs, Fv) to evaluate the fitted curve with (where vs was not identified,
        Fs = Fc and any vs gives the same curve: 1 is put in its place)."""
        params = self.friction[joint, direction].copy()
        params[2] = params[2] if np.isfinite(params[2]) else 1.0
        return params

    def segment_residuals(self) -> np.ndarray:
        """Each point's torque minus the fitted model at its speed, payload included."""
        out = []
        for p in self.points:
            params = self.curve(p.joint, 0 if p.sign > 0 else 1)
            out.append(p.torque - self.mass * p.y_m - self.inertia * p.y_I
                       - float(stribeck.torque(p.speed, params)))
        return np.array(out)


def uniform_samples(t, *arrays):
    """(t, dt, arrays) on a uniform time grid: the log's own when its steps are uniform to
    1e-6 of the median step, else each column interpolated onto the median step's grid."""
    steps = np.diff(t)
    dt = float(np.median(steps))
    if np.max(np.abs(steps - dt)) <= 1e-6 * dt:
        return t, dt, arrays
    grid = t[0] + dt * np.arange(int(np.floor((t[-1] - t[0]) / dt)) + 1)
    return grid, dt, tuple(np.column_stack([np.interp(grid, t, a[:, j]) for j in range(a.shape[1])])
                           for a in arrays)


def position_resolution(q: np.ndarray) -> np.ndarray:
    """Per joint: the encoder count where the position is quantized (most steps are 0 or
    one count), else the white-noise level from the second differences."""
    out = np.empty(q.shape[1])
    for j in range(q.shape[1]):
        steps = np.abs(np.diff(q[:, j]))
        moving = steps[steps > 0]
        if moving.size and np.mean(steps == 0) > 0.2:
            out[j] = float(np.min(moving))
        else:
            second = np.diff(q[:, j], 2)
            out[j] = 1.4826 * float(np.median(np.abs(second - np.median(second)))) / np.sqrt(6)
    return np.maximum(out, 1e-12)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))


@dataclass
class Signals:
    """The log on a uniform grid, filtered and differentiated (steps 1 of the docstring)."""

    t: np.ndarray
    dt: float
    q: np.ndarray         # as logged (quantized)
    tau: np.ndarray
    q_f: np.ndarray       # zero-phase filtered, and its derivatives
    v_f: np.ndarray
    a_f: np.ndarray
    tau_f: np.ndarray
    v_s: np.ndarray       # the detection's velocity (the position change over a window)
    resolution: np.ndarray
    floor: np.ndarray     # the speed below which a joint counts as not moving


@dataclass
class _Rows:
    """The fit's rows: the steady points and the dynamic rows (steps 2 and 3)."""

    seg_j: np.ndarray
    seg_dir: np.ndarray
    seg_v: np.ndarray
    seg_tau: np.ndarray
    seg_m: np.ndarray
    seg_I: np.ndarray
    row_j: np.ndarray
    dyn_dir: np.ndarray
    dyn_v: np.ndarray
    dyn_tau: np.ndarray
    dyn_R: np.ndarray
    dyn_m: np.ndarray
    dyn_I: np.ndarray


def identify(log, robot, prior=None, cutoff: float = CUTOFF,
             identify_payload: bool = True, effort_held: bool = True,
             fit_offset: bool = False) -> Identification:
    """Identify the friction of every joint and the payload (m, I at the robot's payload
    frame and offset) from `log` (apfc.logs.JointLog, joints in the robot's order).
    prior: (mass, inertia) used when the log does not excite the payload or
    identify_payload is false. effort_held: the effort logged at t_k is the torque held
    over [t_k, t_k+1) (a zero-order hold, as apfc simulate and a torque-commanding driver
    record it), so that the arm's model is evaluated at the interval's middle; false for an
    effort sampled at t_k. fit_offset: also fit the payload's centre of mass
    (apfc.identify.offset, docs/method.md (20b)) on the dynamic rows with the fitted friction
    removed, into `payload_offset`. LogError when the log cannot give every joint's
    friction. With one BLAS thread (the matrices are small: on a loaded machine threads made one SVD
    100 times slower)."""
    from threadpoolctl import threadpool_limits

    where = f"log {log.source}" if log.source else "log"
    if not (np.isfinite(cutoff) and cutoff >= 0):
        raise ApfcInputError(f"cutoff must be a frequency >= 0 Hz (0: no filter), got {cutoff}")
    if log.duration < MIN_DURATION:
        raise LogError(f"{where}: lasts {log.duration:.3g} s; at least {MIN_DURATION:g} s "
                       "(with steady-velocity runs of every joint) are needed")
    with threadpool_limits(limits=1, user_api="blas"):
        signals = conditioned_signals(log, cutoff, where)
        names = list(log.joint_names)
        runs, in_segment = _steady_runs(signals, names, where)
        states = model_states(signals, effort_held)
        cache, bodies = {}, {}
        body = None
        if fit_offset and identify_payload:
            from apfc.identify.offset import BodyRegressor

            body = BodyRegressor(robot)

        def body_rows(k):  # Y_body of (20b) at sample k
            if k not in bodies:
                bodies[k] = body.rows(states[0][k], states[1][k], states[3][k])
            return bodies[k]

        def at(c=None):  # the fit with the payload at the offset c (None: the robot's)
            def regressors(k):
                if k not in cache:
                    cache[k] = robot.regressors(*(x[k] for x in states))
                if c is None:
                    return cache[k]
                # Y_m at c: the torque of a unit point mass there (20b); Y_R, Y_I keep
                return cache[k]._replace(Y_m=body_rows(k) @ body.parameters(1.0, c, 0.0))

            payload = prior if prior is not None else (0.0, 0.0)
            points, series = _segment_points(signals, runs, regressors, payload, log.t[0])
            row_k, *dynamic = _dynamic_rows(signals, in_segment, regressors, cutoff, states[1])
            rows = _rows(points, *dynamic)
            ident = _fit(rows, points, series, names, where, prior, identify_payload,
                         log.duration)
            ident.resolution = signals.resolution
            return ident, rows, row_k

        ident, rows, row_k = at()
        if body is not None:
            ident = _with_offset(robot, body_rows, at, ident, rows, row_k)
        return ident


def _with_offset(robot, body_rows, at, ident, rows, row_k):
    """The offset c as the fixed point of one round (the joint fit at c, then the offset fit
    with its friction: both move with c), by scipy.optimize.fixed_point (Steffensen's
    acceleration of the alternation, which alone converges linearly); the result is the
    joint fit at that offset, with the offset fit."""
    from scipy.optimize import fixed_point

    first = _offset_fit(robot, body_rows, ident, rows, row_k, robot.payload_offset)
    if first is None:
        return ident

    def round_(c):
        return _offset_fit(robot, body_rows, *at(c), c).offset

    try:
        c = fixed_point(round_, first.offset, xtol=OFFSET_TOLERANCE, maxiter=OFFSET_ROUNDS)
    except RuntimeError:  # not converged: the last round's offset, noted
        c = round_(first.offset)
        ident.notes.append(f"the payload offset did not converge in {OFFSET_ROUNDS} rounds")
    notes = ident.notes
    ident, rows, row_k = at(c)
    ident.notes[:0] = [n for n in notes if n not in ident.notes]
    ident.payload_offset = _offset_fit(robot, body_rows, ident, rows, row_k, c)
    return ident


def _offset_fit(robot, body_rows, ident, rows: _Rows, row_k, start_offset):
    """The payload with its offset (apfc.identify.offset) from the dynamic rows, with the
    joint fit's weights and friction, started at its (m, I) and start_offset. None (noted)
    when the log has too few dynamic rows."""
    from apfc.identify import offset

    if rows.row_j.size < 10:
        ident.notes.append("too few dynamic rows to fit the payload offset: taken as known")
        return None
    body = offset.BodyRegressor(robot)
    Y = np.array([body_rows(k)[j] for k, j in zip(row_k, rows.row_j)])
    friction = np.array([[ident.curve(j, d) for d in (0, 1)]
                         for j in range(len(ident.joint_names))])
    target = rows.dyn_tau - rows.dyn_R - _friction_torque(friction, rows.row_j, rows.dyn_dir,
                                                          rows.dyn_v)
    weights = 1.0 / np.array([ident.residual_rms["dynamic_rows_per_joint"][j]
                              for j in rows.row_j])
    return offset.fit(body, Y, target, weights, (ident.mass, np.asarray(start_offset, float),
                                                 ident.inertia))


def conditioned_signals(log, cutoff, where) -> Signals:
    """The uniform grid, the zero-phase filter (Gautier's parallel filtering) with
    4th-order derivatives of the filtered positions (5-point Savitzky-Golay stencils, so that
    a smooth motion's velocity and acceleration are exact to O(dt^4)), and the detection's
    velocity."""
    t, dt, (q, tau) = uniform_samples(log.t - log.t[0], log.position, log.effort)
    if cutoff:
        sos = butter(4, min(cutoff, 0.4 / dt), fs=1.0 / dt, output="sos")
        q_f, tau_f = sosfiltfilt(sos, q, axis=0), sosfiltfilt(sos, tau, axis=0)
    else:  # a noise-free (or already filtered) log: the samples as they are
        q_f, tau_f = q, tau
    v_f = savgol_filter(q_f, 5, 4, deriv=1, delta=dt, axis=0)
    a_f = savgol_filter(q_f, 5, 4, deriv=2, delta=dt, axis=0)
    half_window = max(1, int(round(SMOOTHING_WINDOW / dt / 2)))
    if 2 * half_window >= len(t):
        raise LogError(f"{where}: too short for the {SMOOTHING_WINDOW:g} s velocity window")
    # The detection's velocity: the position change over the window centred on each sample
    # (a count of quantization is 1/(window) of speed, whatever the sample rate).
    v_s = np.empty_like(q)
    span = 2 * half_window * dt
    v_s[half_window:-half_window] = (q[2 * half_window:] - q[:-2 * half_window]) / span
    v_s[:half_window] = v_s[half_window]
    v_s[-half_window:] = v_s[-half_window - 1]
    resolution = position_resolution(q)
    return Signals(t, dt, q, tau, q_f, v_f, a_f, tau_f, v_s, resolution,
                    4 * resolution / SMOOTHING_WINDOW)


def model_states(s: Signals, effort_held: bool):
    """(q, qr', qr'') at which the arm's model meets the logged effort of each sample: the
    sample itself, or under a zero-order hold the middle of the interval the effort was held
    over, by the 4-point (cubic) midpoint rule (docs/method.md §11, (20a): x[k-1], x[k],
    x[k+1], x[k+2], exact to O(dt^4)). Without it a joint sliding through gravity sees
    g'(q) v dt/2 as friction: on the UR5's shoulder lift at 0.97 rad/s, 0.025 N m, 6 % of
    Fv v."""
    if not effort_held:
        return s.q_f, s.v_f, s.v_f, s.a_f
    out = []
    for x in (s.q_f, s.v_f, s.a_f):
        padded = np.concatenate([2 * x[:1] - x[1:2], x, 2 * x[-1:] - x[-2:-1],
                                 3 * x[-1:] - 2 * x[-2:-1]])
        out.append((9 * (padded[1:-2] + padded[2:-1]) - padded[:-3] - padded[3:]) / 16)
    return out[0], out[1], out[1], out[2]


def _steady_runs(s: Signals, names, where):
    """Step 2's runs: (joint, sign, k0, k1) of each steady kept part, and the mask of every
    run's samples (the dynamic rows leave them out). LogError for a joint and direction
    with fewer than 2 steady speeds."""
    n = len(names)
    moving = np.abs(s.v_s) > s.floor
    # A held joint rests when it drifts by less than REST_FRACTION of its own top speed
    # (fine encoders see the coupling's micro-motion of a held joint, which is no motion).
    resting = np.abs(s.v_s) <= np.maximum(
        s.floor, REST_FRACTION * np.percentile(np.abs(s.v_s), 99, axis=0))
    runs = []
    in_segment = np.zeros(s.q.shape, dtype=bool)
    for j in range(n):
        others = np.delete(np.arange(n), j)
        rest = resting[:, others].all(axis=1) if n > 1 else np.ones(len(s.t), dtype=bool)
        for sign in (1, -1):
            mask = moving[:, j] & ~resting[:, j] & (np.sign(s.v_s[:, j]) == sign) & rest
            for a, b in _runs(mask):
                if (b - a) * s.dt < MIN_SEGMENT:
                    continue
                k0, k1 = _kept_part(s, j, a, b)
                # Steady: the speeds over the kept part's quarters agree (a ramp or a
                # rest-to-rest move does not), within the tolerance plus two counts.
                edges = np.linspace(k0, k1, 5).astype(int)
                span = (edges[1] - edges[0]) * s.dt
                quarters = np.diff(s.q[edges, j]) / span
                mean = quarters.mean()
                slack = 2 * s.resolution[j] / span
                if np.abs(quarters - mean).max() > STEADY_TOLERANCE * abs(mean) + slack:
                    continue
                runs.append((j, sign, k0, k1))
                in_segment[a:b, :] = True
    for j in range(n):
        for sign, word in ((1, "positive"), (-1, "negative")):
            count = sum(1 for p in runs if p[0] == j and p[1] == sign)
            if count == 0:
                raise LogError(f"{where}: no steady-velocity segment for joint {names[j]} in "
                               f"the {word} direction (a run at constant speed while the "
                               "other joints rest; apfc excite writes such a motion)")
            if count < 2:
                raise LogError(f"{where}: joint {names[j]}, {word} direction: {count} "
                               "steady-velocity segment; at least 2 speeds are needed to "
                               "fit Fc and Fv (4 for Fs and vs too)")
    return runs, in_segment


def _kept_part(s: Signals, j: int, a: int, b: int) -> tuple[int, int]:
    """The samples [k0, k1) kept of joint j's run [a, b): its cruise, the stretch around the
    run's middle where the detection's speed (0.25 s windows) stays within CRUISE_TOLERANCE
    (plus two encoder counts per window) of the median speed of the run's middle half, less
    half a window at each end (a window there reaches into the ramp); at least the fixed
    part KEEP of the run (a short cruise, or a run that sticks and slips, whose window
    speed wanders more). The loop's settling after the ramp is kept: under good sensing the
    first 0.1 s of the part carries 12-16 times the error of a 0.1 s window in the run's
    middle (a relative 2.4e-3 to 4.1e-3 of the level on the three shipped arms), which is a
    few 1e-4 of a 2.5 s mean, far below the coarse preset's noise; leaving 0.6 s out there
    (where the excess has gone on every arm) costs a fifth of the cruise.

    Under coarse sensing the error of a run's mean falls as 1/length, not 1/sqrt(length):
    it is the ends' share of the PID's quantized swing and of the inertial term (a
    telescoping sum; docs/identification.md, "Why Fv of the Panda's joint 3 is
    noise-limited"), so the whole cruise is worth keeping: 30-75 % of a run was 45-55 % of
    the Panda's 2.8 s cruises."""
    k0, k1 = a + int(KEEP[0] * (b - a)), a + int(KEEP[1] * (b - a))
    v = s.v_s[a:b, j]
    middle = v[(b - a) // 4:(b - a) - (b - a) // 4]
    speed = float(np.median(middle)) if middle.size else float(np.median(v))
    close = np.abs(v - speed) <= CRUISE_TOLERANCE * abs(speed) + \
        2 * s.resolution[j] / SMOOTHING_WINDOW
    centre = (b - a) // 2
    if not close[centre]:
        return k0, k1
    lo, hi = centre, centre + 1
    while lo > 0 and close[lo - 1]:
        lo -= 1
    while hi < len(close) and close[hi]:
        hi += 1
    half_window = int(round(SMOOTHING_WINDOW / s.dt / 2))
    c0, c1 = a + lo + half_window, a + hi - half_window
    return (c0, c1) if c1 - c0 > k1 - k0 else (k0, k1)


def _segment_points(s: Signals, runs, regressors, payload, t_origin):
    """One SegmentPoint per steady run, with its sample series (segment_mean); the
    regressors every ~50 ms of the run (they vary slowly on it)."""
    seg_stride = max(1, int(round(0.05 / s.dt)))
    points, seg_series = [], []
    for j, sign, k0, k1 in runs:
        ks = np.unique(np.linspace(k0, k1 - 1, max(4, (k1 - k0) // seg_stride)).astype(int))
        Y = [regressors(int(k)) for k in ks]
        y_R = np.array([y.Y_R[j] for y in Y])
        y_m = np.array([y.Y_m[j] for y in Y])
        y_I = np.array([y.Y_I[j] for y in Y])
        level, error, run = segment_mean(s.tau[:, j], ks, y_R, k0, k1, y_m, y_I, payload)
        seg_series.append(run)
        speed = (s.q[k1, j] - s.q[k0, j]) / ((k1 - k0) * s.dt)
        # Y_m and Y_I averaged over every sample, as the torque is (over the regressor's
        # samples alone, their ends weigh 1/N too much: on the UR5's shoulder lift at
        # 0.97 rad/s, 0.072 N m of the payload's gravity counted as friction).
        y_m_mean, y_I_mean = _every_sample_means(run)
        points.append(SegmentPoint(j, sign, float(speed), level, y_m_mean, y_I_mean, error,
                                   float(s.t[k0] + t_origin), float(s.t[k1] + t_origin)))
    return points, seg_series


def _every_sample_means(series) -> tuple[float, float]:
    """The means of Y_m and Y_I over every sample of a run (segment_mean's series)."""
    means = series[:, 1:].mean(axis=0)
    return float(means[0]), float(means[1])


def _dynamic_rows(s: Signals, in_segment, regressors, cutoff, v_model):
    """Step 3: (sample, joint, speed, filtered torque, Y_R, Y_m, Y_I) of each sliding joint on a
    grid of 1/(2 cutoff), away from reversals (the speed stays above the threshold over
    +-1/cutoff) and outside the steady runs (counted there already). The speed is that of
    the model's state (v_model: model_states), where the friction meets the effort."""
    n = s.q.shape[1]
    cutoff = cutoff or CUTOFF  # without the filter: the default's grid and guard
    row_stride = max(1, int(round(0.5 / cutoff / s.dt)))
    slide = np.maximum(3 * s.floor, 0.05 * np.abs(s.v_f).max(axis=0))
    guard = max(1, int(round(1.0 / cutoff / s.dt)))
    sliding = np.abs(s.v_f) > slide
    steady = np.ones_like(sliding)
    for j in range(n):
        same = np.sign(s.v_f[:, j])
        for shift in (-guard, guard):
            rolled = np.roll(same, shift)
            steady[:, j] &= (rolled == same) & np.roll(sliding[:, j], shift)
    rows_mask = sliding & steady & ~in_segment
    rows_mask[:guard] = rows_mask[-guard:] = False
    grid = np.zeros(len(s.t), dtype=bool)
    grid[::row_stride] = True
    row_k, row_j = np.nonzero(rows_mask & grid[:, None])
    Y = [regressors(int(k)) for k in row_k]
    pick = [(np.array([getattr(y, name)[j] for y, j in zip(Y, row_j)]) if row_k.size
             else np.zeros(0)) for name in ("Y_R", "Y_m", "Y_I")]
    return (row_k, row_j, v_model[row_k, row_j], s.tau_f[row_k, row_j], *pick)


def _rows(points, row_j, dyn_v, dyn_tau, dyn_R, dyn_m, dyn_I) -> _Rows:
    return _Rows(seg_j=np.array([p.joint for p in points]),
                 seg_dir=np.array([0 if p.sign > 0 else 1 for p in points]),
                 seg_v=np.array([p.speed for p in points]),
                 seg_tau=np.array([p.torque for p in points]),
                 seg_m=np.array([p.y_m for p in points]),
                 seg_I=np.array([p.y_I for p in points]),
                 row_j=np.asarray(row_j, dtype=int), dyn_dir=(np.asarray(dyn_v) < 0).astype(int),
                 dyn_v=dyn_v, dyn_tau=dyn_tau, dyn_R=dyn_R, dyn_m=dyn_m, dyn_I=dyn_I)


class _Problem:
    """Step 4's weighted residuals and Jacobian of x = (m, I, friction) / scale."""

    def __init__(self, rows: _Rows, n, payload_free, prior, seg_w, dyn_w):
        self.r, self.n, self.payload_free, self.prior = rows, n, payload_free, prior
        self.seg_w, self.dyn_w = seg_w, dyn_w
        self.offset = 2 if payload_free else 0
        self.joints = np.concatenate([rows.seg_j, rows.row_j])
        self.dirs = np.concatenate([rows.seg_dir, rows.dyn_dir])
        self.v = np.concatenate([rows.seg_v, rows.dyn_v])
        self.scale = None

    def start(self, mass, inertia, friction):
        p0 = np.concatenate([[mass, inertia] if self.payload_free else [], friction.ravel()])
        self.scale = np.maximum(np.abs(p0), 1e-6)
        return p0 / self.scale

    def unpack(self, x):
        p = x * self.scale
        m, I = (p[0], p[1]) if self.payload_free else self.prior
        return m, I, p[self.offset:].reshape(self.n, 2, 4)

    def residuals(self, x):
        m, I, f = self.unpack(x)
        r = self.r
        r_seg = self.seg_w * (r.seg_tau - m * r.seg_m - I * r.seg_I
                              - _friction_torque(f, r.seg_j, r.seg_dir, r.seg_v))
        r_dyn = self.dyn_w * (r.dyn_tau - r.dyn_R - m * r.dyn_m - I * r.dyn_I
                              - _friction_torque(f, r.row_j, r.dyn_dir, r.dyn_v))
        return np.concatenate([r_seg, r_dyn])

    def jacobian(self, x):
        _, _, f = self.unpack(x)
        w = np.concatenate([self.seg_w, self.dyn_w])
        J = np.zeros((len(w), len(x)))
        if self.payload_free:
            J[:, 0] = -w * np.concatenate([self.r.seg_m, self.r.dyn_m])
            J[:, 1] = -w * np.concatenate([self.r.seg_I, self.r.dyn_I])
        for j in range(self.n):
            for d in (0, 1):
                sel = (self.joints == j) & (self.dirs == d)
                col = self.offset + 8 * j + 4 * d
                J[sel, col:col + 4] = -w[sel, None] * stribeck.jacobian(self.v[sel], f[j, d])
        return J * self.scale

    def solve(self, x0, bounds, max_nfev):
        return least_squares(self.residuals, x0, jac=self.jacobian, bounds=bounds,
                             x_scale="jac", xtol=1e-15, ftol=1e-15, gtol=1e-15,
                             max_nfev=max_nfev)


def _fit(rows: _Rows, points, seg_series, names, where, prior, identify_payload,
         duration) -> Identification:
    """Steps 4 and 5: the start, the joint fit, the reweighting and the standard errors."""
    n = len(names)
    notes = []
    payload_free = identify_payload and rows.row_j.size >= 10
    if identify_payload and not payload_free:
        notes.append("the log has too few dynamic rows to identify the payload: the prior kept")
    prior = tuple(prior) if prior is not None else (0.0, 0.0)
    seg_w = 1.0 / np.array([p.error for p in points])
    mass, inertia, friction, seg_w, dyn_w = _start(rows, seg_series, seg_w, n, names, where,
                                                   payload_free, prior)
    problem = _Problem(rows, n, payload_free, prior, seg_w, dyn_w)
    x0 = problem.start(mass, inertia, friction)
    lower, upper = _bounds(rows, n, payload_free)
    lower, upper = lower / problem.scale, upper / problem.scale
    result = problem.solve(np.clip(x0, lower + 1e-9, upper - 1e-9), (lower, upper), 100)
    for _ in range(2):
        _reweight(problem, result)
        result = problem.solve(result.x, (lower, upper), 40)
    mass, inertia, friction = problem.unpack(result.x)
    errors = _standard_errors(result, problem, lower, upper, names, notes)
    friction = friction.copy()
    for j in range(n):
        for d in (0, 1):
            count = int(((rows.seg_j == j) & (rows.seg_dir == d)).sum())
            if count < 4:
                i = problem.offset + 8 * j + 4 * d
                errors[i + 1:i + 3] = np.inf
                friction[j, d, 1] = friction[j, d, 0]
                friction[j, d, 2] = np.nan
                notes[:] = [note for note in notes if not note.startswith(
                    (f"{names[j]} {'+-'[d]} Fs ", f"{names[j]} {'+-'[d]} vs "))]
                notes.append(f"{names[j]} {'+-'[d]}: {count} steady speeds, Coulomb + "
                             "viscous fitted: Fs = Fc, vs not identified (the prior's kept)")
    for point, run in zip(points, seg_series):  # as the fit weighed them
        point.error = run_error(run, mass, inertia)
    offset = problem.offset
    mass_error, inertia_error = (errors[0], errors[1]) if payload_free else (np.nan, np.nan)
    r, segments = result.fun, len(rows.seg_v)
    rms = {"segments_weighted": float(np.sqrt(np.mean(r[:segments] ** 2))),
           "dynamic_rows_weighted": float(np.sqrt(np.mean(r[segments:] ** 2)))
           if len(rows.dyn_v) else None,
           "dynamic_rows_per_joint": [float(1.0 / problem.dyn_w[rows.row_j == j][0])
                                      if (rows.row_j == j).any() else None for j in range(n)]}
    return Identification(
        joint_names=names, friction=friction, friction_error=errors[offset:].reshape(n, 2, 4),
        mass=float(mass), inertia=float(inertia), mass_error=float(mass_error),
        inertia_error=float(inertia_error), points=points, residual_rms=rms,
        dynamic_rows=int(len(rows.dyn_v)), log_duration=float(duration), notes=notes)


def _start(rows: _Rows, seg_series, seg_w, n, names, where, payload_free, prior):
    """The start: alternate the per-direction Stribeck fits (stribeck.fit; Coulomb +
    viscous by weighted linear least squares for 2-3 speeds) and the payload least
    squares, twice. Returns (m, I, friction, segment weights, dynamic-row weights)."""
    mass, inertia = prior
    friction = np.zeros((n, 2, 4))
    dyn_w = np.ones(len(rows.dyn_v))
    for round_ in range(2):
        if round_ > 0:  # the segments' errors at the payload found (segment_mean)
            seg_w = 1.0 / np.array([run_error(b, mass, inertia) for b in seg_series])
        for j in range(n):
            for d in (0, 1):
                sel = (rows.seg_j == j) & (rows.seg_dir == d)
                level = rows.seg_tau[sel] - mass * rows.seg_m[sel] - inertia * rows.seg_I[sel]
                speed = rows.seg_v[sel]
                if sel.sum() >= 4:
                    friction[j, d], _, _ = stribeck.fit(speed, level, seg_w[sel],
                                                        where=f"{where}, joint {names[j]}")
                else:  # Coulomb + viscous only: sign(v) Fc + Fv v, weighted linear fit
                    A = np.column_stack([np.sign(speed), speed]) * seg_w[sel, None]
                    (Fc, Fv), *_ = np.linalg.lstsq(A, level * seg_w[sel], rcond=None)
                    friction[j, d] = [max(Fc, 1e-9), max(Fc, 1e-9), _tiny_vs(speed),
                                      max(Fv, 0.0)]
        if not payload_free:
            break
        removed_seg = rows.seg_tau - _friction_torque(friction, rows.seg_j, rows.seg_dir,
                                                      rows.seg_v)
        removed_dyn = rows.dyn_tau - rows.dyn_R - _friction_torque(friction, rows.row_j,
                                                                   rows.dyn_dir, rows.dyn_v)
        (mass, inertia), _ = payload_least_squares(
            np.column_stack([np.concatenate([rows.seg_m, rows.dyn_m]),
                             np.concatenate([rows.seg_I, rows.dyn_I])]),
            np.concatenate([removed_seg, removed_dyn]), np.concatenate([seg_w, dyn_w]))
        residual = removed_dyn - mass * rows.dyn_m - inertia * rows.dyn_I
        for j in range(n):
            sel = rows.row_j == j
            if sel.any():
                dyn_w[sel] = 1.0 / max(float(np.sqrt(np.mean(residual[sel] ** 2))), 1e-9)
    return mass, inertia, friction, seg_w, dyn_w


def _bounds(rows: _Rows, n, payload_free):
    """The joint fit's bounds (stribeck.bounds; vs pinned far below the data, where the
    Stribeck term vanishes, for a direction with fewer than 4 speeds)."""
    lows, highs = [], []
    for j in range(n):
        for d in (0, 1):
            sel = (rows.seg_j == j) & (rows.seg_dir == d)
            low, high = stribeck.bounds(rows.seg_v[sel], rows.seg_tau[sel])
            if sel.sum() < 4:
                low[2], high[2] = _tiny_vs(rows.seg_v[sel]), _tiny_vs(rows.seg_v[sel]) * (1 + 1e-6)
                low[1], high[1] = 0.0, max(high[1], 1e-9)
            lows.append(low)
            highs.append(high)
    lower = np.concatenate([[-np.inf, -np.inf] if payload_free else [], *lows])
    upper = np.concatenate([[np.inf, np.inf] if payload_free else [], *highs])
    return lower, upper


def _reweight(problem: _Problem, result) -> None:
    """Honest weights (feasible generalised least squares): each group of rows (a joint's
    segment points per direction, a joint's dynamic rows) is rescaled so that its weighted
    residuals have unit variance over its degrees of freedom, never below the variance its
    HAC errors give (the Particle Data Group's scale factor S = max(1, sqrt(chi2 / dof)):
    with 3 degrees of freedom a group's chi2 is often small by chance, and a shrunken error
    hides the biases the HAC errors cannot see), and the dynamic rows' variance is inflated
    by (1 + rho)/(1 - rho) for the lag-1 correlation rho of their residuals (what the model
    misses is smooth, not white)."""
    rows, segments = problem.r, len(problem.r.seg_v)
    r_seg, r_dyn = result.fun[:segments], result.fun[segments:]
    for j in range(problem.n):
        for d in (0, 1):
            sel = (rows.seg_j == j) & (rows.seg_dir == d)
            dof = max(int(sel.sum()) - 4, 1)
            problem.seg_w[sel] /= max(np.sqrt(np.sum(r_seg[sel] ** 2) / dof), 1.0)
        sel = np.flatnonzero(rows.row_j == j)
        if sel.size > 2:
            r = r_dyn[sel]
            rho = float(np.clip(np.corrcoef(r[:-1], r[1:])[0, 1], 0.0, 0.95)) \
                if np.std(r) > 0 else 0.0
            inflation = np.sqrt(np.mean(r ** 2) * (1 + rho) / (1 - rho))
            problem.dyn_w[sel] /= max(inflation, 1e-3)


def _standard_errors(result, problem: _Problem, lower, upper, names, notes) -> np.ndarray:
    """sqrt(diag((J^T J)^-1)) of the weighted Jacobian at the solution; inf for what the
    data do not determine and for a parameter that stays on its bound (noted)."""
    covariance, determined = stribeck.covariance_of(result.jac / problem.scale)
    errors = np.sqrt(np.maximum(np.diag(covariance), 0.0))
    errors[~determined] = np.inf
    on_bound = (np.isclose(result.x, lower, rtol=1e-6, atol=1e-12) |
                np.isclose(result.x, upper, rtol=1e-6, atol=1e-12)) & (result.active_mask != 0)
    errors[on_bound] = np.inf
    for i in np.flatnonzero(on_bound[problem.offset:]):
        notes.append(f"{names[i // 8]} {'+-'[(i // 4) % 2]} {stribeck.NAMES[i % 4]} stays on "
                     "its bound: not identified by these speeds")
    return errors


def segment_mean(tau, ks, y_R, k0, k1, y_m=None, y_I=None, payload=(0.0, 0.0)):
    """The mean of tau - Y_R over EVERY sample k0..k1-1 of a steady run (Y_R, the arm's
    slowly varying part, computed at the samples ks and interpolated by a cubic spline:
    linear interpolation's error, h^2 Y_R''/12 on average, was 0.01 N m on the UR5's
    shoulder lift at 50 ms), its standard error, and the sample series behind it.

    Under coarse sensing the applied torque swings by several times the friction from one
    control period to the next (the PID's derivative term acts on quantized positions):
    a mean over the regressor's sparse samples alone aliases that swing (on the SCARA's
    joint 1, 3.2 N m rms of error on a friction of 0.7 N m; docs/identification.md).

    The standard error is the heteroskedasticity and autocorrelation consistent (HAC) one
    of the mean of tau - Y_R - m Y_m - I Y_I at payload = (m, I) (run_error): the payload's
    gravity changes along a long sweep, and left in, it would count as noise. Returns
    (level, error, series) with series (samples, 3): tau - Y_R, Y_m and Y_I at every
    sample (Y_m and Y_I interpolated as Y_R is)."""
    grid = np.arange(k0, k1)
    parts = [tau[k0:k1] - _interpolate(ks, y_R, grid)]
    for y in (y_m, y_I):
        parts.append(np.zeros(k1 - k0) if y is None else _interpolate(ks, y, grid))
    series = np.column_stack(parts)
    level = float(parts[0].mean())
    return level, run_error(series, *payload, level=level), series


def _interpolate(ks, y, grid) -> np.ndarray:
    """y (given at the increasing samples ks) at grid: a cubic spline from 4 samples on,
    else linear."""
    if len(ks) < 4:
        return np.interp(grid, ks, y)
    return CubicSpline(ks, y)(grid)


def run_error(series, mass, inertia, level=None) -> float:
    """The standard error of the mean of a run's tau - Y_R - m Y_m - I Y_I (segment_mean's
    series): sqrt(long-run variance / samples), the long-run variance by the Bartlett kernel
    with Newey and West's (1994) automatic bandwidth (arch.covariance.kernel.Bartlett;
    docs/method.md §11, (20c); docs/identification.md, "The fit", 2). The torque of a
    coarse-sensing PID is nearly periodic within a run (the limit cycle on the encoder's
    counts): the method of 5 batch means that this replaces saw batches of whole cycles
    agree by chance, and gave errors up to 27 times too small (the Panda's joint 5 at
    -0.035 rad/s: 0.0003 N m for a point 0.0094 N m off its true curve)."""
    from arch.covariance.kernel import Bartlett

    residual = series[:, 0] - mass * series[:, 1] - inertia * series[:, 2]
    level = float(series[:, 0].mean()) if level is None else level
    floor = 1e-6 * (abs(level) + 1e-12)
    if len(residual) < 3 or np.ptp(residual) <= floor:
        return floor
    long_run = float(Bartlett(residual, force_int=False).cov.long_run[0, 0])
    return max(float(np.sqrt(max(long_run, 0.0) / len(residual))), floor)


def _tiny_vs(v) -> float:
    """A Stribeck velocity so far below the slowest speed that the term is 0 on the data."""
    return float(np.abs(v).min()) / 100


def _friction_torque(friction, joints, dirs, v):
    out = np.zeros(len(v))
    for j in range(friction.shape[0]):
        for d in (0, 1):
            sel = (joints == j) & (dirs == d)
            if sel.any():
                out[sel] = stribeck.torque(v[sel], friction[j, d])
    return out


def payload_least_squares(Y: np.ndarray, target: np.ndarray, weights=None):
    """The batch least-squares payload: x = (m, I) minimising |W (Y x - target)|^2, with
    Y the rows (Y_m, Y_I) of the payload regressor (docs/method.md (16)) and target the
    torque with the arm's model and the friction removed. Returns (x, standard errors)."""
    Y = np.asarray(Y, dtype=float)
    target = np.asarray(target, dtype=float)
    w = np.ones(len(target)) if weights is None else np.asarray(weights, dtype=float)
    A, b = Y * w[:, None], target * w
    x, *_ = np.linalg.lstsq(A, b, rcond=None)
    return x, stribeck.standard_errors(A, A @ x - b, Y.shape[1])
