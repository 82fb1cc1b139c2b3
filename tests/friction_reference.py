"""Plain numpy/scipy reference for the friction tests (docs/method.md §2 and §3).

Written from docs/method.md alone, independently of apfc, so that the tests compare the
library against a second implementation. Directional parameters follow the API draft
convention: a scalar (same both ways) or a pair (positive, negative); the positive-side
value is used for v >= 0, the negative-side value for v < 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import linprog


def pair(x):
    """(pos, neg) tuple of floats from a scalar or a 2-sequence."""
    if np.ndim(x) == 0:
        return (float(x), float(x))
    a, b = x
    return (float(a), float(b))


@dataclass(frozen=True)
class LuGreParams:
    sigma0: float
    sigma1: float
    Fv: tuple
    Fc: tuple
    Fs: tuple
    vs: tuple

    @classmethod
    def make(cls, sigma0, sigma1, Fv, Fc, Fs, vs):
        return cls(float(sigma0), float(sigma1), pair(Fv), pair(Fc), pair(Fs), pair(vs))

    def kwargs(self):
        """Keyword arguments for apfc.LuGre (pairs as (pos, neg))."""
        return dict(sigma0=self.sigma0, sigma1=self.sigma1, Fv=self.Fv, Fc=self.Fc,
                    Fs=self.Fs, vs=self.vs)

    @property
    def z_max(self):
        # max over v of g(v) is Fs of each direction (g(0) = Fs, g decreasing in |v|)
        return max(self.Fs) / self.sigma0

    def side(self, v):
        """Per-sample (Fv, Fc, Fs, vs) arrays chosen by the direction of v."""
        v = np.asarray(v, dtype=float)
        pos = v >= 0.0
        pick = lambda p: np.where(pos, p[0], p[1])  # noqa: E731
        return pick(self.Fv), pick(self.Fc), pick(self.Fs), pick(self.vs)


# Canudas de Wit et al. 1995, Table I (docs/method.md §2)
TABLE_I = LuGreParams.make(sigma0=1e5, sigma1=math.sqrt(1e5), Fv=0.4, Fc=1.0, Fs=1.5,
                           vs=0.001)

# Asymmetric set: every directional parameter differs between directions.
ASYM = LuGreParams.make(sigma0=2e4, sigma1=150.0, Fv=(0.5, 0.3), Fc=(1.0, 1.2),
                        Fs=(1.5, 1.9), vs=(0.01, 0.02))


# ---------------------------------------------------------------- LuGre, docs/method.md §2 (3)

def g(p: LuGreParams, v):
    """g(v) = Fc + (Fs - Fc) exp(-|v|/vs) with the direction's parameters."""
    v = np.asarray(v, dtype=float)
    _, Fc, Fs, vs = p.side(v)
    return Fc + (Fs - Fc) * np.exp(-np.abs(v) / vs)


def dg_dv(p: LuGreParams, v):
    """d g / d v (for v != 0)."""
    v = np.asarray(v, dtype=float)
    _, Fc, Fs, vs = p.side(v)
    return -np.sign(v) * (Fs - Fc) / vs * np.exp(-np.abs(v) / vs)


def static_torque(p: LuGreParams, v):
    """tau_FS(v) = g(v) sign(v) + Fv v."""
    v = np.asarray(v, dtype=float)
    Fv = p.side(v)[0]
    return g(p, v) * np.sign(v) + Fv * v


def static_torque_slope(p: LuGreParams, v):
    """tau_FS'(v) for v != 0: analytic derivative of g(v) sign(v) + Fv v."""
    v = np.asarray(v, dtype=float)
    Fv, Fc, Fs, vs = p.side(v)
    # d/dv [sign(v) (Fc + (Fs-Fc) exp(-|v|/vs))] = -(Fs-Fc)/vs exp(-|v|/vs) on both sides
    return Fv - (Fs - Fc) / vs * np.exp(-np.abs(v) / vs)


def steady_state_z(p: LuGreParams, v):
    return g(p, v) * np.sign(v) / p.sigma0


def zdot(p: LuGreParams, z, v):
    """z' = v - sigma0 |v| z / g(v)."""
    return v - p.sigma0 * np.abs(v) * z / g(p, v)


def friction(p: LuGreParams, z, v):
    """tau_F = sigma0 z + sigma1 z' + Fv v."""
    Fv = p.side(v)[0]
    return p.sigma0 * z + p.sigma1 * zdot(p, z, v) + Fv * v


