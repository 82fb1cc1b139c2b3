"""sigma0 and sigma1 from a pre-sliding segment (docs/identification.md, "The pre-sliding
segment"; docs/method.md §2 and §11).

In a pre-sliding segment one joint moves back and forth by a fraction of its break-away
displacement Fs/sigma0 while the others rest. The LuGre friction (docs/method.md (3)),

    z'    = v - sigma0 |v| z / g(v)
    tau_F = sigma0 z + sigma1 z' + Fv v,

is then nearly a spring and a damper (z ~ the displacement, z' ~ v). The fit keeps the whole
model: z is integrated along the measured (filtered) position exactly for a g frozen over
each sample step (dz/dx = 1 - sign(dx) sigma0 z / g: z relaxes towards sign(dx) g / sigma0
by exp(-sigma0 |dx| / g)), with g and Fv of the static fit (or the scenario's), and the
friction torque measured as tau - Y_R - m Y_m - I Y_I (docs/method.md (20)). (sigma0,
sigma1, z0) minimise the sum of squared residuals (scipy.optimize.least_squares); z0, the
bristles' state at the segment's start, is u max g / sigma0 with u in [-1, 1]. The standard
errors are the heteroskedasticity and autocorrelation consistent (HAC) sandwich
(J^T J)^-1 (N Omega) (J^T J)^-1 with Omega the Bartlett-kernel long-run covariance of the
scores J_k r_k at the Newey-West automatic bandwidth (arch; as (20c) for a mean): the
residuals of a fit on a filtered, quantized log are correlated in time.

A parameter counts as identified when the motion spans at least PRESLIDING_COUNTS encoder
counts (below that the encoder cannot show the bristles' deflection, whatever the fit says)
and the estimate is more than 3 standard errors from 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from apfc.errors import LogError

CUTOFF = 20.0  # Hz: the zero-phase low-pass of the pre-sliding fit (10 x the segment's 2 Hz:
               # the LuGre loop's corners at each reversal carry harmonics, and at apfc
               # identify's 8 Hz the filter biased sigma0 by -0.1 % on the SCARA, -0.85 % at
               # 4 Hz; docs/identification.md)
MIN_SEGMENT = 2.0  # s: the shortest pre-sliding segment fitted
MIN_REVERSALS = 4  # of the motion, in that segment
MIN_COUNTS = 2.0   # encoder counts the motion must span to be fitted at all
PRESLIDING_COUNTS = 10.0  # and to count as identified (apfc.identify.report)
QUIET_BREAKAWAYS = 10.0  # a joint "rests or pre-slides" below this many break-away
                         # displacements per second (the detection's 0.25 s velocity)
EDGE = 0.1  # s trimmed at each end of a detected window
PAD = 0.5   # s kept before a segment's first turn and after its last
GAP = 1.0   # s between turns that separates two segments
TURN_BREAKAWAY = 0.1  # a turn of the motion: back by this share of the break-away displacement


@dataclass
class Segment:
    joint: int
    k0: int        # samples [k0, k1) of the uniform grid
    k1: int
    t0: float      # log times
    t1: float
    counts: float  # the measured motion's span in encoder counts
    from_desired: bool = False  # found in the desired position (the measured one too small)


@dataclass
class PreslidingFit:
    joint: str
    sigma0: float
    sigma1: float
    z0: float
    sigma0_error: float
    sigma1_error: float
    t0: float
    t1: float
    counts: float               # the motion's span, encoder counts
    displacement: float         # its span, rad or m
    residual_rms: float
    torque_rms: float           # rms of the friction torque fitted (about its mean)
    identified: dict = field(default_factory=dict)  # name -> bool
    why: str = ""


def bristle_state(x, g, sigma0, z0):
    """z at every sample of the path x (the LuGre state, docs/method.md (3)), from z0 at
    x[0], with g (per step, the sample's g(v)) frozen over each step: the exact solution of
    dz/dx = 1 - sign(dx) sigma0 z / g over it. Vectorised by the cumulative decay, in
    chunks where it stays below e^-30."""
    dx = np.diff(x)
    a = sigma0 * np.abs(dx) / g[:-1]            # decay exponent of each step
    target = np.sign(dx) * g[:-1] / sigma0      # z_ss of each step
    gain = -np.expm1(-a)                         # 1 - e^-a
    z = np.empty(len(x))
    z[0] = z0
    start = 0
    while start < len(dx):
        L = np.cumsum(a[start:])
        stop = start + max(1, int(np.searchsorted(L, 30.0)))
        L = L[:stop - start]
        # z_n = e^-L_n z_start + sum_{i<n} e^-(L_n - L_{i+1}) gain_i target_i
        weights = np.exp(L) * gain[start:stop] * target[start:stop]
        z[start + 1:stop + 1] = np.exp(-L) * (z[start] + np.cumsum(weights))
        start = stop
    return z


def model_torque(params, x, v, g, Fv):
    """sigma0 z + sigma1 z' + Fv v along the path (params: sigma0, sigma1, z0)."""
    sigma0, sigma1, z0 = params
    z = bristle_state(x, g, sigma0, z0)
    dz = v - sigma0 * np.abs(v) * z / g
    return sigma0 * z + sigma1 * dz + Fv * v


def fit(t, x, v, friction_torque, static, count, start=None, joint="", where="log"):
    """(sigma0, sigma1, z0) of one pre-sliding segment: the time t, the joint's position x and
    velocity v (filtered), the measured friction torque (tau - Y_R - m Y_m - I Y_I), the
    static friction static = ((Fc, Fs, vs, Fv) positive, (Fc, Fs, vs, Fv) negative) and the
    encoder's count. start: (sigma0, sigma1) to start from (else a linear fit). LogError,
    one line, for NaN or a segment too short (MIN_SEGMENT s, MIN_REVERSALS reversals)."""
    t, x, v, y = (np.asarray(a, dtype=float) for a in (t, x, v, friction_torque))
    label = f"{where}: the pre-sliding segment of joint {joint}" if joint else \
        f"{where}: the pre-sliding segment"
    for name, a in (("time", t), ("position", x), ("velocity", v), ("torque", y)):
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise LogError(f"{label} has a non-finite {name} at sample {int(bad[0])} (of "
                           f"{len(a)})")
    if not (len(t) == len(x) == len(v) == len(y)):
        raise LogError(f"{label}: time, position, velocity and torque differ in length")
    duration = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    reversals = _reversals(x, count)
    if duration < MIN_SEGMENT or reversals < MIN_REVERSALS:
        raise LogError(f"{label} is too short: {duration:.3g} s with {reversals} reversals; "
                       f"at least {MIN_SEGMENT:g} s and {MIN_REVERSALS} reversals are needed")
    static = np.asarray(static, dtype=float)
    side = np.where(v >= 0, 0, 1)
    Fc, Fs, vs, Fv = (static[side, i] for i in range(4))
    g = Fc + (Fs - Fc) * np.exp(-np.abs(v) / vs)
    g_max = float(np.max(static[:, 1]))
    if start is None:  # linear pre-sliding: y ~ sigma0 (x - x0) + sigma0 z0 + (sigma1 + Fv) v
        A = np.column_stack([x - x[0], np.ones_like(x), v])
        (k, c, d), *_ = np.linalg.lstsq(A, y - Fv * v, rcond=None)
        sigma0_0 = max(float(k), 1e-3 * g_max / max(np.ptp(x), 1e-12))
        sigma1_0 = max(float(d), 1e-6 * sigma0_0)
    else:
        sigma0_0, sigma1_0 = start
        c = 0.0
    u0 = float(np.clip(c / g_max, -0.95, 0.95))
    scale = np.array([sigma0_0, max(sigma1_0, 1e-9), 1.0])

    def params(p):
        sigma0, sigma1, u = p * scale
        return sigma0, sigma1, u * g_max / sigma0

    def residuals(p):
        return model_torque(params(p), x, v, g, Fv) - y

    lower = np.array([1e-6, 0.0, -1.0]) / scale
    upper = np.array([np.inf, np.inf, 1.0]) / scale
    p0 = np.clip(np.array([sigma0_0, sigma1_0, u0]) / scale, lower + 1e-12, upper - 1e-12)
    result = least_squares(residuals, p0, bounds=(lower, upper), x_scale="jac",
                           xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=400)
    sigma0, sigma1, z0 = params(result.x)
    errors = _sandwich_errors(result.jac / scale, result.fun)
    return PreslidingFit(joint=joint, sigma0=float(sigma0), sigma1=float(sigma1),
                         z0=float(z0), sigma0_error=float(errors[0]),
                         sigma1_error=float(errors[1]), t0=float(t[0]), t1=float(t[-1]),
                         counts=float(np.ptp(x) / count) if count > 0 else math.inf,
                         displacement=float(np.ptp(x)),
                         residual_rms=float(np.sqrt(np.mean(result.fun ** 2))),
                         torque_rms=float(np.std(y)))


def _reversals(x, count) -> int:
    """How often the motion turns back by more than 2 counts (a hysteresis of 2 counts:
    quantization flicker does not count)."""
    return len(_turning_points(x, 2 * count))


def _turning_points(x, threshold) -> list[int]:
    """The samples where the motion turns back by more than `threshold` (hysteresis)."""
    threshold = max(float(threshold), 1e-15)
    x = np.asarray(x, dtype=float)
    stride = max(1, len(x) // 20000)
    turns, direction = [], 0
    high = low = x[0]
    k_high = k_low = 0
    for k in range(0, len(x), stride):
        value = x[k]
        if value > high:
            high, k_high = value, k
        if value < low:
            low, k_low = value, k
        if direction >= 0 and high - value > threshold:  # turned down at k_high
            if direction > 0:
                turns.append(k_high)
            direction, low, k_low = -1, value, k
        elif direction <= 0 and value - low > threshold:  # turned up at k_low
            if direction < 0:
                turns.append(k_low)
            direction, high, k_high = 1, value, k
    return turns


def _sandwich_errors(J, r) -> np.ndarray:
    """HAC standard errors of a least-squares fit: sqrt(diag(A^-1 (N Omega) A^-1)), A = J^T J,
    Omega the Bartlett long-run covariance of the scores J_k r_k (Newey-West bandwidth); inf
    for a direction the data do not determine."""
    from arch.covariance.kernel import Bartlett

    from apfc.identify.stribeck import covariance_of

    inverse, determined = covariance_of(J)
    scores = J * r[:, None]
    if len(r) < 10 or not np.any(scores):
        return np.full(J.shape[1], np.inf)
    # the parameters' own scale: the scores of a unit-free problem (columns normalised)
    norms = np.maximum(np.linalg.norm(scores, axis=0), 1e-300)
    omega = Bartlett(scores / norms, force_int=False).cov.long_run * np.outer(norms, norms)
    covariance = inverse @ (len(r) * omega) @ inverse
    errors = np.sqrt(np.maximum(np.diag(covariance), 0.0))
    errors[~determined] = np.inf
    return errors


def find_segments(signals, prior_breakaway, desired=None) -> list[Segment]:
    """The pre-sliding segments of a log (apfc.identify.fit.conditioned_signals of it). In every window
    of at least MIN_SEGMENT s where every joint rests or pre-slides (the detection's velocity
    below QUIET_BREAKAWAYS of its prior break-away displacement per second), a joint whose
    position turns back at least MIN_REVERSALS times by more than 2 counts, over a span of
    at least MIN_COUNTS counts, gives one segment: from its first turn to its last, plus
    PAD s each side (the other joints' small motions are in the arm's model). desired: the
    desired positions on the same grid, if the log has them: a joint whose desired position
    turns so in a window while the measured one does not gives a segment too
    (from_desired), so that a motion below the encoder's resolution is reported as such."""
    breakaway = np.asarray(prior_breakaway, dtype=float)
    quiet = np.all(np.abs(signals.v_s) <= np.maximum(QUIET_BREAKAWAYS * breakaway,
                                                     signals.floor), axis=1)
    out = []
    edge, pad = int(round(EDGE / signals.dt)), int(round(PAD / signals.dt))
    for k0, k1 in _runs(quiet):
        k0, k1 = k0 + edge, k1 - edge
        if (k1 - k0) * signals.dt < MIN_SEGMENT:
            continue
        for j in range(signals.q.shape[1]):
            x, count = signals.q[k0:k1, j], signals.resolution[j]
            span = float(np.ptp(x) / count)
            # turns by TURN_BREAKAWAY of the prior break-away displacement (at least 2
            # counts): the small motion that another joint's segment couples into this one
            # is not this one's segment
            threshold = TURN_BREAKAWAY * breakaway[j]
            turns = _turning_points(x, max(2 * count, threshold)) if span >= MIN_COUNTS else []
            from_desired = False
            if len(turns) < MIN_REVERSALS and desired is not None:
                turns = _turning_points(desired[k0:k1, j], threshold)
                from_desired = True
            # one segment per cluster of turns (a gap of more than GAP s between turns
            # separates them: this joint's own segment from the motion another's couples in)
            gaps = np.flatnonzero(np.diff(turns) * signals.dt > GAP) + 1
            for cluster in np.split(np.asarray(turns), gaps):
                if len(cluster) < MIN_REVERSALS:
                    continue
                a, b = max(k0, k0 + cluster[0] - pad), min(k1, k0 + cluster[-1] + pad)
                if (b - a) * signals.dt < MIN_SEGMENT:
                    continue
                out.append(Segment(j, int(a), int(b), float(signals.t[a]),
                                   float(signals.t[b - 1]),
                                   float(np.ptp(signals.q[a:b, j]) / count), from_desired))
    return out


def _runs(mask):
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))


