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


# ---------------------------------------------------------------- modifications, docs/method.md §9

def first_order_hold_step(filtered, now, before, dt, T):
    """One step of the filter 1/(T s + 1) for an input linear from `before` to `now` over dt:
    y_k = a y_{k-1} + b_1 u_{k-1} + b_0 u_k, a = exp(-dt/T), b_0 = 1 - T (1 - a)/dt,
    b_1 = T (1 - a)/dt - a (the ramp's exact response; docs/method.md (9.3a))."""
    a = np.exp(-dt / T)
    b0, b1 = 1.0 - T * (1.0 - a) / dt, T * (1.0 - a) / dt - a
    return a * filtered + b1 * before + b0 * now


@dataclass(frozen=True)
class Modifications:
    """The options of the modified law, with the library's defaults (the paper's law)."""
    regressor: str = "measured"
    desired_feedback: float = 0.0
    dead_zone: np.ndarray | None = None          # nv
    m_bounds: tuple = (-np.inf, np.inf)
    I_bounds: tuple = (-np.inf, np.inf)
    theta_FS_bounds: tuple = (-np.inf, np.inf)   # each side a number or nv x 8
    theta_FD_bounds: tuple = (-np.inf, np.inf)   # each side a number or nv x 2
    leakage: str = "none"
    sigma: tuple = (0.0, 0.0, 0.0, 0.0)          # m, I, FS, FD
    m_nominal: float = 0.0
    I_nominal: float = 0.0
    composite: bool = False
    composite_time_constant: float = 0.05
    composite_weight: np.ndarray | None = None   # nv
    composite_step: str = "explicit"
    composite_friction: bool = False
    composite_min_speed: np.ndarray | None = None  # nv
    composite_gain: str = "gradient"
    composite_forgetting: float = 0.0
    composite_forgetting_scaled: bool = False
    composite_friction_forgetting: float | None = None
    composite_input: str = "commanded"
    composite_signal_hold: str = "zero_order"
    composite_payload_restart: bool = False
    composite_filter: str = "first_order"
    composite_event_gate: bool = False
    composite_gate_memory: float = 3.0
    composite_regression: str = "measured"

    def factory_kwargs(self):
        kw = dict(regressor=self.regressor, desired_feedback=self.desired_feedback,
                  dead_zone=self.dead_zone, leakage=self.leakage, sigma_m=self.sigma[0],
                  sigma_I=self.sigma[1], sigma_FS=self.sigma[2], sigma_FD=self.sigma[3],
                  m_nominal=self.m_nominal, I_nominal=self.I_nominal,
                  composite=self.composite,
                  composite_time_constant=self.composite_time_constant,
                  composite_weight=self.composite_weight,
                  composite_step=self.composite_step,
                  composite_friction=self.composite_friction,
                  composite_min_speed=self.composite_min_speed,
                  composite_gain=self.composite_gain,
                  composite_forgetting=self.composite_forgetting,
                  composite_forgetting_scaled=self.composite_forgetting_scaled,
                  composite_friction_forgetting=self.composite_friction_forgetting,
                  composite_input=self.composite_input,
                  composite_signal_hold=self.composite_signal_hold,
                  composite_payload_restart=self.composite_payload_restart,
                  composite_filter=self.composite_filter,
                  composite_event_gate=self.composite_event_gate,
                  composite_gate_memory=self.composite_gate_memory,
                  composite_regression=self.composite_regression)
        for name in ("m_bounds", "I_bounds", "theta_FS_bounds", "theta_FD_bounds"):
            bounds = getattr(self, name)
            if not (np.all(np.asarray(bounds[0]) == -np.inf)
                    and np.all(np.asarray(bounds[1]) == np.inf)):
                kw[name] = bounds
        return kw


