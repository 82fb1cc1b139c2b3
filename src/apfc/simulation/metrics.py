"""Tracking metrics (docs/method.md §8) over logged runs. Integrals use the trapezoidal rule on
the control samples."""

from __future__ import annotations

import numpy as np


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
    return {
        "E_A": float(per_joint_EA.mean()),
        "rms_error": float(np.sqrt(np.mean(per_joint_rms**2))),
        "max_error": float(error.max()),
        "per_joint": {
            "E_A": per_joint_EA.tolist(),
            "rms_error": per_joint_rms.tolist(),
            "max_error": error.max(axis=0).tolist(),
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
