"""Tracking metrics (docs/method.md §8) over logged runs. Integrals use the trapezoidal rule on
the control samples. The friction-tracking error of the adaptive law's theta^_FS against the
true static friction (docs/method.md §7.2) is friction_tracking."""

from __future__ import annotations

import numpy as np

from apfc.errors import LogError
from apfc.friction import xi_FS


def _time_integral(values: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Integral over t along axis 0."""
    return np.trapezoid(values, t, axis=0)


def tracking_metrics(t: np.ndarray, q: np.ndarray, q_d: np.ndarray) -> dict:
    """E_A = 1/(n T) int_0^T sum_i |q_i - q_d,i| dt (the paper's metric), and per joint
    E_A,i = 1/T int |e_i| dt, RMS and max |e|, over all joints and per joint."""
    error = np.abs(q - q_d)
    duration = t[-1] - t[0]
    per_joint_EA = _time_integral(error, t) / duration
    per_joint_rms = np.sqrt(_time_integral(error**2, t) / duration)
    per_joint_max = error.max(axis=0)
    return {
        "E_A": float(per_joint_EA.mean()),
        "rms_error": float(np.sqrt(np.mean(per_joint_rms**2))),
        "max_error": float(per_joint_max.max()),
        "per_joint": {
            "E_A": per_joint_EA.tolist(),
            "rms_error": per_joint_rms.tolist(),
            "max_error": per_joint_max.tolist(),
        },
    }


def friction_share(t: np.ndarray, tau_F: np.ndarray, tau: np.ndarray) -> float | None:
    """sum_i int |tau_F,i| dt / sum_i int |tau_i| dt (docs/method.md §8); 0 for a run with
    neither friction nor effort (an arm at rest), and None (undefined, not inf) for friction
    without any effort (gains so small that every torque is 0)."""
    friction = _time_integral(np.abs(tau_F), t).sum()
    effort = _time_integral(np.abs(tau), t).sum()
    if effort == 0.0:
        return 0.0 if friction == 0.0 else None
    return float(friction / effort)


def saturation_share(saturated: np.ndarray) -> np.ndarray:
    """The share of the control periods in which each joint's torque limit bound (the
    last sample starts no period and is left out)."""
    periods = saturated[:-1] if len(saturated) > 1 else saturated
    return periods.mean(axis=0)


def event_metrics(t: np.ndarray, q: np.ndarray, q_d: np.ndarray, event_times, band) -> dict:
    """Per payload event (docs/method.md §8): E_A of each segment between events (the
    first from t = 0 to the first event, the last to the end), and after each event the
    re-convergence time: from the event's control instant until every |e_i| stays within
    band_i (Phi_i / lambda_i) up to the next event or the end. It is 0 if no joint leaves
    the band, None if the error is still outside it when the segment ends."""
    error = np.abs(q - q_d)
    dt = t[1] - t[0] if len(t) > 1 else 1.0
    # An event acts at the first control instant t_k >= its time (as the C++ loop does).
    starts = [int(np.searchsorted(t, time - 1e-9 * dt, side="left")) for time in event_times]
    bounds = [0, *starts, len(t) - 1]
    segments = []
    for a, b in zip(bounds[:-1], bounds[1:]):
        if b > a:
            E_A = float((np.trapezoid(error[a:b + 1], t[a:b + 1], axis=0) / (t[b] - t[a])).mean())
        else:
            E_A = None  # an empty segment (an event at t = 0)
        segments.append({"t_start": float(t[a]), "t_end": float(t[b]), "E_A": E_A})
    band = np.asarray(band, dtype=float)
    reconvergence = []
    for index, a in enumerate(starts):
        b = bounds[index + 2]  # the next event's instant, or the last sample
        outside = np.flatnonzero(np.any(error[a:b + 1] > band, axis=1))
        if outside.size == 0:
            reconvergence.append(0.0)
        elif a + outside[-1] >= b:
            reconvergence.append(None)  # never back inside before the segment ends
        else:
            reconvergence.append(float(t[a + outside[-1] + 1] - t[a]))
    return {"segments": segments, "reconvergence_time": reconvergence,
            "event_times": [float(x) for x in event_times], "band": band.tolist()}


# -- the friction-tracking error (docs/method.md §7.2) --------------------------------------
MIN_SPEED_FRACTION = 0.1  # v_min = 0.1 v_sw per direction: below it the switch at 0 dominates
MAX_SAMPLES_PER_WINDOW = 64  # the estimates compared per window, evenly spaced
QUADRATURE_NODES = 32  # Gauss-Legendre nodes per velocity segment (each side of v_sw)


def constant_static_curve(friction):
    """The true static curve (7) of constant friction, as friction_tracking takes it: a
    function of (t, joint, v) over one apfc.friction.LuGre per joint."""
    models = list(friction)

    def curve(t, joint, v):
        return np.asarray(models[joint].static_torque(v), dtype=float)
    return curve


def static_curve_from_parameters(t, Fc, Fs, vs, Fv):
    """The true static curve (7) of friction whose parameters change over a run, as
    friction_tracking takes it. Fc, Fs, vs, Fv: each (samples, nv, 2), the (positive,
    negative) sets of every joint at the instants t (samples,). At a time t' the parameters
    of the last instant <= t' hold (before the first instant, the first's). A log that
    carries the plant's true friction parameters over time gives its columns here."""
    t = np.asarray(t, dtype=float)
    try:
        table = np.stack([np.asarray(x, dtype=float) for x in (Fc, Fs, vs, Fv)], axis=-1)
    except ValueError:
        raise LogError("static_curve_from_parameters: Fc, Fs, vs and Fv must have one "
                       "shape, (samples, nv, 2)") from None
    if t.ndim != 1 or table.ndim != 4 or table.shape[0] != t.size or table.shape[2] != 2:
        raise LogError(f"static_curve_from_parameters: Fc, Fs, vs and Fv must be (samples, nv, "
                       f"2) with samples = len(t) = {t.size}, got {table.shape[:-1]}")
    if not (np.all(np.isfinite(table)) and np.all(table > 0) and np.all(np.isfinite(t))):
        raise LogError("static_curve_from_parameters: t and the friction parameters must be "
                       "finite, the parameters positive")

    def curve(time, joint, v):
        k = max(int(np.searchsorted(t, time, side="right")) - 1, 0)
        v = np.asarray(v, dtype=float)
        Fc_, Fs_, vs_, Fv_ = (table[k, joint, np.where(v >= 0, 0, 1), p] for p in range(4))
        g = Fc_ + (Fs_ - Fc_) * np.exp(-np.abs(v) / vs_)
        return np.sign(v) * g + Fv_ * v  # (7), 0 at v = 0
    return curve


