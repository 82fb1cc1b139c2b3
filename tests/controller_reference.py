"""Plain numpy reference for the controller tests (docs/method.md §3-§7).

Written from docs/method.md alone. The only building block taken from apfc is
`robot.terms(q, v)` (H_R, C_R, D_R, H_m, C_m, D_m, H_I, C_I), which is verified against
pinocchio elsewhere (tests/test_payload_dynamics.py, tests/test_augmented_model.py).
Everything else (tracking errors, regressors, friction regressors, control and
adaptation laws, PID recursion) is computed here.

Conventions that the method leaves open and the library documents (adaptive_controller.hpp,
pid_controller.hpp):
- the estimates are integrated at the control period dt, semi-implicitly: step k first sets
  x_{k+1} = x_k + dt * x'(S_k, Y_k, xi_k) (then projects, for "robust"), and computes
  tau_k with x_{k+1};
- the PID computes tau_k with integral_k, then integral_{k+1} = clamp(integral_k + dt e_k);
- Gamma_FS, Gamma_FD are diagonal, given row-wise (nv x 8, nv x 2).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np


# ---------------------------------------------------------------- docs/method.md §4, (15)-(16)

@dataclass(frozen=True)
class Tracking:
    e: np.ndarray
    e_dot: np.ndarray
    S: np.ndarray
    vr: np.ndarray  # qr'
    ar: np.ndarray  # qr''


def tracking(Lambda, q, v, q_d, v_d, a_d) -> Tracking:
    """e = q - q_d, S = e' + Lambda e, qr' = q_d' - Lambda e, qr'' = q_d'' - Lambda e'."""
    Lambda = np.asarray(Lambda, dtype=float)
    e = np.asarray(q, float) - np.asarray(q_d, float)
    e_dot = np.asarray(v, float) - np.asarray(v_d, float)
    return Tracking(e=e, e_dot=e_dot, S=e_dot + Lambda * e,
                    vr=np.asarray(v_d, float) - Lambda * e,
                    ar=np.asarray(a_d, float) - Lambda * e_dot)


def regressors(terms, vr, ar):
    """(Y_R, Y_m, Y_I) of docs/method.md §4 from the split (4) at the measured state."""
    Y_R = terms.H_R @ ar + terms.C_R @ vr + terms.D_R
    Y_m = terms.H_m @ ar + terms.C_m @ vr + terms.D_m
    Y_I = terms.H_I @ ar + terms.C_I @ vr
    return Y_R, Y_m, Y_I


# ---------------------------------------------------------------- docs/method.md §3, (6), (12)-(13)

def xi_FS(v: float, v_sw_pos: float, v_sw_neg: float) -> np.ndarray:
    """(mu1+, mu1+ v, mu2+, mu2+ v, mu1-, mu1- v, mu2-, mu2- v) for one joint."""
    v = float(v)
    mu1p = 1.0 if 0.0 <= v <= v_sw_pos else 0.0
    mu2p = 1.0 if v > v_sw_pos else 0.0
    mu1n = 1.0 if -v_sw_neg <= v < 0.0 else 0.0
    mu2n = 1.0 if v < -v_sw_neg else 0.0
    return np.array([mu1p, mu1p * v, mu2p, mu2p * v, mu1n, mu1n * v, mu2n, mu2n * v])


def xi_FD(v: float) -> np.ndarray:
    """(1, |v|) for one joint."""
    return np.array([1.0, abs(float(v))])


def sat(x):
    return np.clip(x, -1.0, 1.0)


# ---------------------------------------------------------------- controllers, docs/method.md §5-§7

def model_based_tau(robot, Lambda, K_S, q, v, q_d, v_d, a_d):
    """tau = Y_R - K_S S (docs/method.md §7)."""
    tr = tracking(Lambda, q, v, q_d, v_d, a_d)
    Y_R, _, _ = regressors(robot.terms(q, v), tr.vr, tr.ar)
    return Y_R - np.asarray(K_S) * tr.S, tr


class PidReference:
    """tau_k = -(Kp e_k + Kd e'_k + Ki integral_k); integral_{k+1} = clamp(integral_k + dt e_k)
    with |Ki integral| <= integral_limit (anti-windup)."""

    def __init__(self, Kp, Ki, Kd, integral_limit, dt):
        self.Kp, self.Ki, self.Kd = (np.asarray(x, float) for x in (Kp, Ki, Kd))
        self.limit = np.asarray(integral_limit, float)
        self.dt = float(dt)
        self.integral = np.zeros_like(self.Kp)

    def step(self, q, v, q_d, v_d):
        e = np.asarray(q, float) - np.asarray(q_d, float)
        e_dot = np.asarray(v, float) - np.asarray(v_d, float)
        tau = -(self.Kp * e + self.Kd * e_dot + self.Ki * self.integral)
        raw = self.integral + self.dt * e
        with np.errstate(divide="ignore"):
            bound = np.where(self.Ki > 0, self.limit / np.where(self.Ki > 0, self.Ki, 1.0), np.inf)
        self.integral = np.clip(raw, -bound, bound)
        return tau


@dataclass(frozen=True)
class AdaptiveGains:
    Lambda: np.ndarray
    K_S: np.ndarray
    Phi: np.ndarray
    D_FM: np.ndarray
    gamma_m: float
    gamma_I: float
    Gamma_FS: np.ndarray  # nv x 8
    Gamma_FD: np.ndarray  # nv x 2
    v_sw: np.ndarray      # nv x 2: (positive, negative) magnitudes
    adaptation: str = "paper"
    friction_velocity: str = "measured"
    dt: float = 1e-3

    def factory_kwargs(self):
        return dict(Lambda=self.Lambda, K_S=self.K_S, Phi=self.Phi, D_FM=self.D_FM,
                    gamma_m=self.gamma_m, gamma_I=self.gamma_I, Gamma_FS=self.Gamma_FS,
                    Gamma_FD=self.Gamma_FD, v_sw=self.v_sw, adaptation=self.adaptation,
                    friction_velocity=self.friction_velocity, dt=self.dt)

    def with_(self, **kw):
        return replace(self, **kw)


@dataclass(frozen=True)
class Estimates:
    m: float
    I: float
    theta_FS: np.ndarray  # nv x 8
    theta_FD: np.ndarray  # nv x 2

    @classmethod
    def zeros(cls, nv):
        return cls(0.0, 0.0, np.zeros((nv, 8)), np.zeros((nv, 2)))

    @classmethod
    def of(cls, controller):
        m, I, fs, fd = controller.estimates
        return cls(float(m), float(I), np.array(fs), np.array(fd))

    def flat(self):
        return np.concatenate([[self.m, self.I], self.theta_FS.ravel(), self.theta_FD.ravel()])


@dataclass(frozen=True)
class AdaptiveStep:
    tau: np.ndarray
    S: np.ndarray
    estimates_next: Estimates
    scale: float          # magnitude of the summands of tau (for relative tolerances)
    raw_next: Estimates   # before the robust projection (equal to estimates_next for "paper")
    parts: dict


def friction_regressors(gains: AdaptiveGains, v, v_d):
    w = np.asarray(v if gains.friction_velocity == "measured" else v_d, float)
    n = w.size
    XFS = np.array([xi_FS(w[i], gains.v_sw[i, 0], gains.v_sw[i, 1]) for i in range(n)])
    XFD = np.array([xi_FD(w[i]) for i in range(n)])
    return XFS, XFD


def adaptive_step(robot, gains: AdaptiveGains, est: Estimates, q, v, q_d, v_d, a_d):
    """One step: the update of (18) from `est`, then (17) with the updated estimates."""
    tr = tracking(gains.Lambda, q, v, q_d, v_d, a_d)
    Y_R, Y_m, Y_I = regressors(robot.terms(q, v), tr.vr, tr.ar)
    XFS, XFD = friction_regressors(gains, v, v_d)
    S = tr.S

    # (18), docs/method.md §6; "robust": dead zone S_delta = S - Phi sat(S/Phi), then projection
    if gains.adaptation == "paper":
        Sa = S
    elif gains.adaptation == "robust":
        Sa = np.where(np.abs(S) <= gains.Phi, 0.0, S - gains.Phi * np.sign(S))
    else:
        raise ValueError(gains.adaptation)
    dm = -gains.gamma_m * (Sa @ Y_m)
    dI = -gains.gamma_I * (Sa @ Y_I)
    dFS = -gains.Gamma_FS * XFS * Sa[:, None]
    dFD = gains.Gamma_FD * XFD * np.abs(Sa)[:, None]
    dt = gains.dt
    raw = Estimates(est.m + dt * dm, est.I + dt * dI, est.theta_FS + dt * dFS,
                    est.theta_FD + dt * dFD)
    if gains.adaptation == "robust":
        nxt = Estimates(max(raw.m, 0.0), max(raw.I, 0.0), raw.theta_FS,
                        np.maximum(raw.theta_FD, 0.0))
    else:
        nxt = raw
    # (17), docs/method.md §5, with the updated estimates
    tau_FS = np.einsum("ij,ij->i", nxt.theta_FS, XFS)
    tau_FD = np.einsum("ij,ij->i", nxt.theta_FD, XFD)
    sliding = (tau_FD + gains.D_FM) * sat(S / gains.Phi)
    tau = Y_R + nxt.m * Y_m + nxt.I * Y_I + tau_FS - gains.K_S * S - sliding
    scale = max(np.max(np.abs(x)) for x in (Y_R, nxt.m * Y_m, nxt.I * Y_I, tau_FS,
                                             gains.K_S * S, sliding))
    parts = dict(Y_R=Y_R, Y_m=Y_m, Y_I=Y_I, XFS=XFS, XFD=XFD, tracking=tr,
                 rates=(dm, dI, dFS, dFD))
    return AdaptiveStep(tau=tau, S=S, estimates_next=nxt, scale=scale, raw_next=raw,
                        parts=parts)
