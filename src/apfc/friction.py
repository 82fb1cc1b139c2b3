"""Joint friction: the LuGre model (docs/method.md §2) and the paper's piecewise-linear static
model with its regressors (docs/method.md §3, (8)-(13)).

Direction convention: every directional parameter is either one number (the same both
ways) or a pair ``(positive, negative)``: the value used for v >= 0, then for v < 0. All
are positive magnitudes, so ``Fc=(1.0, 1.2)`` means tau_FS -> +1.0 for fast positive
motion and -> -1.2 for fast negative motion.
"""

from __future__ import annotations

import numpy as np

from apfc import _core
from apfc.errors import as_number, as_pair, as_vector, require_positive


def _map_velocity(function, v):
    """Apply a C++ per-velocity function to a scalar or an array of any shape."""
    array = np.asarray(v, dtype=np.float64)
    out = function(np.ascontiguousarray(array.ravel())).reshape(array.shape)
    return float(out) if out.ndim == 0 else out


class LuGre:
    """LuGre friction of one joint (docs/method.md §2, the paper's (3)).

        z'    = v - sigma0 |v| z / g(v)
        tau_F = sigma0 z + sigma1 z' + Fv v
        g(v)  = Fc + (Fs - Fc) exp(-|v| / vs)
    """

    def __init__(self, sigma0, sigma1, Fv, Fc, Fs, vs):
        self._pairs = {
            "Fv": as_pair(Fv, "Fv"),
            "Fc": as_pair(Fc, "Fc"),
            "Fs": as_pair(Fs, "Fs"),
            "vs": as_pair(vs, "vs"),
        }
        sides = [
            _core.DirectionalFriction(
                Fc=self._pairs["Fc"][k],
                Fs=self._pairs["Fs"][k],
                vs=self._pairs["vs"][k],
                Fv=self._pairs["Fv"][k],
            )
            for k in (0, 1)
        ]
        self._core = _core.LuGreCore(
            as_number(sigma0, "sigma0"), as_number(sigma1, "sigma1"), sides[0], sides[1]
        )

    @classmethod
    def canudas_de_wit_1995(cls) -> "LuGre":
        """The classical parameter set of Canudas de Wit et al. (1995), Table I."""
        return cls(sigma0=1e5, sigma1=np.sqrt(1e5), Fv=0.4, Fc=1.0, Fs=1.5, vs=0.001)

    @classmethod
    def from_core(cls, core: _core.LuGreCore) -> "LuGre":
        p, n = core.positive, core.negative
        return cls(core.sigma0, core.sigma1, (p.Fv, n.Fv), (p.Fc, n.Fc), (p.Fs, n.Fs), (p.vs, n.vs))

    # -- parameters ----------------------------------------------------------------------
    sigma0 = property(lambda self: self._core.sigma0)
    sigma1 = property(lambda self: self._core.sigma1)
    Fv = property(lambda self: self._pairs["Fv"])
    Fc = property(lambda self: self._pairs["Fc"])
    Fs = property(lambda self: self._pairs["Fs"])
    vs = property(lambda self: self._pairs["vs"])

    @property
    def z_max(self) -> float:
        """max g / sigma0: z stays within +-z_max once it starts there."""
        return self._core.z_bound

    @property
    def core(self) -> _core.LuGreCore:
        return self._core

    # -- curves --------------------------------------------------------------------------
    def g(self, v):
        return _map_velocity(self._core.g, v)

    def static_torque(self, v):
        """tau_FS(v) = g(v) sign(v) + Fv v (docs/method.md §2, the paper's (7))."""
        return _map_velocity(self._core.static_torque, v)

    def static_torque_slope(self, v):
        """d tau_FS / dv, one-sided at 0 (v = 0 counts as positive)."""
        return _map_velocity(self._core.static_torque_slope, v)

    def steady_state_z(self, v):
        """z_ss = g(v) sign(v) / sigma0."""
        return _map_velocity(self._core.steady_state_z, v)

    def simulate(self, t, v, z0: float = 0.0):
        """Friction under velocity samples v[k] at times t[k], with the plant's step scheme.

        Returns (z, tau_F), arrays of len(t). Over each interval the velocity is frozen at
        its end value and z follows the exact solution of the frozen equation (stable for
        any step; see cpp/include/apfc/lugre.hpp).
        """
        t = as_vector(t, "t")
        v = as_vector(v, "v")
        return self._core.simulate(t, v, as_number(z0, "z0"))

    def __repr__(self) -> str:
        return (
            f"LuGre(sigma0={self.sigma0:g}, sigma1={self.sigma1:g}, Fv={self.Fv}, "
            f"Fc={self.Fc}, Fs={self.Fs}, vs={self.vs})"
        )