def _tracking_input(t, theta_FS, v_sw, v_d, t_reference, window, min_speed_fraction):
    """The arrays of friction_tracking, checked: LogError (one line) names what is wrong."""
    t, theta = np.asarray(t, dtype=float), np.asarray(theta_FS, dtype=float)
    v_d = np.asarray(v_d, dtype=float)
    t_ref = t if t_reference is None else np.asarray(t_reference, dtype=float)
    n = theta.shape[1] if theta.ndim == 3 else -1
    if t.ndim != 1 or t.size < 1 or theta.shape != (t.size, n, 8):
        raise LogError(f"friction_tracking: theta_FS must be (samples, nv, 8) with samples = "
                       f"len(t) = {t.size}, got {theta.shape}")
    if t_ref.ndim != 1 or v_d.shape != (t_ref.size, n):
        raise LogError(f"friction_tracking: v_d must be ({t_ref.size}, {n}) (reference "
                       f"samples, joints), got {v_d.shape}")
    v_sw = np.asarray(v_sw, dtype=float)
    if v_sw.shape != (n, 2) or not np.all(np.isfinite(v_sw)) or np.any(v_sw <= 0):
        raise LogError(f"friction_tracking: v_sw must be ({n}, 2), positive and finite")
    for name, array in (("t", t), ("theta_FS", theta), ("v_d", v_d), ("t_reference", t_ref)):
        if not np.all(np.isfinite(array)):
            raise LogError(f"friction_tracking: {name} holds a NaN or an infinity")
    if np.any(np.diff(t) <= 0) or np.any(np.diff(t_ref) <= 0):
        raise LogError("friction_tracking: t and t_reference must be strictly increasing")
    if not (np.isfinite(window) and window > 0):
        raise LogError(f"friction_tracking: window must be > 0 s, got {window}")
    if not (np.isfinite(min_speed_fraction) and min_speed_fraction > 0):
        raise LogError(f"friction_tracking: min_speed_fraction must be > 0, got "
                       f"{min_speed_fraction}")
    return t, theta, v_sw, v_d, t_ref


