"""What `apfc identify` writes: identified.toml, the JSON, the figure.

identified.toml holds a `[payload]` table and one `[[friction]]` table per joint in the
scenario's own format (docs/method.md §2: Fc, Fs, vs, Fv as [positive, negative], sigma0,
sigma1, v_max), so that they can be pasted into a scenario, and an `[identification]`
table with what a scenario does not carry: the standard errors, which values were
identified, the paper's two-line model of the fitted curve (theta_FS initial values and
v_sw, docs/method.md §3, (8)-(11)) and the fit's residuals. `apfc init --friction` reads
it whole.
"""

from __future__ import annotations

import math

import numpy as np

from apfc.friction import LuGre, PiecewiseLinearFriction
from apfc.identify.stribeck import NAMES

# Priors for what a log without a pre-sliding segment cannot give (kept from the scenario
# when it has friction; otherwise the apfc init class rule: break-away at 0.2 mrad).
BREAKAWAY = 2e-4
PRESLIDING_COUNTS = 10  # encoder counts over the pre-sliding range for sigma0 to be seen


def _round(x, digits=6):
    return float(f"{x:.{digits}g}") if math.isfinite(x) else x


def prior_sigmas(scenario, names, Fs) -> list[tuple[float, float]]:
    """Per joint, the (sigma0, sigma1) a log without a pre-sliding segment keeps: the
    scenario's, or without one apfc init's class rule (break-away at BREAKAWAY)."""
    prior = {f.joint: f for f in scenario.friction}
    out = []
    for name, fs in zip(names, Fs):
        if name in prior:
            out.append((float(prior[name].sigma0), float(prior[name].sigma1)))
        else:
            sigma0 = float(fs) / BREAKAWAY
            out.append((sigma0, 2 * math.sqrt(sigma0 * 0.01)))
    return out


def _apply_presliding(table, fit) -> None:
    """sigma0 and sigma1 of a pre-sliding fit into a [[friction]] table, each where it is
    identified (apfc.identify.presliding); the prior stays otherwise."""
    if fit is None or isinstance(fit, str):
        return
    for key in ("sigma0", "sigma1"):
        if fit.identified.get(key):
            table[key] = _round(getattr(fit, key))


def _sigma_lists(names, fits) -> tuple[list, list]:
    """("identified", "not_identified") entries for sigma0 and sigma1: the name when it holds
    for every joint, else one "joint/name" per joint."""
    identified, missing = [], []
    for key in ("sigma0", "sigma1"):
        ok = [bool(fits and not isinstance(fits.get(n), (str, type(None)))
                   and fits[n].identified.get(key)) for n in names]
        if all(ok):
            identified.append(key)
        elif not any(ok):
            missing.append(key)
        else:
            identified += [f"{n}/{key}" for n, o in zip(names, ok) if o]
            missing += [f"{n}/{key}" for n, o in zip(names, ok) if not o]
    return identified, missing


def presliding_document(scenario, names, fits, log_duration, resolution, notes=()) -> dict:
    """identified.toml of `apfc identify --presliding-only`: the scenario's [[friction]]
    tables (its static friction, NOT identified by this log) with sigma0 and sigma1 from
    the log's pre-sliding segments where they are identified."""
    prior = {f.joint: f for f in scenario.friction}
    tables = []
    for name in names:
        f = prior[name]
        def pair(x):
            return [float(v) for v in np.broadcast_to(np.asarray(x, dtype=float), (2,))]

        table = {"joint": name, "sigma0": float(f.sigma0), "sigma1": float(f.sigma1),
                 "Fc": pair(f.Fc), "Fs": pair(f.Fs), "vs": pair(f.vs), "Fv": pair(f.Fv),
                 "v_max": pair(f.v_max)}
        _apply_presliding(table, fits.get(name))
        tables.append(table)
    identified, missing = _sigma_lists(names, fits)
    return {"friction": tables, "identification": {
        "log_duration": _round(log_duration),
        "identified": identified,
        "not_identified": missing + ["Fc", "Fs", "vs", "Fv", "mass", "inertia"],
        "not_identified_why": (
            "apfc identify --presliding-only: the static friction (Fc, Fs, vs, Fv) and the "
            "payload are the scenario's, used to fit sigma0 and sigma1 of the pre-sliding "
            "segments; `presliding` gives per joint the fit, its standard errors and why a "
            "value is not identified."),
        "presliding": presliding_rows(names, tables, resolution, fits),
        "notes": list(notes)}}