class ModifiedAdaptiveReference:
    """The adaptive law with the modifications of docs/method.md §9, stateful (the
    composite filter), written from the method's formulas:

    - desired: Y_m, Y_I from the split (4) at (q_d, v_d) with qr' = v_d, qr'' = a_d; xi_FS
      at v_d; Y_R at the measured state; feedback -k_e |e|^2 S added to tau;
    - dead zone S_delta = S - delta sat(S/delta) ("robust": delta = Phi);
    - composite: F = first-order filter y_{k+1} = y_k + (1 - exp(-dt/T_f)) (u_k - y_k);
      w_x = (H_x v - F[H_x v]) / T_f + F[D_x - C_x^T v]; y = F[tau_{k-1} - tau^_FS,k-1] - w_R;
      eps = w_m m^ + w_I I^ - y; m' gets -gamma_m w_m^T R eps, I' likewise; with
      composite_step = "implicit" eps is taken at the new estimates, eps + W (x^+ - x^_k),
      and the linear 2 x 2 system for x^+ = (m^, I^) is solved (before the projection);
    - composite_friction: x = (m, I, theta_FS) and the rows X_i = (w_i, F[xi_FS,i] at joint
      i's block); y = F[tau_{k-1}] - w_R; "implicit" solves the whole N x N system
      (1 + dt Gamma X^T R X) x^+ = x~ - dt Gamma X^T R (eps - X x_k);
    - composite_signal_hold = "first_order": H_x v, D_x - C_x^T v and xi_FS are linear
      between their samples, so from the second step on F_k = a F_{k-1} + b_1 u_{k-1} +
      b_0 u_k with a = exp(-dt/T_f), b_0 = 1 - T_f (1 - a)/dt, b_1 = T_f (1 - a)/dt - a
      (the exact response of 1/(T_f s + 1) to a ramp; the torque stays held);
    - composite_filter = "second_order": a second stage G = F1 on each first stage's output
      (the torque's too), linear between its samples (first_order_hold_step), and
      w = (F[p] - G[p]) / T_f + G[bias], y = G[tau] - w_R, rows G[xi_FS] ((9.3b));
    - composite_regression = "instrument": Z = (z_m, z_I), the same filter (hold, order) on the
      payload's columns at (q_d, v_d), H_x(q_d) v_d and D_x - C_x(q_d, v_d)^T v_d, with its
      own previous samples; every product that pairs W with a row weight on its left (the
      gradient Z^T R eps, Omega's X_Z^T R X_Z, P X_Z^T and S = X_Z P X_Z^T, the implicit
      steps' Z^T R W and X_Z^T R X) reads Z there; eps and e = eps + X (x - x_k) stay W's
      ((9.5e)); composite_regression = "desired": W, y and the rows' speed gate on
      (q_d, v_d) instead of (q, v);
    - composite_min_speed: R_i counts once |v_i| >= the bound has held for
      composite_gate_memory T_f, else 0;
    - composite_event_gate: after payload_changed, every R_i is 0 while the time since it is
      below composite_gate_memory T_f;
    - composite_gain = "least_squares": x~ = x_k - dt P g (g the tracking gradient) plus the
      leakage; then the batch RLS update of the rows with weights R_i dt,
      x = x~ - P X^T S^-1 e, P = P - P X^T S^-1 X P, S = diag(1/(R_i dt)) + X P X^T,
      e = eps + X (x~ - x_k); then P = (1 - s) P + s P_0, s = 1 - exp(-lambda_0 dt); then
      for each face crossed (two sweeps) x -= P e_j (x_j - b) / P_jj, then the clip;
    - composite_gain = "information": the same law with Omega = P^-1 (dense here):
      Omega = (1 - s) Omega + s Omega_0 + X^T diag(R_i dt) X (a frozen entry, P_0 = 0, out
      of X, Omega_jj = 1), s = 1 - exp(-lambda_0 rho dt) with rho = 1, or with
      composite_forgetting_scaled rho = max(1, max_j Omega_jj P_0,j) at the step's start;
      with composite_friction_forgetting lambda_F, the forgetting is per block instead:
      Omega = K Omega K + (I - K^2) Omega_0 + X^T diag(R_i dt) X, K = diag(k), k_j^2 =
      exp(-lambda_0 rho dt) on (m, I) and exp(-lambda_F rho dt) on theta_FS;
      x~ = x_k plus the leakage; x = x~ - Omega^-1 (dt g + X^T diag(R_i dt) e),
      e = eps + X (x~ - x_k); the projection with P e_j = Omega^-1 e_j, all by
      np.linalg.solve;
    - composite_payload_restart (payload_changed, information form): Omega's (m, I) rows and
      columns back to Omega_0's;
    - leakage -sigma gamma (x - x_0), times ||S_delta|| (payload) or |S_delta,i| (friction)
      for the e-modification;
    - projection: clip to the box after the step ("robust" adds >= 0 for m, I, theta_FD).
    """

    def __init__(self, robot, gains: AdaptiveGains, mods: Modifications, est: Estimates):
        self.robot, self.g, self.mods, self.est = robot, gains, mods, est
        n = robot.nv
        self.F_momentum = np.zeros((3, n))
        self.F_bias = np.zeros((3, n))
        self.F_input = np.zeros(n)
        self.last_input = np.zeros(n)
        self.F_xi = np.zeros((n, 8))
        self.previous = None  # (H_x v, bias, xi_FS) of the last step, first-order hold
        self.sliding = np.zeros(n)
        # composite_filter = "second_order": the second stage and the first stage's outputs
        # of the last step; composite_event_gate: the time since the last payload change
        self.G_momentum, self.G_bias = np.zeros((3, n)), np.zeros((3, n))
        self.G_input, self.G_xi = np.zeros(n), np.zeros((n, 8))
        self.staged = None
        self.since_event = np.inf
        # composite_regression = "instrument": Z's filter states, and its last samples
        self.Z_momentum, self.Z_bias = np.zeros((2, n)), np.zeros((2, n))
        self.GZ_momentum, self.GZ_bias = np.zeros((2, n)), np.zeros((2, n))
        self.previous_Z = self.staged_Z = None
        self.P0 = np.concatenate([[gains.gamma_m, gains.gamma_I], np.asarray(gains.Gamma_FS, float).ravel()])
        self.P = np.diag(self.P0)
        self.adapted = self.P0 > 0
        self.Omega0 = np.where(self.adapted, 1.0 / np.where(self.adapted, self.P0, 1.0), 1.0)
        self.Omega = np.diag(self.Omega0)

    def information_step(self, x_k, grad, leak, X, eps, R, dt, XZ=None):
        """x = (m, I, theta_FS) after one step of the information form (the class
        docstring), Omega updated; dense Omega and np.linalg.solve throughout. XZ: the
        instrument's rows (X without it)."""
        XZ = X if XZ is None else XZ
        keep = self.adapted.astype(float)
        x = x_k + dt * leak
        ratio = 1.0
        if self.mods.composite_forgetting_scaled:
            ratio = max(1.0, float(np.max(np.diag(self.Omega) * np.where(self.adapted, self.P0, 0.0))))
        share = -np.expm1(-self.mods.composite_forgetting * ratio * dt)
        active = R > 0
        Xa = XZ[active] * keep
        friction = self.mods.composite_friction_forgetting
        if friction is None:
            forgotten = (1 - share) * self.Omega + share * np.diag(self.Omega0)
        else:
            kept = np.full(x.size, np.exp(-friction * ratio * dt))
            kept[:2] = np.exp(-self.mods.composite_forgetting * ratio * dt)
            k = np.sqrt(kept)
            forgotten = k[:, None] * self.Omega * k[None, :] + np.diag((1 - kept) * self.Omega0)
        self.Omega = forgotten + Xa.T @ ((R[active] * dt)[:, None] * Xa)
        e = eps[active] + X[active] @ (x - x_k)
        x = x - np.linalg.solve(self.Omega, dt * grad * keep + Xa.T @ (R[active] * dt * e))
        lo, hi = self.box()
        lo_x = np.concatenate([[lo.m, lo.I], np.asarray(lo.theta_FS, float).ravel()])
        hi_x = np.concatenate([[hi.m, hi.I], np.asarray(hi.theta_FS, float).ravel()])
        for _ in range(2):
            for j in range(x.size):
                excess = x[j] - hi_x[j] if x[j] > hi_x[j] else (
                    x[j] - lo_x[j] if x[j] < lo_x[j] else 0.0)
                if excess != 0.0 and self.adapted[j]:
                    column = np.linalg.solve(self.Omega, np.eye(x.size)[j])
                    x = x - column * excess / column[j]
        return x

    def instrument(self, q_d, v_d, beta, T, second):
        """Z (n x 2): W's filter, hold and order on the payload's columns at (q_d, v_d)."""
        g, mods = self.g, self.mods
        v_d = np.asarray(v_d, float)
        terms = self.robot.terms(q_d, v_d)
        momentum = np.array([terms.H_m @ v_d, terms.H_I @ v_d])
        bias = np.array([terms.D_m - terms.C_m.T @ v_d, -terms.C_I.T @ v_d])
        if mods.composite_signal_hold == "first_order" and self.previous_Z is not None:
            self.Z_momentum = first_order_hold_step(self.Z_momentum, momentum,
                                                    self.previous_Z[0], g.dt, T)
            self.Z_bias = first_order_hold_step(self.Z_bias, bias, self.previous_Z[1], g.dt, T)
        else:
            self.Z_momentum = self.Z_momentum + beta * (momentum - self.Z_momentum)
            self.Z_bias = self.Z_bias + beta * (bias - self.Z_bias)
        self.previous_Z = (momentum, bias)
        if not second:
            return ((momentum - self.Z_momentum) / T + self.Z_bias).T
        staged = self.staged_Z
        if staged is None:
            self.GZ_momentum = self.GZ_momentum + beta * (self.Z_momentum - self.GZ_momentum)
            self.GZ_bias = self.GZ_bias + beta * (self.Z_bias - self.GZ_bias)
        else:
            self.GZ_momentum = first_order_hold_step(self.GZ_momentum, self.Z_momentum,
                                                     staged[0], g.dt, T)
            self.GZ_bias = first_order_hold_step(self.GZ_bias, self.Z_bias, staged[1], g.dt, T)
        self.staged_Z = (self.Z_momentum.copy(), self.Z_bias.copy())
        return ((self.Z_momentum - self.GZ_momentum) / T + self.GZ_bias).T

    def payload_changed(self):
        """composite_payload_restart (information form): Omega's (m, I) rows and columns go
        back to Omega_0's, so the head is Omega_0's and its coupling to theta_FS is 0; the
        friction's part of Omega and the estimates stay (docs/method.md (9.5d))."""
        if self.mods.composite_event_gate:
            self.since_event = 0.0
        if self.mods.composite_payload_restart and self.mods.composite_gain == "information":
            self.Omega[:2, :] = 0.0
            self.Omega[:, :2] = 0.0
            self.Omega[:2, :2] = np.diag(self.Omega0[:2])

    def observe(self, tau_applied):
        """composite_input = "applied": the target's input is the applied torque (minus the
        last step's tau^_FS without composite_friction)."""
        if self.mods.composite and self.mods.composite_input == "applied":
            tau_applied = np.asarray(tau_applied, float)
            self.last_input = (tau_applied if self.mods.composite_friction
                               else tau_applied - self.last_tau_FS)

    def box(self):
        n, mods = self.robot.nv, self.mods

        def side(value, width):
            value = np.asarray(value, float)
            return np.broadcast_to(value[:, None] if value.ndim == 1 else value, (n, width))

        lo = Estimates(mods.m_bounds[0], mods.I_bounds[0], side(mods.theta_FS_bounds[0], 8),
                       side(mods.theta_FD_bounds[0], 2))
        hi = Estimates(mods.m_bounds[1], mods.I_bounds[1], side(mods.theta_FS_bounds[1], 8),
                       side(mods.theta_FD_bounds[1], 2))
        if self.g.adaptation == "robust":
            lo = Estimates(max(lo.m, 0.0), max(lo.I, 0.0), lo.theta_FS,
                           np.maximum(lo.theta_FD, 0.0))
        return lo, hi

    def step(self, q, v, q_d, v_d, a_d):
        g, mods, est, robot = self.g, self.mods, self.est, self.robot
        tr = tracking(g.Lambda, q, v, q_d, v_d, a_d)
        terms = robot.terms(q, v)
        Y_R, Y_m, Y_I = regressors(terms, tr.vr, tr.ar)
        desired = mods.regressor == "desired"
        if desired:
            _, Y_m, Y_I = regressors(robot.terms(q_d, v_d), np.asarray(v_d, float),
                                     np.asarray(a_d, float))
        speed = np.asarray(v_d if desired or g.friction_velocity == "desired" else v, float)
        n = speed.size
        XFS = np.array([xi_FS(speed[i], g.v_sw[i, 0], g.v_sw[i, 1]) for i in range(n)])
        XFD = np.array([xi_FD(speed[i]) for i in range(n)])
        S = tr.S
        if g.adaptation == "robust":
            delta = np.asarray(g.Phi, float)
        elif mods.dead_zone is not None:
            delta = np.asarray(mods.dead_zone, float)
        else:
            delta = np.zeros(n)
        Sa = np.where(np.abs(S) <= delta, 0.0, S - delta * np.sign(S))

        dm = -g.gamma_m * (Sa @ Y_m)
        dI = -g.gamma_I * (Sa @ Y_I)
        dFS = -g.Gamma_FS * XFS * Sa[:, None]
        dFD = g.Gamma_FD * XFD * np.abs(Sa)[:, None]
        W = eps = None
        if mods.composite:
            beta = 1.0 - np.exp(-g.dt / mods.composite_time_constant)
            # composite_regression = "desired": the filter's state is the reference's
            on_reference = mods.composite_regression == "desired"
            state_terms = robot.terms(q_d, v_d) if on_reference else terms
            v_c = np.asarray(v_d if on_reference else v, float)
            momentum = np.array([state_terms.H_R @ v_c, state_terms.H_m @ v_c,
                                 state_terms.H_I @ v_c])
            bias = np.array([state_terms.D_R - state_terms.C_R.T @ v_c,
                             state_terms.D_m - state_terms.C_m.T @ v_c, -state_terms.C_I.T @ v_c])
            ramp = mods.composite_signal_hold == "first_order" and self.previous is not None
            if ramp:
                def hold(filtered, now, before):
                    return first_order_hold_step(filtered, now, before, g.dt,
                                                 mods.composite_time_constant)
                self.F_momentum = hold(self.F_momentum, momentum, self.previous[0])
                self.F_bias = hold(self.F_bias, bias, self.previous[1])
            else:
                self.F_momentum += beta * (momentum - self.F_momentum)
                self.F_bias += beta * (bias - self.F_bias)
            self.F_input += beta * (self.last_input - self.F_input)
            T = mods.composite_time_constant
            second = mods.composite_filter == "second_order"
            if second:
                staged = self.staged

                def smooth(smoothed, now, index):
                    if staged is None:
                        return smoothed + beta * (now - smoothed)
                    return first_order_hold_step(smoothed, now, staged[index], g.dt, T)

                self.G_momentum = smooth(self.G_momentum, self.F_momentum, 0)
                self.G_bias = smooth(self.G_bias, self.F_bias, 1)
                self.G_input = smooth(self.G_input, self.F_input, 2)
                w = (self.F_momentum - self.G_momentum) / T + self.G_bias
                y = self.G_input - w[0]
            else:
                w = (momentum - self.F_momentum) / T + self.F_bias
                y = self.F_input - w[0]
            W = w[1:].T
            eps = W @ np.array([est.m, est.I]) - y
            Z = W
            if mods.composite_regression == "instrument":
                Z = self.instrument(q_d, v_d, beta, T, second)
            R = (np.ones(n) if mods.composite_weight is None
                 else np.asarray(mods.composite_weight, float))
            if mods.composite_min_speed is not None:
                self.sliding = np.where(np.abs(v_c) < mods.composite_min_speed, 0.0,
                                        self.sliding + g.dt)
                R = np.where(self.sliding >= mods.composite_gate_memory * T, R, 0.0)
            if mods.composite_event_gate:
                if self.since_event < mods.composite_gate_memory * T:
                    R = np.zeros(n)
                self.since_event += g.dt
            if mods.composite_friction:
                if ramp:
                    self.F_xi = hold(self.F_xi, XFS, self.previous[2])
                else:
                    self.F_xi += beta * (XFS - self.F_xi)
                if second:
                    self.G_xi = smooth(self.G_xi, self.F_xi, 3)
                phi = self.G_xi if second else self.F_xi
                eps = eps + np.einsum("ij,ij->i", phi, est.theta_FS)
                X = np.zeros((n, 2 + 8 * n))
                X[:, :2] = W
                for i in range(n):
                    X[i, 2 + 8 * i: 2 + 8 * (i + 1)] = phi[i]
                XZ = X.copy()
                XZ[:, :2] = Z
            self.previous = (momentum, bias, XFS)
            if second:
                self.staged = (self.F_momentum.copy(), self.F_bias.copy(), self.F_input.copy(),
                               self.F_xi.copy())
            if not mods.composite_friction:
                dm += -g.gamma_m * (Z[:, 0] @ (R * eps))
                dI += -g.gamma_I * (Z[:, 1] @ (R * eps))
            elif mods.composite_step == "explicit" and mods.composite_gain == "gradient":
                step = -self.P0 * (XZ.T @ (R * eps))
                dm += step[0]
                dI += step[1]
                dFS = dFS + step[2:].reshape(n, 8)
        if mods.leakage != "none":
            sm, sI, sFS, sFD = mods.sigma
            payload_scale = 1.0 if mods.leakage == "sigma" else np.linalg.norm(Sa)
            joint_scale = np.ones(n) if mods.leakage == "sigma" else np.abs(Sa)
            dm += -g.gamma_m * sm * payload_scale * (est.m - mods.m_nominal)
            dI += -g.gamma_I * sI * payload_scale * (est.I - mods.I_nominal)
            dFS = dFS - sFS * joint_scale[:, None] * g.Gamma_FS * est.theta_FS
            dFD = dFD - sFD * joint_scale[:, None] * g.Gamma_FD * est.theta_FD
        dt = g.dt
        least_squares = mods.composite_gain == "least_squares"
        information = mods.composite_gain == "information"
        if information:
            x_k = np.concatenate([[est.m, est.I], est.theta_FS.ravel()])
            grad = np.concatenate([[Sa @ Y_m, Sa @ Y_I], (XFS * Sa[:, None]).ravel()])
            leak = np.zeros_like(x_k)
            if mods.leakage != "none":
                leak = np.concatenate([
                    [-g.gamma_m * sm * payload_scale * (est.m - mods.m_nominal),
                     -g.gamma_I * sI * payload_scale * (est.I - mods.I_nominal)],
                    (-sFS * joint_scale[:, None] * g.Gamma_FS * est.theta_FS).ravel()])
            x = self.information_step(x_k, grad, leak, X, eps, R, dt, XZ)
            raw = Estimates(x[0], x[1], x[2:].reshape(n, 8), est.theta_FD + dt * dFD)
        elif least_squares:
            # The tracking part through P, the leakage with the diagonal gains.
            grad = np.concatenate([[Sa @ Y_m, Sa @ Y_I], (XFS * Sa[:, None]).ravel()])
            x_k = np.concatenate([[est.m, est.I], est.theta_FS.ravel()])
            x = x_k - dt * self.P @ grad
            if mods.leakage != "none":
                leak = np.concatenate([
                    [-g.gamma_m * sm * payload_scale * (est.m - mods.m_nominal),
                     -g.gamma_I * sI * payload_scale * (est.I - mods.I_nominal)],
                    (-sFS * joint_scale[:, None] * g.Gamma_FS * est.theta_FS).ravel()])
                x = x + dt * leak
            active = R > 0
            Xa, XZa = X[active], XZ[active]
            e = eps[active] + Xa @ (x - x_k)
            S_ = np.diag(1.0 / (R[active] * dt)) + XZa @ self.P @ XZa.T
            gain = self.P @ XZa.T @ np.linalg.inv(S_)
            x = x - gain @ e
            self.P = self.P - gain @ XZa @ self.P
            share = -np.expm1(-mods.composite_forgetting * dt)
            self.P = (1 - share) * self.P + share * np.diag(self.P0)
            lo, hi = self.box()
            lo_x = np.concatenate([[lo.m, lo.I], np.asarray(lo.theta_FS, float).ravel()])
            hi_x = np.concatenate([[hi.m, hi.I], np.asarray(hi.theta_FS, float).ravel()])
            for _ in range(2):
                for j in range(x.size):
                    excess = x[j] - hi_x[j] if x[j] > hi_x[j] else (
                        x[j] - lo_x[j] if x[j] < lo_x[j] else 0.0)
                    if excess != 0.0 and self.P[j, j] > 0:
                        x = x - self.P[:, j] * excess / self.P[j, j]
            raw = Estimates(x[0], x[1], x[2:].reshape(n, 8), est.theta_FD + dt * dFD)
        else:
            raw = Estimates(est.m + dt * dm, est.I + dt * dI, est.theta_FS + dt * dFS,
                            est.theta_FD + dt * dFD)
        least_squares = least_squares or information  # both replace the diagonal steps
        if mods.composite and mods.composite_friction and mods.composite_step == "implicit" \
                and not least_squares:
            # The whole system in (m, I, theta_FS): eps at x^+ = eps + X (x^+ - x_k).
            x_k = np.concatenate([[est.m, est.I], est.theta_FS.ravel()])
            x_tilde = np.concatenate([[raw.m, raw.I], raw.theta_FS.ravel()])
            A = np.eye(x_k.size) + dt * self.P0[:, None] * (XZ.T @ (R[:, None] * X))
            x = np.linalg.solve(A, x_tilde - dt * self.P0 * (XZ.T @ (R * (eps - X @ x_k))))
            raw = Estimates(x[0], x[1], x[2:].reshape(n, 8), raw.theta_FD)
        elif mods.composite and mods.composite_step == "implicit" and not least_squares:
            # The prediction error at the new estimates: eps + W (x^+ - x^_k), solved for x^+.
            gamma = dt * np.array([g.gamma_m, g.gamma_I])
            G = Z.T @ (R[:, None] * W)
            x_k = np.array([est.m, est.I])
            m, I = np.linalg.solve(np.eye(2) + gamma[:, None] * G,
                                   np.array([raw.m, raw.I]) + gamma * (G @ x_k))
            raw = Estimates(m, I, raw.theta_FS, raw.theta_FD)
        lo, hi = self.box()
        nxt = Estimates(min(max(raw.m, lo.m), hi.m), min(max(raw.I, lo.I), hi.I),
                        np.clip(raw.theta_FS, lo.theta_FS, hi.theta_FS),
                        np.clip(raw.theta_FD, lo.theta_FD, hi.theta_FD))
        tau_FS = np.einsum("ij,ij->i", nxt.theta_FS, XFS)
        tau_FD = np.einsum("ij,ij->i", nxt.theta_FD, XFD)
        sliding = (tau_FD + g.D_FM) * sat(S / g.Phi)
        tau = Y_R + nxt.m * Y_m + nxt.I * Y_I + tau_FS - g.K_S * S - sliding
        if desired:
            tau = tau - mods.desired_feedback * (tr.e @ tr.e) * S
        self.last_input = tau if mods.composite_friction else tau - tau_FS
        self.last_tau_FS = tau_FS
        self.est = nxt
        scale = max(np.max(np.abs(x)) for x in (Y_R, nxt.m * Y_m, nxt.I * Y_I, tau_FS,
                                                 g.K_S * S, sliding))
        return AdaptiveStep(tau=tau, S=S, estimates_next=nxt, scale=scale, raw_next=raw,
                            parts=dict(W=W, eps=eps, Sa=Sa))