def _windows(t: np.ndarray, window: float) -> list[tuple[float, float, bool]]:
    """(start, end, last) of the full windows from t[0]; a run shorter than one window is
    one window. The last window includes its end instant."""
    span = t[-1] - t[0]
    if span < window:
        return [(float(t[0]), float(t[-1]), True)]
    count = int(np.floor(span / window * (1.0 + 1e-12)))
    return [(float(t[0] + w * window), float(t[0] + (w + 1) * window), w == count - 1)
            for w in range(count)]


def _visited(speeds: np.ndarray, v_min: float) -> list[float] | None:
    """[lo, hi] of the speeds >= v_min (one direction's magnitudes), or None."""
    above = speeds[speeds >= v_min]
    return [float(above.min()), float(above.max())] if above.size else None


def _velocity_nodes(sides, v_sw):
    """The signed quadrature speeds and weights over the visited sides ([lo, hi] or None,
    positive then negative), each split at v_sw where (13) switches lines, and the signed
    segment ends (where max |gap| may sit). A side that is one speed (a cruise) is
    compared at that speed, with weight 1 when no side has a length."""
    nodes, weights = np.polynomial.legendre.leggauss(QUADRATURE_NODES)
    speeds, dv, ends = [], [], []
    for sign, side, switch in ((1.0, sides[0], v_sw[0]), (-1.0, sides[1], v_sw[1])):
        if side is None:
            continue
        lo, hi = side
        for a, b in ([(lo, switch), (switch, hi)] if lo < switch < hi else [(lo, hi)]):
            ends += [sign * a, sign * b]
            if b > a:
                speeds.append(sign * (a + (b - a) * (nodes + 1.0) / 2.0))
                dv.append(weights * (b - a) / 2.0)
    if not speeds:
        return np.array(ends[::2]), np.ones(len(ends) // 2), np.array(ends)
    return np.concatenate(speeds), np.concatenate(dv), np.array(ends)


def _joint_gap(times, theta, joint, v_sw, true_curve, speeds, dv, ends):
    """(rms, max, relative) of (7.2) for one joint over the window's samples."""
    xi, xi_ends = xi_FS(speeds, tuple(v_sw)), xi_FS(ends, tuple(v_sw))  # (12)-(13)
    square_gap = square_true = largest = 0.0
    for time, estimate in zip(times, theta):
        true = true_curve(float(time), joint, speeds)
        gap = xi @ estimate - true  # (7.2)
        end_gap = xi_ends @ estimate - true_curve(float(time), joint, ends)
        square_gap += float(dv @ gap**2)
        square_true += float(dv @ true**2)
        largest = max(largest, float(np.abs(gap).max()), float(np.abs(end_gap).max()))
    norm = float(dv.sum()) * len(times)
    rms, true_rms = float(np.sqrt(square_gap / norm)), float(np.sqrt(square_true / norm))
    return rms, largest, (rms / true_rms if true_rms > 0 else None)


def _reference_in(t_ref, start, end, last, period):
    """The reference samples of the window [start, end): by time, or for a reference that
    repeats with `period` (one period given, from t_ref[0]) by phase, all of it once the
    window is a period long."""
    if period is None:
        return (t_ref >= start) & ((t_ref <= end) if last else (t_ref < end))
    if end - start >= period:
        return np.ones(t_ref.size, dtype=bool)
    phase = (t_ref - t_ref[0]) % period
    a, b = (start - t_ref[0]) % period, (end - t_ref[0]) % period
    before_end = (phase <= b) if last else (phase < b)
    return (phase >= a) & before_end if a <= b else (phase >= a) | before_end


def friction_tracking(t, theta_FS, v_sw, true_curve, window: float, v_d, t_reference=None,
                      min_speed_fraction: float = MIN_SPEED_FRACTION,
                      max_samples: int = MAX_SAMPLES_PER_WINDOW,
                      reference_period: float | None = None) -> dict:
    """The friction-tracking error of docs/method.md §7.2, per window and joint.

    t (samples,), theta_FS (samples, nv, 8): the adaptive law's logged estimates (a
    Result's estimate_history()["theta_FS"]); v_sw (nv, 2): the law's switching velocities
    (+, -); true_curve(t, joint, v) -> the true static torque (7) at time t, v an array
    (constant_static_curve for constant friction; static_curve_from_parameters for
    parameters that a log carries over time); window: its length in s; v_d: the reference
    velocity (reference samples, nv) at the instants t_reference (default t), whose
    visited speeds in a window are the velocities compared there. reference_period: for a
    reference that repeats (a soak), its period, with v_d and t_reference over one period:
    the log may then be thinned (one sample a second) without losing the reference's peaks.

    Returns {"window", "min_speed" (nv x 2), "windows": [{"t_start", "t_end", "rms", "max",
    "relative", "v_range"}]}: per joint, rms and max in the joint's effort unit (N m, N for
    a prismatic joint), relative = rms / the true curve's rms over the same speeds; None
    for a joint whose reference stays below min_speed in the window. v_range per joint:
    [[lo+, hi+], [lo-, hi-]] as magnitudes, None for a direction not visited."""
    t, theta, v_sw, v_d, t_ref = _tracking_input(t, theta_FS, v_sw, v_d, t_reference, window,
                                                 min_speed_fraction)
    if reference_period is not None and not (np.isfinite(reference_period)
                                             and reference_period > 0):
        raise LogError(f"friction_tracking: reference_period must be > 0 s, got "
                       f"{reference_period}")
    v_min = min_speed_fraction * v_sw
    windows = []
    for start, end, last in _windows(t, window):
        in_log = np.flatnonzero((t >= start) & ((t <= end) if last else (t < end)))
        in_ref = _reference_in(t_ref, start, end, last, reference_period)
        picked = in_log[np.unique(np.linspace(0, in_log.size - 1, min(max_samples, in_log.size))
                                  .round().astype(int))] if in_log.size else in_log
        entry = {"t_start": start, "t_end": end, "rms": [], "max": [], "relative": [],
                 "v_range": []}
        for i in range(v_sw.shape[0]):
            v = v_d[in_ref, i]
            sides = [_visited(v[v > 0], v_min[i, 0]), _visited(-v[v < 0], v_min[i, 1])]
            entry["v_range"].append(sides)
            if picked.size == 0 or sides == [None, None]:
                gap = (None, None, None)
            else:
                gap = _joint_gap(t[picked], theta[picked, i], i, v_sw[i], true_curve,
                                 *_velocity_nodes(sides, v_sw[i]))
            for key, value in zip(("rms", "max", "relative"), gap):
                entry[key].append(value)
        windows.append(entry)
    return {"window": float(window), "min_speed": v_min.tolist(), "windows": windows}


def friction_tracking_of_run(result, experiment, window: float, **options) -> dict:
    """friction_tracking of an adaptive run (an apfc.simulation.Result logged at every
    control instant) against its experiment's constant true friction, with each joint's
    effort unit under "units"; None for a run without theta_FS estimates or friction."""
    from apfc.robot.units import joint_units

    history = result.estimate_history()
    if "theta_FS" not in history or not experiment.friction:
        return None
    reference = experiment.reference
    out = friction_tracking(result.t, history["theta_FS"], result.v_sw,
                            constant_static_curve(experiment.friction), window,
                            reference.v[:len(result.t)], result.t, **options)
    out["units"] = [unit.effort for unit in joint_units(experiment.robot)]
    return out


END_WINDOW = 60.0  # s: friction_tracking_at_end's window, the end of a drifting run


def friction_tracking_at_end(result, experiment, window: float = END_WINDOW) -> list | None:
    """Per joint, the relative friction-tracking error (docs/method.md §7.2) over the last
    `window` seconds of a run whose friction drifts (docs/method.md §12), against the truth
    its log carries; None for a joint the reference leaves below the compared speeds, and
    None for a run without drift truth or without theta_FS estimates."""
    truth, history = result.friction_truth(), result.estimate_history()
    if truth is None or "theta_FS" not in history or not len(result.t):
        return None
    t = np.asarray(result.t)
    tail = t >= t[-1] - min(window, t[-1] - t[0])
    table = {p: np.stack([truth[p]["positive"], truth[p]["negative"]], axis=-1)[tail]
             for p in ("Fc", "Fs", "vs", "Fv")}
    curve = static_curve_from_parameters(t[tail], table["Fc"], table["Fs"], table["vs"],
                                         table["Fv"])
    v_d = np.asarray(experiment.reference.v)[:t.size][tail]
    out = friction_tracking(t[tail], history["theta_FS"][tail], result.v_sw, curve,
                            float(t[tail][-1] - t[tail][0]) or 1.0, v_d, t[tail])
    return out["windows"][-1]["relative"]
