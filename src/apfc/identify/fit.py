"""Friction and payload from a joint log (docs/identification.md; docs/method.md §11, (20)).

The log's applied torque is the rigid-body torque plus the friction (docs/method.md (1),
(4), (16) with qr' = q', qr'' = q''):

    tau = Y_R + m Y_m + I Y_I + tau_F

1. The positions are filtered forward and backward (a 4th-order Butterworth low-pass at
   `cutoff` Hz: no phase lag), and differentiated twice; the torque is filtered the same
   way (Gautier's parallel filtering).
2. *Steady-velocity segments*: runs where one joint slides at a constant speed of one sign
   while every other joint rests. Each gives one point: the speed (the position change
   over the run's middle, exact under encoder quantization), and the mean over every sample of
   tau - Y_R - m Y_m - I Y_I, with its standard error from batch means (5 batches, so that
   correlated noise is counted honestly).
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
   (segment groups never below their batch-means errors: the Particle Data Group's scale
   factor max(1, sqrt(chi2/dof)); docs/identification.md, "The fit", 5).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import butter, sosfiltfilt

from apfc.errors import LogError
from apfc.identify import stribeck

CUTOFF = 8.0  # Hz: the zero-phase low-pass on q and tau
SMOOTHING_WINDOW = 0.25  # s: velocity for the segment detection (Savitzky-Golay)
MIN_DURATION = 2.0  # s: a shorter log cannot hold a single useful segment
MIN_SEGMENT = 0.4  # s: the shortest run that counts as a steady segment
KEEP = (0.3, 0.75)  # the part of a run kept: after the ramp and settling, before the stop
STEADY_TOLERANCE = 0.1  # the two halves' speeds agree within this (plus a count)
BATCHES = 5
REST_FRACTION = 0.01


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


def _uniform(t, *arrays):
    steps = np.diff(t)
    dt = float(np.median(steps))
    if np.max(np.abs(steps - dt)) <= 1e-6 * dt:
        return t, dt, arrays
    grid = t[0] + dt * np.arange(int(np.floor((t[-1] - t[0]) / dt)) + 1)
    return grid, dt, tuple(np.column_stack([np.interp(grid, t, a[:, j]) for j in range(a.shape[1])])
                           for a in arrays)


def _resolution(q: np.ndarray) -> np.ndarray:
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


def identify(log, robot, prior=None, cutoff: float = CUTOFF,
             identify_payload: bool = True) -> Identification:
    """See _identify; with one BLAS thread (the matrices are small: on a loaded machine
    threads made one SVD 100 times slower)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return _identify(log, robot, prior, cutoff, identify_payload)