def identify(log, robot, static, payload, prior, cutoff=CUTOFF, effort_held=True,
             where="log", require=False):
    """sigma0 and sigma1 per joint from the log's pre-sliding segments (find_segments; the
    one of the largest motion per joint is fitted). static: per joint ((Fc, Fs, vs, Fv)
    +, -), the static fit's or the scenario's; payload (m, I); prior: per joint (sigma0, sigma1) (for the
    detection, the start and where nothing is identified). Returns {joint name:
    PreslidingFit or a reason (str)}. require: LogError when the log has no segment at all
    (apfc identify --presliding-only)."""
    from apfc.identify.fit import model_states, conditioned_signals, uniform_samples

    signals = conditioned_signals(log, cutoff, where)
    desired = None
    if log.desired_position is not None:
        _, _, (desired,) = uniform_samples(log.t - log.t[0], log.desired_position)
        desired = desired[:len(signals.t)]
    breakaway = np.array([max(s[0][1], s[1][1]) / p[0] for s, p in zip(static, prior)])
    segments = find_segments(signals, breakaway, desired)
    names = list(log.joint_names)
    if require and not segments:
        raise LogError(f"{where}: no pre-sliding segment (a window of at least {MIN_SEGMENT:g} s "
                       "where one joint moves back and forth by a fraction of its break-away "
                       "displacement while every joint rests); write one with apfc excite "
                       "--presliding")
    states = model_states(signals, effort_held)
    results = {}
    for j, name in enumerate(names):
        mine = [s for s in segments if s.joint == j]
        counts_ba = breakaway[j] / signals.resolution[j]
        if not mine:
            results[name] = ("no pre-sliding segment of this joint in the log" + (
                f"; its break-away displacement Fs/sigma0 (the prior sigma0) {breakaway[j]:.3g} spans "
                f"{counts_ba:.3g} counts of the log's encoder ({signals.resolution[j]:.3g})"
                if counts_ba < PRESLIDING_COUNTS else ""))
            continue
        measured = [s for s in mine if not s.from_desired]
        # the segment of the largest motion (this joint's own, not one coupled in)
        segment = max(measured or mine, key=lambda s: (s.counts, s.k1 - s.k0))
        if segment.from_desired and segment.counts >= PRESLIDING_COUNTS:
            results[name] = (
                f"the pre-sliding segment at {segment.t0 + log.t[0]:.4g}-"
                f"{segment.t1 + log.t[0]:.4g} s (found in the desired position) moves the "
                f"joint by {segment.counts:.3g} counts of the log's encoder but not back and "
                "forth: it crept or slid (a joint that rests with its friction loaded)")
            continue
        if segment.from_desired:
            results[name] = (
                f"the pre-sliding segment at {segment.t0 + log.t[0]:.4g}-"
                f"{segment.t1 + log.t[0]:.4g} s (found in the desired position) moves the "
                f"joint by {segment.counts:.3g} counts of the log's encoder "
                f"({signals.resolution[j]:.3g}): the prior break-away displacement "
                f"{breakaway[j]:.3g} spans {counts_ba:.3g} counts, so no pre-sliding motion "
                "on this encoder can show sigma0")
            continue
        k = np.arange(segment.k0, segment.k1)
        model = np.empty(len(k))
        for i, kk in enumerate(k):
            Y = robot.regressors(*(x[kk] for x in states))
            model[i] = Y.Y_R[j] + payload[0] * Y.Y_m[j] + payload[1] * Y.Y_I[j]
        label = f"{where} ({segment.t0 + log.t[0]:.4g}-{segment.t1 + log.t[0]:.4g} s)"
        result = fit(signals.t[k] + log.t[0], states[0][k, j], states[1][k, j],
                     signals.tau_f[k, j] - model, static[j], signals.resolution[j],
                     start=prior[j], joint=name, where=label)
        reasons = []
        if result.counts < PRESLIDING_COUNTS:
            reasons.append(f"the motion spans {result.counts:.3g} counts of the log's encoder "
                           f"(at least {PRESLIDING_COUNTS:g} needed)")
        for key in ("sigma0", "sigma1"):
            value, error = getattr(result, key), getattr(result, f"{key}_error")
            significant = math.isfinite(error) and value > 3 * error
            result.identified[key] = bool(significant and result.counts >= PRESLIDING_COUNTS)
            if not significant:
                reasons.append(f"{key} = {value:.3g} +- {error:.2g} is within 3 standard "
                               "errors of 0")
        result.why = "; ".join(reasons)
        results[name] = result
    return results
