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


def friction_share(t: np.ndarray, tau_F: np.ndarray, tau: np.ndarray) -> float:
    """sum_i int |tau_F,i| dt / sum_i int |tau_i| dt (docs/method.md §8)."""
    return float(_time_integral(np.abs(tau_F), t).sum() / _time_integral(np.abs(tau), t).sum())
