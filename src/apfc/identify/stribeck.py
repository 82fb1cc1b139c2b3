"""The static friction curve and its least-squares fit (docs/method.md §2, (7);
docs/identification.md).

    tau_FS(v) = sign(v) (Fc + (Fs - Fc) exp(-|v|/vs)) + Fv v

with one parameter set per direction of motion, each a positive magnitude (the scenario's
convention). A set is the vector (Fc, Fs, vs, Fv).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from apfc.errors import LogError

NAMES = ("Fc", "Fs", "vs", "Fv")
LOWER = np.array([0.0, 0.0, 1e-6, 0.0])
# vs cannot be told from data below a third of the slowest speed measured (the Stribeck
# term is then a step at 0), nor above three times the fastest; Fs is kept below
# FS_CEILING times the largest torque measured.
VS_RANGE = (1 / 3, 3.0)
FS_CEILING = 3.0


def bounds(speed, level) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of (Fc, Fs, vs, Fv) for points at |v| = speed, |tau| = level."""
    speed, level = np.abs(speed), np.abs(level)
    lower = np.array([0.0, 0.0, VS_RANGE[0] * speed.min(), 0.0])
    upper = np.array([np.inf, FS_CEILING * level.max() + 1e-12, VS_RANGE[1] * speed.max(), np.inf])
    return lower, upper


def torque(v, params) -> np.ndarray:
    """tau_FS(v) of one direction's parameters (v all of one sign)."""
    Fc, Fs, vs, Fv = params
    v = np.asarray(v, dtype=float)
    speed = np.abs(v)
    return np.sign(v) * (Fc + (Fs - Fc) * np.exp(-speed / vs)) + Fv * v


def jacobian(v, params) -> np.ndarray:
    """d tau_FS / d(Fc, Fs, vs, Fv), shape v.shape + (4,)."""
    Fc, Fs, vs, Fv = params
    v = np.asarray(v, dtype=float)
    speed, sign = np.abs(v), np.sign(v)
    decay = np.exp(-speed / vs)
    return np.stack([sign * (1 - decay), sign * decay,
                     sign * (Fs - Fc) * decay * speed / vs**2, v], axis=-1)


def initial_guess(speed, level) -> np.ndarray:
    """(Fc, Fs, vs, Fv) from points (|v|, |tau|): a line through the faster half, Fs from
    the slowest point, vs where the excess over the line has fallen to 1/e."""
    order = np.argsort(speed)
    speed, level = np.asarray(speed)[order], np.asarray(level)[order]
    fast = slice(len(speed) // 2, None)
    Fv, Fc = np.polyfit(speed[fast], level[fast], 1) if len(speed) >= 4 else (0.0, level.mean())
    Fv, Fc = max(Fv, 0.0), max(Fc, 1e-9)
    excess = level - (Fc + Fv * speed)
    Fs = max(Fc + excess[0] * np.exp(1.0), Fc * 1.05)
    below = np.flatnonzero(excess < (Fs - Fc) / np.e)
    vs = speed[below[0]] if below.size else speed[-1]
    return np.array([Fc, Fs, max(vs, 1e-4), Fv])


def fit(v, tau, weights=None, where: str = "friction") -> tuple[np.ndarray, np.ndarray, float]:
    """The least-squares Stribeck parameters of one direction from points (v, tau) (v all
    of one sign): (params, standard errors, rms residual). weights: 1/standard error of
    each point (default 1). The standard errors are s sqrt(diag((J^T J)^-1)) at the
    solution, s^2 = the weighted residual sum over (points - 4)."""
    v, tau = np.asarray(v, dtype=float), np.asarray(tau, dtype=float)
    if len(v) < 4:
        raise LogError(f"{where}: {len(v)} steady-velocity point(s); at least 4 speeds are "
                       "needed to fit Fc, Fs, vs and Fv")
    w = np.ones_like(v) if weights is None else np.asarray(weights, dtype=float)
    sign = np.sign(v)
    lower, upper = bounds(v, tau)
    start = np.clip(initial_guess(np.abs(v), sign * tau), lower, upper)
    scale = np.maximum(np.abs(start), 1e-9)
    start = np.clip(start / scale, lower / scale + 1e-9, upper / scale - 1e-9)
    result = least_squares(
        lambda x: w * (torque(v, x * scale) - tau), start,
        jac=lambda x: w[:, None] * jacobian(v, x * scale) * scale,
        bounds=(lower / scale, upper / scale), x_scale="jac", xtol=1e-14, ftol=1e-14,
        gtol=1e-14, max_nfev=100)
    params = result.x * scale
    errors = standard_errors(result.jac / scale, result.fun, len(params))
    return params, errors, float(np.sqrt(np.mean((torque(v, params) - tau) ** 2)))


def standard_errors(J: np.ndarray, residual: np.ndarray, p: int) -> np.ndarray:
    """s sqrt(diag((J^T J)^+)), s^2 = |r|^2 / (rows - p); inf where J has no rank."""
    rows = len(residual)
    s2 = float(residual @ residual) / max(rows - p, 1)
    covariance, rank_ok = covariance_of(J)
    errors = np.sqrt(np.maximum(np.diag(covariance), 0.0) * s2)
    errors[~rank_ok] = np.inf
    return errors


def covariance_of(J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(J^T J)^+ by the SVD, and which parameters the data determine (rows of V of
    singular values above 1e-10 of the largest)."""
    _, s, Vt = np.linalg.svd(J, full_matrices=False)
    keep = s > 1e-10 * s[0] if s.size and s[0] > 0 else np.zeros_like(s, dtype=bool)
    covariance = (Vt[keep].T / s[keep] ** 2) @ Vt[keep]
    determined = np.abs(Vt[~keep]).max(axis=0) < 1e-6 if (~keep).any() else \
        np.ones(J.shape[1], dtype=bool)
    return covariance, determined