def _identify(log, robot, prior, cutoff, identify_payload) -> Identification:
    """Identify the friction of every joint and the payload (m, I at the robot's payload
    frame and offset) from `log` (apfc.logs.JointLog, joints in the robot's order).
    prior: (mass, inertia) used when the log does not excite the payload or
    identify_payload is false. LogError when the log cannot give every joint's friction."""
    where = f"log {log.source}" if log.source else "log"
    if log.duration < MIN_DURATION:
        raise LogError(f"{where}: lasts {log.duration:.3g} s; at least {MIN_DURATION:g} s "
                       "(with steady-velocity runs of every joint) are needed")
    names = list(log.joint_names)
    n = len(names)
    t, dt, (q, tau) = _uniform(log.t - log.t[0], log.position, log.effort)
    sos = butter(4, min(cutoff, 0.4 / dt), fs=1.0 / dt, output="sos")
    q_f = sosfiltfilt(sos, q, axis=0)
    v_f = np.gradient(q_f, dt, axis=0)
    a_f = np.gradient(v_f, dt, axis=0)
    tau_f = sosfiltfilt(sos, tau, axis=0)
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
    resolution = _resolution(q)
    floor = 4 * resolution / SMOOTHING_WINDOW
    moving = np.abs(v_s) > floor
    # A held joint rests when it drifts by less than REST_FRACTION of its own top speed
    # (fine encoders see the coupling's micro-motion of a held joint, which is no motion).
    resting = np.abs(v_s) <= np.maximum(floor, REST_FRACTION * np.percentile(np.abs(v_s), 99, axis=0))

    points_idx = []  # (joint, sign, kept slice)
    in_segment = np.zeros((len(t), n), dtype=bool)
    for j in range(n):
        others = np.delete(np.arange(n), j)
        rest = resting[:, others].all(axis=1) if n > 1 else np.ones(len(t), dtype=bool)
        for sign in (1, -1):
            mask = moving[:, j] & ~resting[:, j] & (np.sign(v_s[:, j]) == sign) & rest
            for a, b in _runs(mask):
                if (b - a) * dt < MIN_SEGMENT:
                    continue
                k0 = a + int(KEEP[0] * (b - a))
                k1 = a + int(KEEP[1] * (b - a))
                # Steady: the speeds over the kept part's quarters agree (a ramp or a
                # rest-to-rest move does not), within the tolerance plus two counts.
                edges = np.linspace(k0, k1, 5).astype(int)
                span = (edges[1] - edges[0]) * dt
                quarters = np.diff(q[edges, j]) / span
                mean = quarters.mean()
                slack = 2 * resolution[j] / span
                if np.abs(quarters - mean).max() > STEADY_TOLERANCE * abs(mean) + slack:
                    continue
                points_idx.append((j, sign, k0, k1))
                in_segment[a:b, :] = True
    for j in range(n):
        for sign, word in ((1, "positive"), (-1, "negative")):
            count = sum(1 for p in points_idx if p[0] == j and p[1] == sign)
            if count == 0:
                raise LogError(f"{where}: no steady-velocity segment for joint {names[j]} in "
                               f"the {word} direction (a run at constant speed while the "
                               "other joints rest; apfc excite writes such a motion)")
            if count < 2:
                raise LogError(f"{where}: joint {names[j]}, {word} direction: {count} "
                               "steady-velocity segment; at least 2 speeds are needed to "
                               "fit Fc and Fv (4 for Fs and vs too)")

    # Regressors: segment samples every ~10 ms, dynamic rows every 1/(2 cutoff).
    seg_stride = max(1, int(round(0.05 / dt)))  # the regressor varies slowly on a run
    row_stride = max(1, int(round(0.5 / cutoff / dt)))
    cache = {}

    def regressors(k):
        if k not in cache:
            cache[k] = robot.regressors(q_f[k], v_f[k], v_f[k], a_f[k])
        return cache[k]

    points, seg_batches = [], []
    for j, sign, k0, k1 in points_idx:
        ks = np.unique(np.linspace(k0, k1 - 1, max(3, (k1 - k0) // seg_stride)).astype(int))
        Y = [regressors(int(k)) for k in ks]
        y_R = np.array([y.Y_R[j] for y in Y])
        y_m = np.array([y.Y_m[j] for y in Y])
        y_I = np.array([y.Y_I[j] for y in Y])
        level, error, batches = segment_mean(tau[:, j], ks, y_R, k0, k1, y_m, y_I,
                                             prior if prior is not None else (0.0, 0.0))
        seg_batches.append(batches)
        speed = (q[k1, j] - q[k0, j]) / ((k1 - k0) * dt)
        points.append(SegmentPoint(j, sign, float(speed), level,
                                   float(y_m.mean()), float(y_I.mean()), error,
                                   float(t[k0] + log.t[0]), float(t[k1] + log.t[0])))

    # Dynamic rows: a sliding joint, away from reversals (the speed stays above the
    # threshold over +-1/cutoff), not inside a steady segment (counted there already).
    slide = np.maximum(3 * floor, 0.05 * np.abs(v_f).max(axis=0))
    guard = max(1, int(round(1.0 / cutoff / dt)))
    sliding = np.abs(v_f) > slide
    steady = np.ones_like(sliding)
    for j in range(n):
        same = np.sign(v_f[:, j])
        for shift in (-guard, guard):
            rolled = np.roll(same, shift)
            steady[:, j] &= (rolled == same) & np.roll(sliding[:, j], shift)
    rows_mask = sliding & steady & ~in_segment
    rows_mask[:guard] = rows_mask[-guard:] = False
    row_k, row_j = [], []
    for k in range(0, len(t), row_stride):
        for j in np.flatnonzero(rows_mask[k]):
            row_k.append(k)
            row_j.append(j)
    row_k, row_j = np.array(row_k, dtype=int), np.array(row_j, dtype=int)
    Yrows = [regressors(int(k)) for k in row_k]
    dyn_R = np.array([Y.Y_R[j] for Y, j in zip(Yrows, row_j)])
    dyn_m = np.array([Y.Y_m[j] for Y, j in zip(Yrows, row_j)])
    dyn_I = np.array([Y.Y_I[j] for Y, j in zip(Yrows, row_j)])
    dyn_v = v_f[row_k, row_j] if row_k.size else np.zeros(0)
    dyn_tau = tau_f[row_k, row_j] if row_k.size else np.zeros(0)

    seg_j = np.array([p.joint for p in points])
    seg_dir = np.array([0 if p.sign > 0 else 1 for p in points])
    seg_v = np.array([p.speed for p in points])
    seg_tau = np.array([p.torque for p in points])
    seg_m = np.array([p.y_m for p in points])
    seg_I = np.array([p.y_I for p in points])
    seg_w = 1.0 / np.array([p.error for p in points])
    dyn_dir = (dyn_v < 0).astype(int)

    notes = []
    payload_free = identify_payload and row_k.size >= 10
    if identify_payload and not payload_free:
        notes.append("the log has too few dynamic rows to identify the payload: the prior kept")
    prior_mass, prior_inertia = prior if prior is not None else (0.0, 0.0)

    # Start: alternate the per-direction Stribeck fits and the payload least squares.
    mass, inertia = prior_mass, prior_inertia
    friction = np.zeros((n, 2, 4))
    dyn_w = np.ones(len(dyn_v))
    for round_ in range(2):
        if round_ > 0:  # the segments' errors at the payload found (segment_mean)
            seg_w = 1.0 / np.array([batch_error(b, mass, inertia) for b in seg_batches])
        for j in range(n):
            for d in (0, 1):
                sel = (seg_j == j) & (seg_dir == d)
                level = seg_tau[sel] - mass * seg_m[sel] - inertia * seg_I[sel]
                if sel.sum() >= 4:
                    friction[j, d], _, _ = stribeck.fit(seg_v[sel], level, seg_w[sel],
                                                        where=f"{where}, joint {names[j]}")
                else:  # Coulomb + viscous only: sign(v) Fc + Fv v, weighted linear fit
                    sign = np.sign(seg_v[sel])
                    A = np.column_stack([sign, seg_v[sel]]) * seg_w[sel, None]
                    (Fc, Fv), *_ = np.linalg.lstsq(A, level * seg_w[sel], rcond=None)
                    friction[j, d] = [max(Fc, 1e-9), max(Fc, 1e-9),
                                      _tiny_vs(seg_v[sel]), max(Fv, 0.0)]
        if not payload_free:
            break
        removed_seg = seg_tau - _friction_torque(friction, seg_j, seg_dir, seg_v)
        removed_dyn = dyn_tau - dyn_R - _friction_torque(friction, row_j, dyn_dir, dyn_v)
        (mass, inertia), _ = payload_least_squares(
            np.column_stack([np.concatenate([seg_m, dyn_m]), np.concatenate([seg_I, dyn_I])]),
            np.concatenate([removed_seg, removed_dyn]),
            np.concatenate([seg_w, dyn_w]))
        residual = removed_dyn - mass * dyn_m - inertia * dyn_I
        for j in range(n):
            sel = row_j == j
            if sel.any():
                dyn_w[sel] = 1.0 / max(float(np.sqrt(np.mean(residual[sel] ** 2))), 1e-9)

    # The joint fit of everything.
    p0 = np.concatenate([[mass, inertia] if payload_free else [], friction.ravel()])
    scale = np.maximum(np.abs(p0), 1e-6)
    offset = 2 if payload_free else 0

    def unpack(x):
        p = x * scale
        m, I = (p[0], p[1]) if payload_free else (prior_mass, prior_inertia)
        return m, I, p[offset:].reshape(n, 2, 4)

    def residuals(x):
        m, I, f = unpack(x)
        r_seg = seg_w * (seg_tau - m * seg_m - I * seg_I - _friction_torque(f, seg_j, seg_dir, seg_v))
        r_dyn = dyn_w * (dyn_tau - dyn_R - m * dyn_m - I * dyn_I
                         - _friction_torque(f, row_j, dyn_dir, dyn_v))
        return np.concatenate([r_seg, r_dyn])

    def jac(x):
        m, I, f = unpack(x)
        rows = len(seg_v) + len(dyn_v)
        J = np.zeros((rows, len(x)))
        w = np.concatenate([seg_w, dyn_w])
        if payload_free:
            J[:, 0] = -w * np.concatenate([seg_m, dyn_m])
            J[:, 1] = -w * np.concatenate([seg_I, dyn_I])
        joints = np.concatenate([seg_j, row_j])
        dirs = np.concatenate([seg_dir, dyn_dir])
        v = np.concatenate([seg_v, dyn_v])
        for j in range(n):
            for d in (0, 1):
                sel = (joints == j) & (dirs == d)
                col = offset + 8 * j + 4 * d
                J[sel, col:col + 4] = -w[sel, None] * stribeck.jacobian(v[sel], f[j, d])
        return J * scale

    lows, highs = [], []
    for j in range(n):
        for d in (0, 1):
            sel = (seg_j == j) & (seg_dir == d)
            low, high = stribeck.bounds(seg_v[sel], seg_tau[sel])
            if sel.sum() < 4:  # vs pinned far below the data: the Stribeck term vanishes
                low[2], high[2] = _tiny_vs(seg_v[sel]), _tiny_vs(seg_v[sel]) * (1 + 1e-6)
                low[1], high[1] = 0.0, max(high[1], 1e-9)
            lows.append(low)
            highs.append(high)
    lower = np.concatenate([[-np.inf, -np.inf] if payload_free else [], *lows]) / scale
    upper = np.concatenate([[np.inf, np.inf] if payload_free else [], *highs]) / scale
    x0 = np.clip(p0 / scale, lower + 1e-9, upper - 1e-9)
    result = least_squares(residuals, x0, jac=jac, bounds=(lower, upper), x_scale="jac",
                           xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=100)
    # Honest weights (feasible generalised least squares): each group of rows (a joint's
    # segment points per direction, a joint's dynamic rows) is rescaled so that its
    # weighted residuals have unit variance over its degrees of freedom, never below the
    # variance its batch means give (the Particle Data Group's scale factor
    # S = max(1, sqrt(chi2 / dof)): with 3 degrees of freedom a group's chi2 is often small
    # by chance, and a shrunken error hides the biases the batch means cannot see), and the dynamic
    # rows' variance is inflated by (1 + rho)/(1 - rho) for the lag-1 correlation rho of
    # their residuals (what the model misses is smooth, not white); then one more fit.
    for _ in range(2):
        r_seg, r_dyn = result.fun[:len(seg_v)], result.fun[len(seg_v):]
        for j in range(n):
            for d in (0, 1):
                sel = (seg_j == j) & (seg_dir == d)
                dof = max(int(sel.sum()) - 4, 1)
                seg_w[sel] /= max(np.sqrt(np.sum(r_seg[sel] ** 2) / dof), 1.0)
            sel = np.flatnonzero(row_j == j)
            if sel.size > 2:
                r = r_dyn[sel]
                rho = float(np.clip(np.corrcoef(r[:-1], r[1:])[0, 1], 0.0, 0.95)) \
                    if np.std(r) > 0 else 0.0
                inflation = np.sqrt(np.mean(r ** 2) * (1 + rho) / (1 - rho))
                dyn_w[sel] /= max(inflation, 1e-3)
        result = least_squares(residuals, result.x, jac=jac, bounds=(lower, upper),
                               x_scale="jac", xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=40)
    mass, inertia, friction = unpack(result.x)
    covariance, determined = stribeck.covariance_of(result.jac / scale)
    errors = np.sqrt(np.maximum(np.diag(covariance), 0.0))
    errors[~determined] = np.inf
    # A parameter on a bound is not determined by the data: no standard error.
    on_bound = (np.isclose(result.x, lower, rtol=1e-6, atol=1e-12) |
                np.isclose(result.x, upper, rtol=1e-6, atol=1e-12)) & (result.active_mask != 0)
    errors[on_bound] = np.inf
    for i in np.flatnonzero(on_bound[offset:]):
        notes.append(f"{names[i // 8]} {'+-'[(i // 4) % 2]} {stribeck.NAMES[i % 4]} stays on "
                     "its bound: not identified by these speeds")
    friction = friction.copy()
    for j in range(n):
        for d in (0, 1):
            sel = (seg_j == j) & (seg_dir == d)
            if sel.sum() < 4:
                i = offset + 8 * j + 4 * d
                errors[i + 1:i + 3] = np.inf
                friction[j, d, 1] = friction[j, d, 0]
                friction[j, d, 2] = np.nan
                notes[:] = [note for note in notes if not note.startswith(
                    (f"{names[j]} {'+-'[d]} Fs ", f"{names[j]} {'+-'[d]} vs "))]
                notes.append(f"{names[j]} {'+-'[d]}: {int(sel.sum())} steady speeds, Coulomb + "
                             "viscous fitted: Fs = Fc, vs not identified (the prior's kept)")
    for point, batches in zip(points, seg_batches):  # as the fit weighed them
        point.error = batch_error(batches, mass, inertia)
    friction_error = errors[offset:].reshape(n, 2, 4)
    mass_error, inertia_error = (errors[0], errors[1]) if payload_free else (np.nan, np.nan)
    r = result.fun
    rms = {"segments_weighted": float(np.sqrt(np.mean(r[:len(seg_v)] ** 2))),
           "dynamic_rows_weighted": float(np.sqrt(np.mean(r[len(seg_v):] ** 2)))
           if len(dyn_v) else None,
           "dynamic_rows_per_joint": [float(1.0 / dyn_w[row_j == j][0])
                                      if (row_j == j).any() else None for j in range(n)]}
    return Identification(
        joint_names=names, friction=friction, friction_error=friction_error,
        mass=float(mass), inertia=float(inertia), mass_error=float(mass_error),
        inertia_error=float(inertia_error), points=points, residual_rms=rms,
        dynamic_rows=int(len(dyn_v)), log_duration=float(log.duration), notes=notes)


def segment_mean(tau, ks, y_R, k0, k1, y_m=None, y_I=None, payload=(0.0, 0.0)):
    """The mean of tau - Y_R over EVERY sample k0..k1-1 of a steady run (Y_R, the arm's
    slowly varying part, computed at the samples ks and interpolated), its standard error,
    and the batch means behind it.

    Under coarse sensing the applied torque swings by several times the friction from one
    control period to the next (the PID's derivative term acts on quantized positions):
    a mean over the regressor's sparse samples alone aliases that swing (on the SCARA's
    joint 1, 3.2 N m rms of error on a friction of 0.7 N m; docs/identification.md).

    The standard error is that of batch means (BATCHES contiguous batches, so that
    correlated noise counts; Law and Kelton's method of batch means) of
    tau - Y_R - m Y_m - I Y_I at payload = (m, I): the payload's gravity changes along a
    long sweep, and left in, it would count as noise. Returns (level, error, batches)
    with batches (BATCHES, 3): the batch means of tau - Y_R, Y_m and Y_I."""
    grid = np.arange(k0, k1)
    parts = [tau[k0:k1] - np.interp(grid, ks, y_R)]
    for y in (y_m, y_I):
        parts.append(np.zeros(k1 - k0) if y is None else np.interp(grid, ks, y))
    batches = np.array([[b.mean() for b in np.array_split(x, BATCHES)] for x in parts]).T
    level = float(parts[0].mean())
    return level, batch_error(batches, *payload, level=level), batches


def batch_error(batches, mass, inertia, level=None) -> float:
    """The batch-means standard error of a run's tau - Y_R - m Y_m - I Y_I (segment_mean)."""
    residual = batches[:, 0] - mass * batches[:, 1] - inertia * batches[:, 2]
    error = float(np.std(residual, ddof=1) / np.sqrt(len(residual)))
    level = batches[:, 0].mean() if level is None else level
    return max(error, 1e-6 * (abs(level) + 1e-12))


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