def document(ident, scenario, v_max=None, presliding_fits=None) -> dict:
    """The identified.toml tables as a dict. presliding_fits: apfc.identify.presliding's
    result per joint (a fit, or why there is none), or None."""
    prior = {f.joint: f for f in scenario.friction}
    friction_tables, two_line, errors = [], [], []
    for j, name in enumerate(ident.joint_names):
        f = ident.friction[j]
        e = ident.friction_error[j]
        Fc, Fs, vs, Fv = ([_round(f[0, k]), _round(f[1, k])] for k in range(4))
        # A direction fitted as Coulomb + viscous (vs NaN, Fs = Fc) keeps the prior's vs
        # (0.05 without one): with Fs = Fc it does not change the curve.
        prior_vs = list(np.broadcast_to(prior[name].vs, (2,))) if name in prior else [0.05] * 2
        vs = [v if math.isfinite(v) else float(p) for v, p in zip(vs, prior_vs)]
        # The LuGre model needs Fs > Fc (a Stribeck dip): a fit without one keeps a sliver.
        Fs = [max(s, c * (1 + 1e-6)) for s, c in zip(Fs, Fc)]
        peak = max(abs(p.speed) for p in ident.points if p.joint == j)
        vmax = v_max.get(name) if v_max else None
        vmax = vmax or [_round(peak), _round(peak)]
        if name in prior:
            sigma0, sigma1 = prior[name].sigma0, prior[name].sigma1
        else:
            sigma0 = max(Fs) / BREAKAWAY
            sigma1 = 2 * math.sqrt(sigma0 * 0.01)
        table = {"joint": name, "sigma0": float(sigma0), "sigma1": float(sigma1), "Fc": Fc,
                 "Fs": Fs, "vs": vs, "Fv": Fv, "v_max": [float(x) for x in np.atleast_1d(vmax)]
                 if np.ndim(vmax) else [float(vmax)] * 2}
        _apply_presliding(table, (presliding_fits or {}).get(name))
        sigma0, sigma1 = table["sigma0"], table["sigma1"]
        friction_tables.append(table)
        lugre = LuGre(sigma0, sigma1, tuple(Fv), tuple(Fc), tuple(Fs), tuple(vs))
        lines = PiecewiseLinearFriction.from_lugre(lugre, table["v_max"])
        two_line.append({"joint": name, "theta_FS": [_round(x) for x in lines.theta_FS],
                         "v_sw": [_round(x) for x in lines.v_sw]})
        errors.append({"joint": name, **{f"{k}_error": [_round(e[0, i]), _round(e[1, i])]
                                         for i, k in enumerate(NAMES)}})
    payload = {"mass": _round(ident.mass), "inertia": _round(ident.inertia)}
    identified_payload = math.isfinite(ident.mass_error)
    if not identified_payload:
        payload = {"mass": float(scenario.payload.mass), "inertia": float(scenario.payload.inertia)}
    sigma_identified, sigma_missing = _sigma_lists(ident.joint_names, presliding_fits)
    identification = {
        "log_duration": _round(ident.log_duration),
        "identified": ["Fc", "Fs", "vs", "Fv"] + sigma_identified
        + (["mass", "inertia"] if identified_payload else [])
        + (["payload_offset"] if ident.payload_offset is not None else []),
        "not_identified": sigma_missing + ([] if identified_payload else ["mass", "inertia"])
        + ([] if ident.payload_offset is not None else ["payload_offset"]),
        "not_identified_why": (
            "sigma0 and sigma1 need a pre-sliding segment (a motion of a fraction of the "
            "break-away displacement, apfc excite --presliding); where the log has none, or "
            "its motion does not determine them, the values are the scenario's prior (or "
            "apfc init's class rule); `presliding` gives, per joint, the fit and why a value "
            "is not identified, and the break-away displacement Fs/sigma0 in counts of the "
            f"log's encoder (below {PRESLIDING_COUNTS}, no log of these encoders can show "
            "it). " + ("The payload offset is fitted in `payload_offset` (m and I in "
                                "[payload] are those at the fitted offset; apfc init "
                                "--friction takes the three together)."
                                if ident.payload_offset is not None else
                                "The payload offset is taken as known (the scenario's "
                                "robot.payload_offset; `apfc identify --fit-offset` fits it).")),
        "presliding": presliding_rows(ident.joint_names, friction_tables, ident.resolution,
                                      presliding_fits),
        "mass_error": _round(ident.mass_error) if identified_payload else None,
        "inertia_error": _round(ident.inertia_error) if identified_payload else None,
        "segments": len(ident.points),
        "dynamic_rows": ident.dynamic_rows,
        "residual_rms": {k: v for k, v in ident.residual_rms.items() if v is not None},
        "friction_errors": errors,
        "two_line_model": two_line,
        "notes": ident.notes,
    }
    if ident.payload_offset is not None:
        identification["payload_offset"] = offset_table(ident.payload_offset)
    identification["mass_error"] = identification["mass_error"] if identified_payload else -1.0
    identification["inertia_error"] = identification["inertia_error"] if identified_payload else -1.0
    identification["residual_rms"]["dynamic_rows_per_joint"] = [
        x if x is not None else -1.0 for x in ident.residual_rms["dynamic_rows_per_joint"]]
    return {"payload": payload, "friction": friction_tables, "identification": identification}


