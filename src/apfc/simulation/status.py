"""A finished run's status: "ok", or it kept running but lost tracking, or its estimates ran
away (docs/method.md §8, "A run's status"). A run that diverged (a speed beyond
simulation.RUNAWAY_SPEED, or estimates gone non-finite) is "diverged" and never reaches
this rule.

- "tracking_lost": some joint's mean |e_i| (E_A,i over the run, or over its worst window
  on a soak) exceeds TRACKING_FACTOR x Phi_i / Lambda_i. Phi_i / Lambda_i is the error
  bound of the boundary layer (|S_i| <= Phi_i gives |e_i| <= Phi_i / Lambda_i once e has
  settled, docs/method.md §6); ten times it on the mean is no longer tracking. The same
  bound judges every controller of a scenario: they share Lambda (§7's fair comparison).
- "estimates_runaway": an estimate left its physical range by ESTIMATE_FACTOR: |m^| >
  ESTIMATE_FACTOR x RATED m, |I^| > ESTIMATE_FACTOR x RATED I (RATED = the arm's rated
  load, apfc.controllers.variants.RATED_LOAD_FACTOR x the scenario's payload), theta^_FD > ESTIMATE_FACTOR
  x D_FM, |theta^_FS| > ESTIMATE_FACTOR x 4 D_FM / v_sw (the faces of the default law's
  box, apfc.controllers.variants). A group whose bound is zero (no payload, no D_FM) is not judged.

tracking_lost is reported before estimates_runaway: the error is what the user sees.
"""

from __future__ import annotations

import numpy as np

from apfc.controllers import per_joint, per_joint_rows

TRACKING_FACTOR = 10.0
ESTIMATE_FACTOR = 10.0
STATUSES = ("ok", "tracking_lost", "estimates_runaway")


def tracking_bound(scenario) -> np.ndarray:
    """Phi_i / Lambda_i per joint (rad or m)."""
    n = scenario.robot_model().nv
    gains = scenario.controllers
    return per_joint(gains.adaptive.Phi, n, "Phi") / per_joint(gains.Lambda, n, "Lambda")


def estimate_bounds(scenario) -> dict[str, float]:
    """The physical range of each estimate group: m, I, theta_FS (largest |entry|),
    theta_FD (largest entry)."""
    from apfc.controllers.variants import RATED_LOAD_FACTOR

    n = scenario.robot_model().nv
    a = scenario.controllers.adaptive
    D_FM = per_joint(a.D_FM, n, "D_FM")
    v_sw = per_joint_rows(a.v_sw, n, 2, "v_sw").min(axis=1)
    rated_mass, rated_inertia = scenario.payload.rated
    return {"m": RATED_LOAD_FACTOR * rated_mass, "I": RATED_LOAD_FACTOR * rated_inertia,
            "theta_FS": float(np.max(4 * D_FM / v_sw)), "theta_FD": float(np.max(D_FM))}


def run_status(scenario, per_joint_error, largest: dict | None = None) -> tuple[str, str]:
    """(status, why) of a finished run. per_joint_error: each joint's mean |e_i| (the
    worst window's on a soak); largest: the largest |estimate| per group (m, I, theta_FS,
    theta_FD), or None for a law without estimates."""
    bound = tracking_bound(scenario)
    error = np.asarray(per_joint_error, dtype=float)
    names = scenario.robot_model().joint_names
    over = error > TRACKING_FACTOR * bound
    if over.any():
        i = int(np.argmax(error / bound))
        return "tracking_lost", (f"{names[i]}: mean |e| {error[i]:.3g} > {TRACKING_FACTOR:g} "
                                 f"Phi/Lambda = {TRACKING_FACTOR * bound[i]:.3g}")
    if largest:
        for group, limit in estimate_bounds(scenario).items():
            value = largest.get(group)
            if value is not None and limit > 0 and abs(value) > ESTIMATE_FACTOR * limit:
                return "estimates_runaway", (f"|{group}^| reached {abs(value):.3g} > "
                                             f"{ESTIMATE_FACTOR:g} x {limit:.3g}")
    return "ok", ""


def largest_estimates(estimates: np.ndarray, n: int) -> dict[str, float] | None:
    """The largest |estimate| per group over a run's logged estimates (samples x (2 + 10 n))."""
    estimates = np.asarray(estimates)
    if estimates.ndim != 2 or estimates.shape[1] == 0 or estimates.shape[0] == 0:
        return None
    return estimate_groups(np.abs(estimates).max(axis=0), n)


def estimate_groups(big: np.ndarray, n: int) -> dict[str, float] | None:
    """The largest |estimate| per group from the largest |entry| of each estimate (2 + 10 n;
    e.g. the core's RunStatistics.largest_estimate); None for a law without estimates."""
    big = np.asarray(big)
    if big.size == 0:
        return None
    return {"m": float(big[0]), "I": float(big[1]), "theta_FS": float(big[2:2 + 8 * n].max()),
            "theta_FD": float(big[2 + 8 * n:].max())}