def exact_exp_simulate(p: LuGreParams, t, v, z0=0.0, hold="left"):
    """The frozen-velocity exact step of docs/method.md §2, sample by sample (for self-checks only).

    hold="left" freezes v at v[k] on [t[k], t[k+1]]; "mid" uses (v[k] + v[k+1]) / 2.
    """
    t = np.asarray(t, float)
    v = np.asarray(v, float)
    z = np.empty_like(v)
    z[0] = z0
    for k in range(len(t) - 1):
        vk = v[k] if hold == "left" else 0.5 * (v[k] + v[k + 1])
        gk = float(g(p, vk))
        zss = gk * np.sign(vk) / p.sigma0
        z[k + 1] = zss + (z[k] - zss) * math.exp(-p.sigma0 * abs(vk) * (t[k + 1] - t[k]) / gk)
    return z, friction(p, z, v)


def radau_lugre(p: LuGreParams, vfun, t_eval, z0=0.0, rtol=1e-10, atol=1e-14):
    """Tight-tolerance stiff reference: the LuGre ODE driven by a continuous v(t).

    Returns (z, tau_F) at t_eval.
    """
    sides = tuple((p.Fc[i], p.Fs[i], p.vs[i]) for i in (0, 1))

    def g_of(v):  # g(p, v) in scalar arithmetic (Radau calls these some 10^5 times)
        Fc, Fs, vs = sides[0] if v >= 0.0 else sides[1]
        return Fc + (Fs - Fc) * math.exp(-abs(v) / vs)

    def rhs(t, y):
        v = float(vfun(t))
        return [v - p.sigma0 * abs(v) * y[0] / g_of(v)]

    def jac(t, y):
        v = float(vfun(t))
        return [[-p.sigma0 * abs(v) / g_of(v)]]

    t_eval = np.asarray(t_eval, float)
    sol = solve_ivp(rhs, (t_eval[0], t_eval[-1]), [z0], method="Radau", t_eval=t_eval,
                    rtol=rtol, atol=atol, jac=jac)
    assert sol.success, sol.message
    z = sol.y[0]
    v = vfun(t_eval)
    return z, friction(p, z, v)


# ------------------------------------------------------- stick-slip (Canudas de Wit 1995)

def stick_slip_rhs(p: LuGreParams, m=1.0, k=2.0, v_pull=0.1):
    """m x'' = k (v_pull t - x) - tau_F(x', z); state (x, x', z). The formulas of g, z' and
    tau_F above, in scalar arithmetic: Radau calls these some 10^5 times, where numpy's
    per-call overhead on one number was most of the reference's time."""
    sides = tuple((p.Fv[i], p.Fc[i], p.Fs[i], p.vs[i]) for i in (0, 1))
    sigma0, sigma1 = p.sigma0, p.sigma1

    def rhs(t, y):
        x, xd, z = (float(c) for c in y)
        Fv, Fc, Fs, vs = sides[0] if xd >= 0.0 else sides[1]
        gv = Fc + (Fs - Fc) * math.exp(-abs(xd) / vs)
        zd = xd - sigma0 * abs(xd) * z / gv
        F = sigma0 * z + sigma1 * zd + Fv * xd
        return [xd, (k * (v_pull * t - x) - F) / m, zd]

    def jac(t, y):
        x, xd, z = (float(c) for c in y)
        Fv, Fc, Fs, vs = sides[0] if xd >= 0.0 else sides[1]
        decay = math.exp(-abs(xd) / vs)
        gv = Fc + (Fs - Fc) * decay
        dgv = -math.copysign(1.0, xd) * (Fs - Fc) / vs * decay if xd != 0.0 else 0.0
        # d(|v|/g)/dv = sign(v)/g - |v| g'/g^2
        sign = (xd > 0.0) - (xd < 0.0)
        dq = sign / gv - abs(xd) * dgv / gv**2
        dzd_dxd = 1.0 - sigma0 * z * dq
        dzd_dz = -sigma0 * abs(xd) / gv
        dF_dxd = sigma1 * dzd_dxd + Fv
        dF_dz = sigma0 + sigma1 * dzd_dz
        return [[0.0, 1.0, 0.0],
                [-k / m, -dF_dxd / m, -dF_dz / m],
                [0.0, dzd_dxd, dzd_dz]]

    return rhs, jac