def _v_sw_pair(v_sw) -> tuple[float, float]:
    pair = as_pair(v_sw, "v_sw")
    for value in pair:
        require_positive(value, "v_sw")
    return pair


def xi_FS(v, v_sw):
    """The regressor of (12) with the switching functions (13); shape v.shape + (8,).

    v_sw is the controller's guess of the switching velocities, a number or a
    (positive, negative) pair of positive magnitudes.
    """
    vsw_pos, vsw_neg = _v_sw_pair(v_sw)
    array = np.asarray(v, dtype=np.float64)
    if not np.all(np.isfinite(array)):
        # A NaN velocity would switch every mu off and silently give a zero regressor.
        raise ValueError("v must be finite: xi_FS of a NaN or infinite velocity is undefined")
    rows = _core.xi_FS(np.ascontiguousarray(array.ravel()), vsw_pos, vsw_neg)
    return rows.reshape(array.shape + (8,))


def xi_FD(v):
    """The regressor of the dynamic-friction bound (6): (1, |v|); shape v.shape + (2,)."""
    array = np.asarray(v, dtype=np.float64)
    return np.stack([np.ones_like(array), np.abs(array)], axis=-1)


class PiecewiseLinearFriction:
    """Two tangent lines per direction of motion approximating tau_FS (docs/method.md §3).

    theta_FS = (a1+, b1+, a2+, b2+, a1-, b1-, a2-, b2-), the order of (12). d1 is the
    tangent at 0 (8), d2 the tangent at the largest expected speed v_max (9); they cross
    at v_sw (11).
    """

    LINE_NAMES = ("d1+", "d2+", "d1-", "d2-")

    def __init__(self, theta_FS, v_sw, v_max, lugre: LuGre | None = None):
        self.theta_FS = np.asarray(theta_FS, dtype=np.float64)
        self.v_sw = tuple(v_sw)
        self.v_max = tuple(v_max)
        self.lugre = lugre

    @classmethod
    def from_lugre(cls, lugre: LuGre, v_max) -> "PiecewiseLinearFriction":
        vmax_pos, vmax_neg = as_pair(v_max, "v_max")
        theta, vsw_pos, vsw_neg = _core.piecewise_from_lugre(lugre.core, vmax_pos, vmax_neg)
        return cls(theta, (vsw_pos, vsw_neg), (vmax_pos, vmax_neg), lugre)

    @property
    def lines(self) -> dict[str, tuple[float, float]]:
        """{'d1+': (a1+, b1+), 'd2+': ..., 'd1-': ..., 'd2-': ...}: tau = a + b v."""
        pairs = self.theta_FS.reshape(4, 2)
        return {name: (float(a), float(b)) for name, (a, b) in zip(self.LINE_NAMES, pairs)}

    def torque(self, v, v_sw=None):
        """theta_FS^T xi_FS(v, v_sw), with the true switching velocities by default."""
        return xi_FS(v, self.v_sw if v_sw is None else v_sw) @ self.theta_FS

    def __repr__(self) -> str:
        return f"PiecewiseLinearFriction(v_sw={self.v_sw}, v_max={self.v_max})"


def dynamic_bound(lugre: LuGre, t, v, z0: float = 0.0) -> tuple[float, float]:
    """The smallest theta_FD = (a_D, b_D) >= 0 with |tau_FD| <= a_D + b_D |v| along a motion.

    tau_FD = tau_F - tau_FS is the dynamic part of the friction (docs/method.md §3, (6)), simulated
    along the velocity samples (t, v). "Smallest" minimises the bound summed over the
    samples, a linear program.
    """
    v = as_vector(v, "v")
    _, tau_F = lugre.simulate(t, v, z0)
    excess = np.abs(tau_F - lugre.static_torque(v))
    speed = np.abs(v)
    # Scale b so both unknowns are of order one for the solver.
    speed_scale = max(float(speed.max()), 1e-12)
    # imported here: scipy.optimize is half of `import apfc` (about 1 s), and only this needs it
    from scipy.optimize import linprog

    result = linprog(
        c=[len(v), speed.sum() / speed_scale],
        A_ub=-np.column_stack([np.ones_like(speed), speed / speed_scale]),
        b_ub=-excess,
        bounds=[(0, None), (0, None)],
        method="highs",
    )
    if not result.success:
        raise RuntimeError(f"the bound's linear program failed: {result.message}")
    a_D, b_scaled = result.x
    return float(a_D), float(b_scaled / speed_scale)