def offset_table(fit) -> dict:
    """The payload fitted with its centre of mass (apfc.identify.offset): the offset in the
    payload frame (for the scenario's robot.payload_offset), m and I at it, and their
    standard errors (-1: not determined by the motion, the scenario's value kept)."""
    def error(x):
        return _round(float(x)) if math.isfinite(x) else -1.0

    return {"offset": [_round(float(x)) for x in fit.offset],
            "offset_error": [error(x) for x in fit.offset_error],
            "mass": _round(fit.mass), "mass_error": error(fit.mass_error),
            "inertia": _round(fit.inertia), "inertia_error": error(fit.inertia_error),
            "rows": fit.rows}


def presliding_rows(names, friction_tables, resolution, fits=None) -> list[dict]:
    """presliding() with, per joint, the pre-sliding fit (apfc.identify.presliding): the
    fitted sigma0, sigma1 with their standard errors, the segment, the motion's span in
    encoder counts, whether each is identified and why not (-1 for what was not fitted)."""
    class _Ident:
        pass

    ident = _Ident()
    ident.resolution = resolution
    rows = presliding(ident, friction_tables)
    for name, row in zip(names, rows):
        fit = (fits or {}).get(name)
        if fit is None or isinstance(fit, str):
            row.update({"sigma0_identified": False, "sigma1_identified": False,
                        "why": fit or "no pre-sliding fit was asked for"})
            continue
        row.update({
            "sigma0_identified": bool(fit.identified.get("sigma0")),
            "sigma1_identified": bool(fit.identified.get("sigma1")),
            "sigma0_fitted": _round(fit.sigma0), "sigma1_fitted": _round(fit.sigma1),
            "sigma0_error": _round(fit.sigma0_error) if math.isfinite(fit.sigma0_error) else -1.0,
            "sigma1_error": _round(fit.sigma1_error) if math.isfinite(fit.sigma1_error) else -1.0,
            "z0": _round(fit.z0), "segment": [_round(fit.t0), _round(fit.t1)],
            "motion_counts": _round(fit.counts, 4), "motion_span": _round(fit.displacement),
            "residual_rms": _round(fit.residual_rms), "friction_torque_rms": _round(fit.torque_rms),
            "why": fit.why or "identified"})
    return rows