def stick_slip(p: LuGreParams, t_eval, m=1.0, k=2.0, v_pull=0.1, rtol=1e-9, atol=None):
    """Closed-loop stick-slip, integrated with Radau. Returns (x, xd, z, tau_F) at t_eval."""
    rhs, jac = stick_slip_rhs(p, m, k, v_pull)
    if atol is None:
        atol = [1e-12, 1e-12, 1e-14 * p.sigma0 / 1e5 * 1e-0]
    t_eval = np.asarray(t_eval, float)
    sol = solve_ivp(rhs, (t_eval[0], t_eval[-1]), [0.0, 0.0, 0.0], method="Radau",
                    t_eval=t_eval, rtol=rtol, atol=atol, jac=jac, dense_output=False)
    assert sol.success, sol.message
    x, xd, z = sol.y
    return x, xd, z, friction(p, z, xd)


# ---------------------------------------------- piecewise-linear model, docs/method.md §3 (8)-(13)

def piecewise_theta(p: LuGreParams, v_max):
    """theta_FS = (a1+, b1+, a2+, b2+, a1-, b1-, a2-, b2-) from (8)-(9) and the mirror."""
    vmp, vmn = pair(v_max)
    Fv, Fc, Fs, vs = p.Fv, p.Fc, p.Fs, p.vs
    # positive side: tangent at 0+ (8) and at v_max+ (9)
    a1p = Fs[0]
    b1p = Fv[0] - (Fs[0] - Fc[0]) / vs[0]
    b2p = float(static_torque_slope(p, vmp))
    a2p = float(static_torque(p, vmp)) - b2p * vmp
    # negative side: tangent at 0- and at -v_max-
    a1n = -Fs[1]
    b1n = Fv[1] - (Fs[1] - Fc[1]) / vs[1]
    b2n = float(static_torque_slope(p, -vmn))
    a2n = float(static_torque(p, -vmn)) - b2n * (-vmn)
    return np.array([a1p, b1p, a2p, b2p, a1n, b1n, a2n, b2n])


def piecewise_v_sw(theta):
    """(v_sw+, v_sw-) where the two lines of each side cross (11); both positive."""
    a1p, b1p, a2p, b2p, a1n, b1n, a2n, b2n = theta
    vp = (a1p - a2p) / (b2p - b1p)
    vn_cross = (a2n - a1n) / (b1n - b2n)  # crossing abscissa on the negative side
    return (vp, -vn_cross)


def xi_FS(v, v_sw):
    """(12)-(13), elementwise; shape v.shape + (8,)."""
    v = np.asarray(v, float)
    vsp, vsn = pair(v_sw)
    mu1p = ((v >= 0) & (v <= vsp)).astype(float)
    mu2p = (v > vsp).astype(float)
    mu1n = ((v >= -vsn) & (v < 0)).astype(float)
    mu2n = (v < -vsn).astype(float)
    return np.stack([mu1p, mu1p * v, mu2p, mu2p * v, mu1n, mu1n * v, mu2n, mu2n * v],
                    axis=-1)


def xi_FD(v):
    v = np.asarray(v, float)
    return np.stack([np.ones_like(v), np.abs(v)], axis=-1)


def active_line(theta, v, v_sw):
    """The line selected by (13) at v, computed case by case (not through xi_FS)."""
    a1p, b1p, a2p, b2p, a1n, b1n, a2n, b2n = theta
    vsp, vsn = pair(v_sw)
    out = []
    for x in np.atleast_1d(np.asarray(v, float)):
        if 0 <= x <= vsp:
            out.append(a1p + b1p * x)
        elif x > vsp:
            out.append(a2p + b2p * x)
        elif -vsn <= x < 0:
            out.append(a1n + b1n * x)
        else:
            out.append(a2n + b2n * x)
    return np.array(out)


def dynamic_bound_lp(tau_FD, v):
    """min sum_k (a + b |v_k|) s.t. a + b |v_k| >= |tau_FD,k|, a, b >= 0.

    Returns (a, b, objective).
    """
    av = np.abs(np.asarray(v, float))
    y = np.abs(np.asarray(tau_FD, float))
    c = np.array([len(av), av.sum()])
    A_ub = -np.column_stack([np.ones_like(av), av])
    res = linprog(c, A_ub=A_ub, b_ub=-y, bounds=[(0, None), (0, None)], method="highs")
    assert res.status == 0, res.message
    return res.x[0], res.x[1], res.fun
