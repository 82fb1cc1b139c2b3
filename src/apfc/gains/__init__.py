"""Gains that are safe for the sampled loop, and the check of a scenario's gains.

The stability proof of docs/method.md §6 is continuous-time. The C++ loop samples the
state at t_k, computes the torque and holds it over [t_k, t_k+1) (zero-order hold, no
extra computation delay: cpp/src/sim/simulation.cpp). This module analyses that sampled
loop per joint (docs/method.md §9, "The sampled loop"):

- the linearised joint loop: plant 1/(h s^2), h the joint's effective inertia (the
  diagonal H_ii over the reference and the payload range, plus rotor inertia), and the
  controller's position and velocity gains (velocity measured, not differenced),
  discretised exactly (ZOH) and judged by the spectral radius of the closed-loop matrix;
- inside the boundary layer the switching term (theta_FD + D_FM) sat(S/Phi) has slope
  (theta_FD + D_FM)/Phi: extra feedback on S. theta_FD only grows under (18); its growth
  over a run is bounded by Gamma_FD Phi T while |S| stays within Phi;
- the adaptation loops of m, I and theta_FS with the regressor frozen at samples of the
  reference: the estimate is one more state of the sampled loop.

A loop's margin is its gain margin: the factor by which its gains could be multiplied
before the spectral radius reaches 1. A loop is safe when that factor is at least
`REQUIRED_MARGIN` (6 dB), for every joint, inertia and sample checked.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from apfc.controllers import per_joint, per_joint_rows
from apfc.errors import GainsError
from apfc.friction import xi_FS
from apfc.robot.units import fmt
from apfc.controllers.variants import THETA_FD_FACE, LawFieldError

REQUIRED_MARGIN = 2.0  # a gain margin of 6 dB
STABLE = 1.0 + 1e-9  # a spectral radius at or below this is (marginally) stable
_MARGIN_CAP = 1e3  # margins are searched up to this factor


def _one_blas_thread(function):
    """Run with one BLAS thread: the checks solve thousands of eigenvalue problems of 3x3 to
    15x15 matrices, where OpenBLAS's threads only add their hand-offs (tests/test_gains.py's
    suggest-then-check on the SCARA: 7.7 s with two threads, 6.0 s with one; as in
    apfc.identify.fit)."""
    @functools.wraps(function)
    def wrapper(*args, **kwargs):
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=1, user_api="blas"):
            return function(*args, **kwargs)
    return wrapper


# -- the sampled joint loop ------------------------------------------------------------------
# The checks search margins of many loops (inertias along a range, samples of the reference);
# each search runs on all of them at once: a stack of matrices per step, one eigvals call
# (numpy's LAPACK loop gives each matrix of a stack the bits it gives it alone).
def joint_loop_matrices(h, Kp, Kd, dt: float, Ki=0.0, delay: bool = False) -> np.ndarray:
    """The stack (P, size, size) of joint_loop_matrix over arrays h, Kp, Kd, Ki of length P
    (or scalars, broadcast). Every matrix of a stack has the integral state if any Ki is
    nonzero, so a stack's loops share one Ki (as every caller's do)."""
    h, Kp, Kd, Ki = np.broadcast_arrays(*(np.atleast_1d(np.asarray(x, dtype=float))
                                          for x in (h, Kp, Kd, Ki)))
    integral = bool(np.any(Ki != 0.0))
    size = 2 + integral + delay
    M = np.zeros((len(h), size, size))
    M[:, 0, 0], M[:, 0, 1], M[:, 1, 1] = 1.0, dt, 1.0  # A = [[1, dt], [0, 1]]
    B = np.stack([dt * dt / (2.0 * h), dt / h], axis=1)
    K = np.stack([Kp, Kd], axis=1)
    z = 2 if integral else None
    if integral:
        M[:, z, 0], M[:, z, z] = dt, 1.0
    if delay:  # x_{k+1} = A x_k + B u_{k-1}; u_k becomes the stored input
        M[:, :2, -1] = B
        M[:, -1, :2] = -K
        if integral:
            M[:, -1, z] = -Ki
    else:
        M[:, :2, :2] -= B[:, :, None] * K[:, None, :]
        if integral:
            M[:, :2, z] -= B * Ki[:, None]
    return M


def joint_loop_matrix(h: float, Kp: float, Kd: float, dt: float, Ki: float = 0.0,
                      delay: bool = False) -> np.ndarray:
    """Closed-loop matrix of one joint: plant e'' = u / h under zero-order hold over dt,
    u_k = -(Kp e_k + Kd e'_k + Ki z_k) with z_{k+1} = z_k + dt e_k (the C++ PID's order).
    State (e, e'[, z][, u_{k-1}]): z only with Ki > 0; delay=True applies u_k one period
    late."""
    return joint_loop_matrices(h, Kp, Kd, dt, Ki, delay)[0]


def spectral_radii(stack: np.ndarray) -> np.ndarray:
    return np.max(np.abs(np.linalg.eigvals(stack)), axis=-1)


def spectral_radius(M: np.ndarray) -> float:
    return float(spectral_radii(M[None])[0])


def gain_margins(radii_at, count: int) -> np.ndarray:
    """gain_margin of `count` loops at once: radii_at(c) takes the factors c (count,), one
    per loop, and returns the loops' spectral radii at them (count,)."""
    margins = np.full(count, np.nan)
    unstable = radii_at(np.ones(count)) > STABLE
    # Unstable at their own gains: the first stable factor down a geometric scale, else 0.
    pending = unstable.copy()
    for c in np.geomspace(1.0, 1e-4, 41)[1:]:
        if not pending.any():
            break
        found = pending & (radii_at(np.where(pending, c, 1.0)) <= STABLE)
        margins[found] = c
        pending &= ~found
    margins[pending] = 0.0
    lo, hi = np.ones(count), np.full(count, 2.0)
    doubling = ~unstable
    while doubling.any():  # (the loops done are evaluated at 1, already known to be finite)
        stable = radii_at(np.where(doubling, hi, 1.0)) <= STABLE
        grow = doubling & stable
        lo[grow], hi[grow] = hi[grow], hi[grow] * 2.0
        capped = grow & (hi > _MARGIN_CAP)
        margins[capped] = _MARGIN_CAP
        doubling &= stable & ~capped
    bisecting = np.isnan(margins)
    while (bisecting := bisecting & (hi / lo > 1.0 + 1e-3)).any():
        mid = np.where(bisecting, np.sqrt(lo * hi), lo)
        below = radii_at(mid) <= STABLE
        lo = np.where(bisecting & below, mid, lo)
        hi = np.where(bisecting & ~below, mid, hi)
    margins = np.where(np.isnan(margins), lo, margins)
    return margins


def gain_margin(radius_at) -> float:
    """How far the loop's gains can be scaled up: the largest factor c (up to _MARGIN_CAP)
    with radius_at(c') <= 1 for c' in [1, c]. When the loop is unstable at its own gains,
    the largest stable factor below 1 instead (0 if none down to 1e-4)."""
    return float(gain_margins(lambda c: np.array([radius_at(float(c[0]))]), 1)[0])


def _margins(hs, Kp, Kd, dt, Ki=0.0, delay=False) -> np.ndarray:
    """The gain margin of each joint loop (hs, Kp, Kd arrays of one length; Ki shared)."""
    return gain_margins(lambda c: spectral_radii(
        joint_loop_matrices(hs, c * Kp, c * Kd, dt, c * Ki, delay)), len(hs))


def _worst_margin(hs, Kp, Kd, dt, Ki=0.0, delay=False) -> tuple[float, float, float]:
    """(margin, spectral radius, h) of the worst inertia in hs; Kp, Kd per inertia or one
    for all."""
    hs = np.atleast_1d(np.asarray(hs, dtype=float))
    Kp, Kd = np.broadcast_to(Kp, hs.shape), np.broadcast_to(Kd, hs.shape)
    margins = _margins(hs, Kp, Kd, dt, Ki, delay)
    w = int(np.argmin(margins))  # the first of the smallest, as a loop over hs would keep
    radius = spectral_radius(joint_loop_matrix(hs[w], Kp[w], Kd[w], dt, Ki, delay))
    return float(margins[w]), radius, float(hs[w])


def _worst_sliding(hs, model_min, model_max, K, Lam, dt, delay) -> tuple[float, float, float]:
    """The sliding loop tau = h^ ar - K S linearised: position gain K Lambda, velocity
    gain K + h^ Lambda (ar holds -Lambda e'). h^ is the controller's model of the joint's
    inertia: the arm alone (model_min) for the model-based law; for the adaptive law
    anything up to the top of the payload range (model_max), whatever the true payload:
    the estimates overshoot while friction is unlearned (measured: I^ above the truth at
    zero payload). Estimates beyond the payload range are not covered."""
    cases = [(h, model_h) for h in hs for model_h in {model_min, model_max}]
    return _worst_margin([h for h, _ in cases], K * Lam,
                         np.array([K + model_h * Lam for _, model_h in cases]), dt, 0.0, delay)


def _adaptation_matrices(h, Kp, Kd, Lambda, Y, gain, dt) -> np.ndarray:
    """The stack (P, 2n+1, 2n+1) of _adaptation_matrix over P loops: h, Kp, Kd, Y (P, n)
    (or (n,), shared), gain (P,); Lambda (n,)."""
    gain = np.atleast_1d(np.asarray(gain, dtype=float))
    P = len(gain)
    h, Kp, Kd, Y = (np.broadcast_to(np.asarray(x, dtype=float), (P, len(Lambda)))
                    for x in (h, Kp, Kd, Y))
    n = h.shape[1]
    M = np.zeros((P, 2 * n + 1, 2 * n + 1))
    update = np.zeros((P, 2 * n + 1))  # x~_{k+1} as a function of the state at k
    update[:, 0:2 * n:2] = dt * gain[:, None] * Y * np.asarray(Lambda)
    update[:, 1:2 * n:2] = dt * gain[:, None] * Y
    update[:, -1] = 1.0
    # Per joint i, b = (dt^2 / (2 h_i), dt / h_i): the block [[1, dt], [0, 1]] - b (Kp_i, Kd_i)
    # on the diagonal, then b Y_i update subtracted from its two rows (the same operations
    # on every entry as one joint at a time, for all joints at once).
    b = np.empty((P, 2 * n))
    b[:, 0::2] = dt * dt / (2 * h)
    b[:, 1::2] = dt / h
    even, odd = np.arange(0, 2 * n, 2), np.arange(1, 2 * n, 2)
    M[:, even, even] = 1.0 - b[:, 0::2] * Kp
    M[:, even, odd] = dt - b[:, 0::2] * Kd
    M[:, odd, even] = 0.0 - b[:, 1::2] * Kp
    M[:, odd, odd] = 1.0 - b[:, 1::2] * Kd
    M[:, :2 * n, :] -= (b * np.repeat(Y, 2, axis=1))[:, :, None] * update[:, None, :]
    M[:, -1] = update
    return M


def _adaptation_matrix(h, Kp, Kd, Lambda, Y, gain, dt) -> np.ndarray:
    """The sampled loop of the joints (diagonal inertias h) and one estimate x~ = x - x^
    whose regressor is Y (frozen). The C++ law updates the estimate first and computes
    the torque with the updated one (docs/method.md (18), then (17)):
    x~_{k+1} = x~_k + dt gain S_k.Y with S = e' + Lambda e, and
    u_k = -Kp e_k - Kd e'_k - Y x~_{k+1} (the torque error of the estimate)."""
    return _adaptation_matrices(h, Kp, Kd, np.atleast_1d(np.asarray(Lambda, dtype=float)),
                                Y, [gain], dt)[0]


def _worst_adaptation(h, Kp, Kd, Lam, Y, gain, dt):
    """(index, margin, radius) of the worst of P adaptation loops (the rows of h, Kd, Y and
    gain) whose joint loops are stable without adaptation, in their order; None if none is."""
    stable = spectral_radii(_adaptation_matrices(h, Kp, Kd, Lam, Y, np.zeros(len(gain)), dt)) <= STABLE
    index = np.flatnonzero(stable)  # the others' joint loops are unstable already (reported)
    if not len(index):
        return None
    h, Kd, Y, gain = h[index], Kd[index], Y[index], gain[index]
    margins = gain_margins(lambda c: spectral_radii(
        _adaptation_matrices(h, Kp, Kd, Lam, Y, c * gain, dt)), len(index))
    w = int(np.argmin(margins))
    radius = spectral_radius(_adaptation_matrix(h[w], Kp, Kd[w], Lam, Y[w], gain[w], dt))
    return int(index[w]), float(margins[w]), radius


# -- inertia bounds along the reference ---------------------------------------------------
@dataclass
class InertiaBounds:
    """Per joint, over the reference samples and the payload range: the plant's diagonal
    inertia h (with rotor inertia) and the controller's model h^ (arm only, up to loaded)."""

    h_min: np.ndarray
    h_max: np.ndarray
    h_mean: np.ndarray  # at the middle of the payload range
    model_min: np.ndarray  # H_R,ii: the model-based controller's, the adaptive's at m^ = I^ = 0
    model_max: np.ndarray  # H_ii at the top of the payload range, without rotor inertia


def inertia_bounds(robot, q_samples, payload_range, armature=0.0) -> InertiaBounds:
    """H = H_R + m H_m + I H_I with H_m, H_I positive semi-definite, so each diagonal is
    smallest at m = I = 0 and largest at (m_max, I_max) (docs/method.md (4)). H_R holds the
    robot's own model.armature; `armature` adds rotor inertia the plant has but the
    controllers' model does not."""
    m_max, I_max = _payload_range(payload_range)
    armature = per_joint(armature, robot.nv, "armature")
    if (armature < 0).any() or not np.isfinite(armature).all():
        raise GainsError("armature must be finite and >= 0")
    zero = np.zeros(robot.nv)
    diag_R, diag_m, diag_I = [], [], []
    for q in q_samples:
        terms = robot.terms(q, zero)
        diag_R.append(np.diag(terms.H_R))
        diag_m.append(np.diag(terms.H_m))
        diag_I.append(np.diag(terms.H_I))
    R, Hm, HI = np.array(diag_R), np.array(diag_m), np.array(diag_I)
    loaded = R + m_max * Hm + I_max * HI
    return InertiaBounds(
        h_min=R.min(axis=0) + armature, h_max=loaded.max(axis=0) + armature,
        h_mean=(R + 0.5 * (m_max * Hm + I_max * HI)).mean(axis=0) + armature,
        model_min=R.min(axis=0), model_max=loaded.max(axis=0))


def _payload_range(payload_range) -> tuple[float, float]:
    try:
        m_max, I_max = (float(x) for x in payload_range)
    except (TypeError, ValueError):
        raise GainsError("payload_range must be (m_max, I_max)") from None
    if not (math.isfinite(m_max) and m_max >= 0 and math.isfinite(I_max) and I_max >= 0):
        raise GainsError(f"payload_range must be finite and >= 0, got ({m_max}, {I_max})")
    return m_max, I_max


def _subsample(reference, count=40) -> np.ndarray:
    index = np.unique(np.linspace(0, len(reference.t) - 1, count).round().astype(int))
    return index


# -- the report ----------------------------------------------------------------------------
@dataclass
class LoopMargin:
    controller: str
    joint: str
    gain: str  # the gain that this loop's margin is about
    margin: float  # the gain margin (>= REQUIRED_MARGIN: safe)
    radius: float  # the spectral radius at the scenario's gains, worst case
    detail: str = ""

    @property
    def safe(self) -> bool:
        return self.margin >= REQUIRED_MARGIN


@dataclass
class GainReport:
    control_period: float
    payload_range: tuple[float, float]
    loops: list[LoopMargin] = field(default_factory=list)

    @property
    def unsafe(self) -> list[LoopMargin]:
        return [loop for loop in self.loops if not loop.safe]

    def worst(self, controller: str) -> LoopMargin:
        return min((lp for lp in self.loops if lp.controller == controller),
                   key=lambda lp: lp.margin)

    def format(self) -> str:
        # margin: the factor the loop's gains could grow by before instability (searched up
        # to _MARGIN_CAP, printed ">= 1000" there); radius: the spectral radius at the gains.
        lines = [f"control period {fmt(self.control_period)} s, payload m in [0, "
                 f"{fmt(self.payload_range[0])}] kg, I in [0, {fmt(self.payload_range[1])}] "
                 f"kg m^2; safe: gain margin (the factor the gains could grow by) >= "
                 f"{fmt(REQUIRED_MARGIN)}"]
        width = max([16] + [len(loop.controller) for loop in self.loops])
        lines += [f"{'controller':<{width}} {'joint':<22} {'gain':<12} {'margin':>8} {'radius':>9}"]
        for loop in self.loops:
            flag = "   safe" if loop.safe else "   UNSAFE"
            margin = f">= {fmt(_MARGIN_CAP)}" if loop.margin >= _MARGIN_CAP else fmt(loop.margin, 3)
            lines.append(f"{loop.controller:<{width}} {loop.joint:<22} {loop.gain:<12} "
                         f"{margin:>8} {fmt(loop.radius, 6):>9}{flag}"
                         + (f"  ({loop.detail})" if loop.detail and not loop.safe else ""))
        return "\n".join(lines)

    def verdict(self) -> str:
        """One line: safe or not, with the smallest margin or the unsafe loops."""
        if not self.loops:
            return "verdict: nothing checked"
        if self.unsafe:
            names = ", ".join(f"{lp.controller} {lp.joint} {lp.gain}" for lp in self.unsafe)
            return (f"verdict: UNSAFE: {len(self.unsafe)} of {len(self.loops)} loops have a gain "
                    f"margin below {fmt(REQUIRED_MARGIN)} ({names})")
        least = min(self.loops, key=lambda lp: lp.margin)
        return (f"verdict: safe: all {len(self.loops)} loops have a gain margin >= "
                f"{fmt(REQUIRED_MARGIN)}; the smallest is {fmt(least.margin, 3)} "
                f"({least.controller} {least.joint} {least.gain})")


LAWS = ("pid", "model_based", "adaptive", "adaptive_paper")


@_one_blas_thread
def check(robot, reference, control_period, payload_range, Lambda, K_S, pid, adaptive,
          armature=0.0, duration=None, delay=False, laws=LAWS,
          theta_FD_max=None) -> GainReport:
    """The margins of every joint loop of the controllers in `laws`, and of their
    adaptation loops: "adaptive_paper" is the paper's law (18), "adaptive" the default law
    (see _check_default_law).

    pid: dict with Kp, Ki, Kd; adaptive: dict with Phi, D_FM, gamma_m, gamma_I, Gamma_FS,
    Gamma_FD, v_sw (numbers or per joint, as in a scenario's [controllers]). theta_FD_max:
    the default law's upper face of theta_FD per joint (default THETA_FD_FACE x D_FM)."""
    n, dt = robot.nv, float(control_period)
    if not (math.isfinite(dt) and dt > 0):
        raise GainsError(f"control_period must be > 0, got {control_period}")
    names = robot.joint_names
    T = float(duration if duration is not None else reference.t[-1] - reference.t[0])
    Lam, K = per_joint(Lambda, n, "Lambda"), per_joint(K_S, n, "K_S")
    Kp, Ki, Kd = (per_joint(pid[k], n, f"pid.{k}") for k in ("Kp", "Ki", "Kd"))
    Phi, D_FM = per_joint(adaptive["Phi"], n, "Phi"), per_joint(adaptive.get("D_FM", 0.0), n, "D_FM")
    Gamma_FD = per_joint_rows(adaptive["Gamma_FD"], n, 2, "Gamma_FD")
    Gamma_FS = per_joint_rows(adaptive["Gamma_FS"], n, 8, "Gamma_FS")
    v_sw = per_joint_rows(adaptive["v_sw"], n, 2, "v_sw")
    index = _subsample(reference)
    bounds = inertia_bounds(robot, reference.q[index], payload_range, armature)
    report = GainReport(dt, _payload_range(payload_range))

    if "adaptive" in laws:
        face = (THETA_FD_FACE * D_FM if theta_FD_max is None
                else per_joint(theta_FD_max, n, "theta_FD_max"))
        report.loops += _check_default_law(robot, reference, names, bounds, Lam, K, Phi,
                                           D_FM, Gamma_FD, Gamma_FS, v_sw, adaptive, face,
                                           T, dt, delay)
    if "pid" in laws:
        report.loops += _pid_loops(names, bounds, Kp, Ki, Kd, dt, delay)
    for law in [law for law in ("model_based", "friction_feedforward") if law in laws]:
        report.loops += _model_based_loops(law, names, bounds, K, Lam, dt, delay)
    if "adaptive_paper" in laws:
        report.loops += _check_paper_law(robot, reference, names, bounds, Lam, K, Phi, D_FM,
                                         Gamma_FD, Gamma_FS, v_sw, adaptive, T, dt, delay)
    return report


def _pid_loops(names, bounds: InertiaBounds, Kp, Ki, Kd, dt, delay) -> list[LoopMargin]:
    """The PID's joint loops, each at its worst inertia."""
    loops = []
    for i, joint in enumerate(names):
        hs = np.geomspace(bounds.h_min[i], bounds.h_max[i], 5)
        margin, radius, h = _worst_margin(hs, Kp[i], Kd[i], dt, Ki[i], delay)
        loops.append(LoopMargin("pid", joint, "Kp/Ki/Kd", margin, radius, f"at h = {h:.4g}"))
    return loops


def _model_based_loops(law, names, bounds: InertiaBounds, K, Lam, dt, delay) -> list[LoopMargin]:
    """tau = H^ ar - K_S S: the model's H^ Lambda e' is velocity feedback too. The friction
    feedforward's tau_FS(q_d') is a function of time only: the same loop (docs/method.md §7.1)."""
    loops = []
    for i, joint in enumerate(names):
        hs = np.geomspace(bounds.h_min[i], bounds.h_max[i], 5)
        r = _worst_sliding(hs, bounds.model_min[i], bounds.model_min[i], K[i], Lam[i], dt, delay)
        loops.append(LoopMargin(law, joint, "K_S", r[0], r[1], f"at h = {r[2]:.4g}"))
    return loops


def _check_paper_law(robot, reference, names, bounds, Lam, K, Phi, D_FM, Gamma_FD, Gamma_FS,
                     v_sw, adaptive, T, dt, delay) -> list[LoopMargin]:
    """The paper's law (18): the sliding loop with the boundary layer's slope, theta_FD
    grown as (18) lets it over the run, the model's h^ anywhere up to the loaded arm's; then
    its adaptation loops, linearised about the true parameters: there the model's inertia
    h^ is the plant's h."""
    loops = []
    v_max = np.abs(reference.v).max(axis=0)
    for i, joint in enumerate(names):
        hs = np.geomspace(bounds.h_min[i], bounds.h_max[i], 5)
        theta_FD = Gamma_FD[i, 0] * Phi[i] * T + Gamma_FD[i, 1] * v_max[i] ** 2 * Phi[i] * T
        for gain, extra in (("D_FM/Phi", D_FM[i] / Phi[i]),
                            ("Gamma_FD", (D_FM[i] + theta_FD) / Phi[i])):
            r = _worst_sliding(hs, bounds.model_min[i], bounds.model_max[i], K[i] + extra,
                               Lam[i], dt, delay)
            detail = f"K_S + {extra:.4g} inside the boundary layer, at h = {r[2]:.4g}"
            if gain == "Gamma_FD":
                detail += f"; theta_FD may reach {theta_FD:.4g} over {T:g} s"
            loops.append(LoopMargin("adaptive_paper", joint, gain, r[0], r[1], detail))
    # The sliding gains at the layer's full slope.
    k_total = K + D_FM / Phi
    loops += _adaptation_loops("adaptive_paper", robot, reference, names, bounds, k_total, Lam,
                               adaptive, Gamma_FS, v_sw, dt, model_feedback=True)
    return loops


def _adaptation_loops(controller, robot, reference, names, bounds: InertiaBounds, k_total, Lam,
                      adaptive, Gamma_FS, v_sw, dt, model_feedback: bool) -> list[LoopMargin]:
    """The adaptation loops of m and I (all joints, one estimate) and of each joint's
    theta_FS, with the regressor frozen at samples of the reference, at the smallest and
    the largest inertia. The joint loops' position gain is k_total Lambda, their velocity
    gain k_total, plus h Lambda with model_feedback (the model's h^ Lambda e' at h^ = h)."""
    def velocity_gain(h, i=slice(None)):
        return k_total[i] + h * Lam[i] if model_feedback else k_total[i]

    loops = []
    Kp_eff = k_total * Lam
    adapt_index = _subsample(reference, 16)
    # Every (sample k, inertia h) in the order k, then h_min before h_max: the worst is the
    # first of the smallest margins in that order.
    samples = np.repeat(adapt_index, 2)
    for name, gamma, which in (("gamma_m", float(adaptive["gamma_m"]), 1),
                               ("gamma_I", float(adaptive["gamma_I"]), 2)):
        if gamma <= 0:
            continue
        Y = np.array([robot.regressors(reference.q[k], reference.v[k], reference.v[k],
                                       reference.a[k])[which] for k in adapt_index])
        h = np.tile(np.stack([bounds.h_min, bounds.h_max]), (len(adapt_index), 1))
        Kd = np.array([velocity_gain(row) for row in h])
        worst = _worst_adaptation(h, Kp_eff, Kd, Lam, np.repeat(Y, 2, axis=0),
                                  np.full(len(h), gamma), dt)
        if worst is not None:
            w, margin, radius = worst
            loops.append(LoopMargin(controller, "all", name, margin, radius,
                                    f"at t = {reference.t[samples[w]]:.3g} s"))
    for i, joint in enumerate(names):
        # the rate of theta_FS along xi (docs/method.md (18)); a sample where it is 0 is left out
        rates = np.array([float(Gamma_FS[i] @ np.asarray(xi_FS(reference.v[k, i],
                                                               tuple(v_sw[i]))) ** 2)
                          for k in adapt_index])
        moving = np.repeat(rates > 0, 2)
        if not moving.any():
            continue
        h = np.tile([[bounds.h_min[i]], [bounds.h_max[i]]], (len(adapt_index), 1))[moving]
        Kd = np.array([[velocity_gain(row[0], i)] for row in h])
        worst = _worst_adaptation(h, [Kp_eff[i]], Kd, [Lam[i]], np.ones_like(h),
                                  np.repeat(rates, 2)[moving], dt)
        if worst is not None:
            w, margin, radius = worst
            loops.append(LoopMargin(controller, joint, "Gamma_FS", margin, radius,
                                    f"at t = {reference.t[samples[moving][w]]:.3g} s"))
    return loops


def check_scenario(scenario, payload_scale: float = 2.0, delay=False,
                   controllers=None) -> GainReport:
    """The gains check of the registered controllers (apfc.controllers.registry; None: every one) on a
    scenario, payload anywhere in [0, payload_scale x nominal]. The scenario's robot
    carries its armature (rotor inertia) in its model already."""
    from apfc.controllers import registry
    if not (math.isfinite(payload_scale) and payload_scale >= 0):
        raise GainsError(f"payload scale must be finite and >= 0, got {payload_scale}")
    rated_mass, rated_inertia = scenario.payload.rated
    report = GainReport(scenario.timing.control_period,
                        _payload_range((payload_scale * rated_mass, payload_scale * rated_inertia)))
    for name in registry.names() if controllers is None else controllers:
        entry = registry.get(name)
        if entry.check is None:
            continue
        try:
            part = entry.check(scenario, payload_scale, delay)
        except LawFieldError:
            if controllers is not None:
                raise
            continue  # a table for another law: this law cannot run on it at all
        loops = part.loops if isinstance(part, GainReport) else list(part)
        # a law checked with another's loops (adaptive_robust: the paper's) is named as itself
        report.loops += [LoopMargin(name, lp.joint, lp.gain, lp.margin, lp.radius, lp.detail)
                         for lp in loops]
    return report


def check_scenario_law(scenario, law: str, payload_scale: float = 2.0, delay=False) -> GainReport:
    """check() of one law of LAWS on a scenario's gains (a registry entry's gains check)."""
    if not (math.isfinite(payload_scale) and payload_scale >= 0):
        raise GainsError(f"payload scale must be finite and >= 0, got {payload_scale}")
    c = scenario.controllers
    a = c.adaptive
    theta_FD_max = None
    if law == "adaptive":
        from apfc.controllers.variants import default_modifications

        bounds = default_modifications(scenario)["theta_FD_bounds"]
        if bounds is not None:
            theta_FD_max = per_joint_rows(bounds[1], scenario.robot_model().nv, 2,
                                          "theta_FD_bounds").max(axis=1)
    rated_mass, rated_inertia = scenario.payload.rated
    return check(scenario.robot_model(), scenario.reference_samples(),
                 scenario.timing.control_period,
                 (payload_scale * rated_mass, payload_scale * rated_inertia),
                 c.Lambda, c.K_S, {"Kp": c.pid.Kp, "Ki": c.pid.Ki, "Kd": c.pid.Kd},
                 {"Phi": a.Phi, "D_FM": a.D_FM, "gamma_m": a.gamma_m, "gamma_I": a.gamma_I,
                  "Gamma_FS": a.Gamma_FS, "Gamma_FD": a.Gamma_FD, "v_sw": a.v_sw},
                 duration=scenario.timing.duration, delay=delay, laws=(law,),
                 theta_FD_max=theta_FD_max)


def _check_default_law(robot, reference, names, bounds, Lam, K, Phi, D_FM, Gamma_FD, Gamma_FS,
                       v_sw, adaptive, theta_FD_max, T, dt, delay) -> list[LoopMargin]:
    """The default law's loops (docs/method.md §9.6, "The gains check").

    With the desired regressor, tau = Y(q_d, q_d', q_d'') x^ - K_S S - (theta^_FD + D_FM)
    sat(S/Phi): no term of the model depends on e, so the joint loop is K_S S alone, plus
    the layer's slope (D_FM + theta^_FD)/Phi with theta^_FD at most its box's upper face
    (theta_FD_max) or what (18) lets it grow over the run, whichever is less. The
    least-squares gain P(t) stays at or below P(0) = diag(gamma_m, gamma_I, Gamma_FS)
    (bounded-gain forgetting relaxes it toward P(0), docs/method.md §9.5), so the adaptation
    loops at P(0), with the regressor frozen at samples of the reference, bound the
    least-squares ones; the implicit composite step is left out (it adds the prediction
    error's damping, unconditionally stable)."""
    loops = []
    v_max = np.abs(reference.v).max(axis=0)
    for i, joint in enumerate(names):
        hs = np.geomspace(bounds.h_min[i], bounds.h_max[i], 5)
        grown = Gamma_FD[i, 0] * Phi[i] * T + Gamma_FD[i, 1] * v_max[i] ** 2 * Phi[i] * T
        theta_FD = min(grown, float(theta_FD_max[i]))
        for gain, extra in (("D_FM/Phi", D_FM[i] / Phi[i]),
                            ("Gamma_FD", (D_FM[i] + theta_FD) / Phi[i])):
            r = _worst_sliding(hs, 0.0, 0.0, K[i] + extra, Lam[i], dt, delay)
            detail = f"K_S + {extra:.4g} inside the boundary layer, at h = {r[2]:.4g}"
            if gain == "Gamma_FD":
                detail += f"; theta_FD at most {theta_FD:.4g} (its face or its growth)"
            loops.append(LoopMargin("adaptive", joint, gain, r[0], r[1], detail))
    k_total = K + D_FM / Phi
    loops += _adaptation_loops("adaptive", robot, reference, names, bounds, k_total, Lam,
                               adaptive, Gamma_FS, v_sw, dt, model_feedback=False)
    return loops


# -- suggested gains -----------------------------------------------------------------------
BANDWIDTH = 40.0  # rad/s: K_S / h, the shipped scenarios' sliding-loop bandwidth
LAMBDA = 25.0  # rad/s: the shipped scenarios' error bandwidth
LAMBDA_MIN = 0.5  # rad/s: below this a joint's error would barely settle within a run
LAMBDA_DT = 0.1  # Lambda dt at most: the error pole well inside the sampling rate
INTEGRAL_TIME = 0.2  # s: the PID's K_I = K_P / T_i (the shipped scenarios' best T_i)
ADAPTATION_RATE = 60.0  # 1/s: the shipped scenarios' payload adaptation rate
# Gamma_FS = K_S / INTEGRAL_TIME: the friction estimate integrates the error as fast as the
# PID's integral. At low speed (mu1 = 1) theta_FS's a1 entry moves by -Gamma_FS S dt with
# S = e' + Lambda e (docs/method.md §6, (18)), an integral action Gamma_FS Lambda on e; the
# PID's is K_I = K_S Lambda / INTEGRAL_TIME (§7's fair baseline shares K_P and K_D). The
# shipped scenarios' 1/s x K_S is 5x slower: on apfc init's Kinova and UR3 that alone put
# the adaptive law above the PID (docs/own-robot.md, apfc.studies.own_robot_ablation).
FRICTION_RATE = 1.0 / INTEGRAL_TIME  # 1/s


@dataclass
class SuggestedGains:
    """Every gain of a scenario's [controllers], with why each has its value."""

    Lambda: np.ndarray
    K_S: np.ndarray
    Kp: np.ndarray
    Ki: np.ndarray
    Kd: np.ndarray
    integral_limit: np.ndarray
    Phi: np.ndarray
    D_FM: np.ndarray
    gamma_m: float
    gamma_I: float
    Gamma_FS: np.ndarray
    Gamma_FD: np.ndarray  # (nv, 2)
    v_sw: float
    notes: dict[str, str]
    report: GainReport | None = None

    def controllers(self) -> dict:
        """The [controllers] table of a scenario."""
        def vec(x):
            return [float(f"{v:.4g}") for v in np.atleast_1d(x)]
        return {
            "Lambda": vec(self.Lambda), "K_S": vec(self.K_S),
            "pid": {"Kp": vec(self.Kp), "Ki": vec(self.Ki), "Kd": vec(self.Kd),
                    "integral_limit": vec(self.integral_limit)},
            "adaptive": {"Phi": vec(self.Phi), "D_FM": vec(self.D_FM),
                         "gamma_m": float(f"{self.gamma_m:.4g}"),
                         "gamma_I": float(f"{self.gamma_I:.4g}"),
                         "Gamma_FS": vec(self.Gamma_FS),
                         "Gamma_FD": [vec(row) for row in self.Gamma_FD],
                         "v_sw": self.v_sw},
        }


def _largest_safe_K(h_min, model_h, Lam, dt, delay) -> np.ndarray:
    """Per joint (arrays h_min, model_h, Lam), the largest K_S whose worst adaptive loop
    (K_S + slopes 2 K_S, docs/method.md §9: D_FM/Phi = K_S/2 and theta_FD up to D_FM)
    keeps REQUIRED_MARGIN at h_min: a doubling, then 50 bisections, all joints at once."""
    h_min, model_h, Lam = (np.atleast_1d(np.asarray(x, dtype=float)) for x in (h_min, model_h, Lam))

    def safe(K):
        k = 2.0 * K
        return _margins(h_min, k * Lam, k + model_h * Lam, dt, 0.0, delay) >= REQUIRED_MARGIN
    lo, hi = np.zeros(len(h_min)), np.ones(len(h_min))
    doubling = np.ones(len(h_min), dtype=bool)
    while doubling.any():
        doubling &= safe(np.where(doubling, hi, 1.0)) & (hi < 1e9)
        lo, hi = np.where(doubling, hi, lo), np.where(doubling, hi * 2, hi)
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        below = safe(mid)
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    return lo


@dataclass(frozen=True)
class _ErrorBandwidth:
    """Lambda per joint: `value` for every joint, lowered on the joints in `lowered`."""

    value: float  # min(LAMBDA, LAMBDA_DT / dt)
    per_joint: np.ndarray
    lowered: list[str]  # "joint to Lambda", for the note


@dataclass(frozen=True)
class _SlidingGain:
    """K_S per joint, and the joints where the sampled loop capped it."""

    per_joint: np.ndarray
    capped: list[str]  # "joint to K (bandwidths)", for the note


@_one_blas_thread
def suggest(robot, control_period, payload_range, reference, friction_bound,
            effort_limit, armature=0.0, duration=None, v_sw=0.05, delay=False,
            law: str = "adaptive") -> SuggestedGains:
    """Gains for `robot` at `control_period` that are safe for a payload anywhere in
    payload_range = (m_max, I_max), along `reference` (an apfc.trajectory.Reference).

    law: the adaptive law the payload rates are for. "adaptive" (the default law, §9.6):
    the box holds m^ in [0, 2 m] and I^ in [0, 2 I], so the rates are not capped by the
    drift rule below; "adaptive_paper": capped (the paper's law has no box). Either way
    every sampled adaptation loop of both laws keeps the margin.

    friction_bound: per joint, a bound of the friction model's error (about the static
    friction Fs): D_FM. effort_limit: per joint, the PID's integral limit.
    Raises ValueError when the control period is too long for any safe gain."""
    n, dt = robot.nv, float(control_period)
    if not (math.isfinite(dt) and dt > 0):
        raise GainsError(f"control period must be > 0, got {control_period}")
    names = robot.joint_names
    T = float(duration if duration is not None else reference.t[-1] - reference.t[0])
    D_FM = per_joint(friction_bound, n, "friction_bound")
    if (D_FM <= 0).any() or not np.isfinite(D_FM).all():
        raise GainsError("friction_bound must be finite and > 0 for every joint")
    index = _subsample(reference)
    bounds = inertia_bounds(robot, reference.q[index], payload_range, armature)

    Lam = _error_bandwidth(bounds, names, dt, T, delay)
    K_S = _sliding_gain(bounds, names, Lam.per_joint, dt, delay)
    Phi = 2.0 * D_FM / K_S.per_joint
    Gamma_FD = _theta_FD_rates(D_FM, Phi, np.abs(reference.v).max(axis=0), T)
    Kp, Ki, Kd = _pid_gains(bounds, K_S.per_joint, Lam.per_joint, dt, delay)
    if law not in ("adaptive", "adaptive_paper"):
        raise GainsError(f"suggest: law must be 'adaptive' or 'adaptive_paper', got {law!r}")
    gamma_m, gamma_I = _payload_rates(robot, reference, index, K_S.per_joint, Phi,
                                      payload_range, T, law)
    Gamma_FS = FRICTION_RATE * K_S.per_joint  # = the PID's K_I / Lambda before K_I's halving
    gains = SuggestedGains(Lam.per_joint, K_S.per_joint, Kp, Ki, Kd,
                           per_joint(effort_limit, n, "effort_limit"), Phi, D_FM, gamma_m,
                           gamma_I, Gamma_FS, Gamma_FD, v_sw, _suggestion_notes(Lam, K_S, T, law))
    gains.report = _halve_adaptation_until_safe(robot, reference, dt, payload_range, gains,
                                                armature, T, delay)
    if gains.report.unsafe:
        worst = min(gains.report.unsafe, key=lambda lp: lp.margin)
        raise GainsError(f"no safe gains at control period {dt:g} s: {worst.controller} "
                         f"{worst.joint} {worst.gain} has margin {worst.margin:.3g}")
    return gains


def _error_bandwidth(bounds: InertiaBounds, names, dt, T, delay) -> _ErrorBandwidth:
    """Lambda: the error pole; it must be well inside the sampling rate, and fast enough
    that the error settles within a tenth of the run. Per joint, it is lowered (x0.8 steps)
    where the model's h^ Lambda e' term alone, h^ at the top of the payload range and the
    plant at its smallest inertia, would leave less than the margin (a light wrist without
    rotor inertia), down to LAMBDA_MIN."""
    Lam_value = min(LAMBDA, LAMBDA_DT / dt)
    Lam_needed = 10.0 / T
    if Lam_value < Lam_needed:
        raise GainsError(
            f"control period {dt:g} s is too long for any safe gain: a sampled loop needs "
            f"Lambda <= {LAMBDA_DT:g}/dt = {Lam_value:.3g} rad/s, but tracking a {T:g} s "
            f"reference needs Lambda >= 10/T = {Lam_needed:.3g} rad/s; use a control period "
            f"<= {LAMBDA_DT * T / 10:.3g} s")
    Lam = np.full(len(names), Lam_value)
    lowered = []
    # Per joint, Lambda x 0.8 until some K_S is safe (all joints at once; a joint that
    # reaches LAMBDA_MIN stops, and the first such joint is the one reported).
    lowering = np.ones(len(names), dtype=bool)
    failed = np.zeros(len(names), dtype=bool)
    while lowering.any():
        lowering &= _largest_safe_K(bounds.h_min, bounds.model_max, Lam, dt, delay) <= 0.0
        Lam[lowering] *= 0.8
        failed |= lowering & (Lam < LAMBDA_MIN)
        lowering &= ~failed
    for i in range(len(names)):
        if failed[i]:
            raise GainsError(
                f"no safe gain for joint {names[i]} at control period {dt:g} s: its "
                f"inertia goes from {bounds.h_min[i]:.3g} (no payload) to "
                f"{bounds.h_max[i]:.3g} kg m^2, and even Lambda = {LAMBDA_MIN:g} rad/s "
                "is unstable; shorten the control period or give the rotor inertia "
                "(armature)")
        if Lam[i] < Lam_value:
            lowered.append(f"{names[i]} to {Lam[i]:.3g}")
    return _ErrorBandwidth(Lam_value, Lam, lowered)


def _sliding_gain(bounds: InertiaBounds, names, Lam, dt, delay) -> _SlidingGain:
    """K_S: BANDWIDTH x the mean inertia, capped by the sampled loop at the smallest inertia."""
    K_S = BANDWIDTH * bounds.h_mean
    capped = []
    K_maxes = _largest_safe_K(bounds.h_min, bounds.model_max, Lam, dt, delay)
    for i in range(len(names)):
        K_max = float(K_maxes[i])
        if K_max / bounds.h_min[i] < Lam[i]:
            raise GainsError(
                f"control period {dt:g} s is too long for joint {names[i]}: the largest safe "
                f"K_S ({K_max:.3g}) gives a sliding-loop bandwidth K_S/h of "
                f"{K_max / bounds.h_min[i]:.3g} rad/s even at its smallest inertia, below "
                f"Lambda = {Lam[i]:.3g} rad/s; shorten the control period")
        K_max *= 0.97  # inside the bisection's tolerance of the margin
        if K_S[i] > K_max:
            K_S[i] = K_max
            capped.append(f"{names[i]} to {K_max:.3g} ({K_max / bounds.h_max[i]:.3g}-"
                          f"{K_max / bounds.h_min[i]:.3g} rad/s)")
    return _SlidingGain(K_S, capped)


def _theta_FD_rates(D_FM, Phi, v_peak, T) -> np.ndarray:
    """Gamma_FD (nv, 2): theta_FD grows by Gamma_FD |S| dt (docs/method.md (18)); with
    |S| <= Phi over the run it adds at most Gamma_FD Phi T: allow it D_FM (half from each
    entry), so the layer's slope stays <= K_S."""
    v_max = np.maximum(v_peak, 1e-3)
    return np.stack([D_FM / (2 * Phi * T), D_FM / (2 * Phi * T * v_max**2)], axis=1)


def _pid_gains(bounds: InertiaBounds, K_S, Lam, dt, delay) -> tuple[np.ndarray, ...]:
    """(Kp, Ki, Kd): K_P = K_S Lambda, K_D = K_S, K_I = K_P / T_i (the shipped rule), K_I
    halved until the sampled PID loop keeps its margin."""
    Kp, Kd = K_S * Lam, K_S.copy()
    Ki = Kp / INTEGRAL_TIME
    for i in range(len(K_S)):
        hs = np.geomspace(bounds.h_min[i], bounds.h_max[i], 5)
        for _ in range(40):
            if _worst_margin(hs, Kp[i], Kd[i], dt, Ki[i], delay)[0] >= REQUIRED_MARGIN:
                break
            Ki[i] *= 0.5
            if Ki[i] < 1e-6 * Kp[i]:
                Ki[i] = 0.0
    return Kp, Ki, Kd


def _payload_rates(robot, reference, index, K_S, Phi, payload_range, T,
                   law) -> tuple[float, float]:
    """(gamma_m, gamma_I): the payload adaptation rate ADAPTATION_RATE; for the paper's law
    at most what keeps the estimate's drift within half the payload range if |S| stayed at
    Phi for the whole run: dm^ <= gamma_m T mean(sum_i Phi_i |Y_m,i|). An estimate far above
    the truth puts h^ Lambda e' beyond the range checked (a wrist stuck in static friction
    lets S and I^ grow until it breaks away); the default law's box bounds the drift."""
    Y_m = np.array([robot.regressors(reference.q[k], reference.v[k], reference.v[k],
                                     reference.a[k]).Y_m for k in index])
    Y_I = np.array([robot.regressors(reference.q[k], reference.v[k], reference.v[k],
                                     reference.a[k]).Y_I for k in index])
    gamma_m = ADAPTATION_RATE / max(np.mean(np.sum(Y_m**2 / K_S, axis=1)), 1e-12)
    gamma_I = ADAPTATION_RATE / max(np.mean(np.sum(Y_I**2 / K_S, axis=1)), 1e-12)
    m_max, I_max = _payload_range(payload_range)
    Phi_Y_m = np.mean(np.abs(Y_m) @ Phi)
    Phi_Y_I = np.mean(np.abs(Y_I) @ Phi)
    if law == "adaptive_paper":
        gamma_m = min(gamma_m, m_max / (REQUIRED_MARGIN * T * max(Phi_Y_m, 1e-12)))
        gamma_I = min(gamma_I, I_max / (REQUIRED_MARGIN * T * max(Phi_Y_I, 1e-12)))
    return gamma_m, gamma_I


def _halve_adaptation_until_safe(robot, reference, dt, payload_range, gains: SuggestedGains,
                                 armature, T, delay) -> GainReport:
    """Halve gamma_m, gamma_I and each joint's Gamma_FS (in `gains`) while its sampled
    adaptation loop lacks the margin (up to 30 times); the last check's report."""
    names = robot.joint_names
    for _ in range(30):
        report = _check_suggested(robot, reference, dt, payload_range, gains, armature, T, delay)
        low = [lp for lp in report.unsafe if lp.gain in ("gamma_m", "gamma_I", "Gamma_FS")]
        if not low:
            break
        for loop in low:
            if loop.gain.startswith("gamma_m"):
                gains.gamma_m *= 0.5
            elif loop.gain.startswith("gamma_I"):
                gains.gamma_I *= 0.5
            else:
                gains.Gamma_FS[names.index(loop.joint)] *= 0.5
    return report


def _suggestion_notes(Lam: _ErrorBandwidth, K_S: _SlidingGain, T: float, law: str) -> dict:
    """Why each gain has its value: the notes `apfc init` writes beside them."""
    notes = {}
    notes["Lambda"] = (f"{Lam.value:.3g} rad/s = min({LAMBDA:g}, {LAMBDA_DT:g}/dt): the "
                       "shipped scenarios' error bandwidth, kept well inside the sampling rate"
                       + (f"; lowered where the model's h^ Lambda e' term would cost the "
                          f"margin: "
                          f"{', '.join(Lam.lowered)}" if Lam.lowered else ""))
    notes["K_S"] = (f"{BANDWIDTH:g} rad/s x the joint's mean inertia H_ii along the reference "
                    "(payload at mid-range, rotor inertia included), capped so that K_S with "
                    "the boundary layer's slopes (2 K_S in all) keeps a gain margin of "
                    f"{REQUIRED_MARGIN:g} at the smallest inertia"
                    + (f"; capped: {', '.join(K_S.capped)}" if K_S.capped else ""))
    notes["D_FM"] = "the friction model's error bound: about the static friction Fs"
    notes["Phi"] = ("2 D_FM / K_S: inside the layer the switching term adds at most K_S/2 "
                    "of feedback")
    notes["Gamma_FD"] = (f"theta_FD only grows, by Gamma_FD |S| dt; with |S| <= Phi over the "
                         f"run of {T:g} s it may add D_FM: (D_FM/(2 Phi T), "
                         "D_FM/(2 Phi T v_max^2)), so the layer's slope stays <= K_S")
    notes["pid"] = (f"K_P = K_S Lambda, K_D = K_S, K_I = K_P / {INTEGRAL_TIME:g} s (halved "
                    "where the sampled PID loop would lose its margin); integral limit = the "
                    "joint's effort limit")
    notes["adaptation"] = (f"gamma_m, gamma_I: a payload adaptation rate of {ADAPTATION_RATE:g}/s "
                           "(gamma x the mean of sum_i Y_i^2 / K_S,i along the reference)"
                           + ("" if law == "adaptive" else
                              ", at most what keeps the estimate's drift within half the payload "
                              "range were |S| = Phi over the whole run (gamma T mean(sum_i Phi_i "
                              "|Y_i|))")
                           + ("; for the default law they are also P(0) of its least-squares "
                              "gain, and its box (m^ in [0, 2 m], I^ in [0, 2 I]) bounds the drift "
                              "that the paper's law needed a cap for (docs/method.md §9.6)"
                              if law == "adaptive" else "") + "; "
                           f"Gamma_FS = K_S / {INTEGRAL_TIME:g} s, so that the friction estimate "
                           "integrates the error as fast as the PID's integral (its a1 entry "
                           "moves by Gamma_FS S dt, S = e' + Lambda e: an integral action "
                           "Gamma_FS Lambda = K_S Lambda / T_i = K_I; 1/s x K_S left the "
                           "adaptive law behind the PID on light wrists); each halved while its "
                           "sampled adaptation loop lacks the margin")
    return notes


def _check_suggested(robot, reference, dt, payload_range, g, armature, T, delay) -> GainReport:
    return check(robot, reference, dt, payload_range, g.Lambda, g.K_S,
                 {"Kp": g.Kp, "Ki": g.Ki, "Kd": g.Kd},
                 {"Phi": g.Phi, "D_FM": g.D_FM, "gamma_m": g.gamma_m, "gamma_I": g.gamma_I,
                  "Gamma_FS": g.Gamma_FS, "Gamma_FD": g.Gamma_FD, "v_sw": g.v_sw},
                 armature=armature, duration=T, delay=delay)