def presliding(ident, friction_tables) -> list[dict]:
    """Per joint: the break-away displacement Fs/sigma0 (docs/method.md §2: the bristles'
    deflection at the break-away force, with the prior sigma0), the log's encoder count
    (apfc.identify.fit.position_resolution), how many counts the one spans, and the best relative
    resolution of sigma0 that a pre-sliding segment on this encoder could give: sigma0 is
    the slope of the friction torque over the displacement, which stays below Fs/sigma0 (a
    sweep of half of it each way keeps the bristles nearly linear), so one count of
    displacement is 2 / counts of it (docs/identification.md, "What is not identifiable")."""
    out = []
    for j, table in enumerate(friction_tables):
        displacement = max(table["Fs"]) / table["sigma0"]
        count = float(ident.resolution[j]) if ident.resolution is not None else math.nan
        counts = displacement / count if count > 0 else math.nan
        out.append({"joint": table["joint"], "breakaway_displacement": _round(displacement),
                    "encoder_count": _round(count), "counts": _round(counts, 3),
                    "sigma0_relative_resolution": _round(2 / counts, 3) if counts > 0
                    else math.inf,
                    "identifiable_with_a_presliding_segment": bool(counts >= PRESLIDING_COUNTS)})
    return out


def toml_text(doc: dict, ident, scenario_name: str) -> str:
    import tomli_w

    header = [
        f"# Identified by apfc identify from a {ident.log_duration:.4g} s log of scenario "
        f"{scenario_name!r}:",
        f"# {len(ident.points)} steady-velocity segments and {ident.dynamic_rows} dynamic rows.",
        "# [payload] and [[friction]] are in the scenario's format: paste them into a "
        "scenario,",
        "# or give this file to `apfc init --friction`. sigma0 and sigma1 are "
        + ("identified where [[identification.presliding]] says so (else priors);"
           if doc["identification"].get("presliding") and any(
               r.get("sigma0_identified") or r.get("sigma1_identified")
               for r in doc["identification"]["presliding"]) else "NOT identified (priors);"),
        "# [identification] holds the standard errors and the two-line model (theta_FS, v_sw).",
        "",
    ]
    return "\n".join(header) + tomli_w.dumps(doc)


def figure(ident, path, truth=None) -> None:
    """Per joint: the segment points (torque - payload terms, +- 2 standard errors) against
    the signed speed, the fitted Stribeck curve per direction, and the truth if given."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from apfc.identify.stribeck import torque

    n = len(ident.joint_names)
    cols = min(n, 4)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 3.0 * rows), squeeze=False)
    for j, name in enumerate(ident.joint_names):
        ax = axes[j // cols][j % cols]
        pts = [p for p in ident.points if p.joint == j]
        v = np.array([p.speed for p in pts])
        y = np.array([p.torque - ident.mass * p.y_m - ident.inertia * p.y_I for p in pts])
        err = np.array([p.error for p in pts])
        smallest = np.abs(v).min()
        for d, sign in ((0, 1), (1, -1)):
            grid = sign * np.geomspace(smallest / 3, np.abs(v).max() * 1.1, 200)
            if truth is not None:
                ax.plot(grid, truth[j].static_torque(grid), color="0.6", lw=3, alpha=0.6,
                        label="scenario" if d == 0 else None)
            ax.plot(grid, torque(grid, ident.curve(j, d)), color="C0", lw=1.5,
                    label="fitted" if d == 0 else None)
        ax.errorbar(v, y, yerr=2 * err, fmt="o", ms=3.5, color="C3", label="segments (±2 SE)")
        ax.set_xscale("symlog", linthresh=smallest / 3)
        ax.axhline(0, color="0.85", lw=0.8)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("velocity", fontsize=8)
        ax.set_ylabel("friction torque", fontsize=8)
        ax.tick_params(labelsize=7)
        if j == 0:
            ax.legend(fontsize=7)
    for k in range(n, rows * cols):
        axes[k // cols][k % cols].axis("off")
    fig.suptitle(f"Identified static friction (m = {ident.mass:.4g} ± {ident.mass_error:.2g} kg, "
                 f"I = {ident.inertia:.4g} ± {ident.inertia_error:.2g} kg m²)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
