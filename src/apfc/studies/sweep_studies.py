"""Run the sweep studies of docs/sweeps.md and write their figures and numbers.

    python -m apfc.studies.sweep_studies [--study NAME ...] [--workers N] [--resume]
                                            [--out out/sweeps] [--figures docs/img]
                                            [--json docs/sweep_studies.json]

Each study is a spec in src/apfc/studies/sweeps/; its rows go to OUT/NAME/ (Parquet, as
`apfc sweep --out` writes them; --resume completes a killed run). The figures go to
FIGURES/sweep_*.png and the numbers quoted in docs/sweeps.md to the JSON file. With
--report-only, nothing is run: the figures and JSON are made from OUT.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from apfc.sweep import plots, results
from apfc.sweep.engine import sweep
from apfc.sweep.spec import SweepSpec
from apfc.robot.units import fmt

STUDIES = Path(__file__).resolve().parent / "sweeps"
ORDERING = ("ordering_speed_payload", "ordering_friction_speed")
MONTE_CARLO = ("monte_carlo_scara", "monte_carlo_panda")
BASELINES = ("pid", "model_based")
# The studies ran the paper's law (their results in docs/sweeps.md are its).
PAPER = "adaptive_paper"
ADAPTIVE = (PAPER, "adaptive_robust")
# The paper's stated conditions (docs/method.md §8): payload about 20 % of the links' mass and
# inertia (read here as 15-25 %), friction 10-15 % of the effort, T = 2.2 s.
PAYLOAD_RATIO = (0.15, 0.25)
FRICTION_SHARE = (0.10, 0.15)


def link_mass(spec: SweepSpec) -> float:
    from apfc.scenario import Scenario

    model = Scenario.from_dict(spec.base, source=spec.source).robot_model().pinocchio_model()
    return sum(model.inertias[i].mass for i in range(1, model.njoints))


def wide(frame: pd.DataFrame, axes: list[str]) -> pd.DataFrame:
    """One row per point: E_A per controller (NaN unless ok) and the adaptive run's
    friction share."""
    values = frame.assign(E=frame["E_A"].where(frame["status"] == "ok"))
    table = values.set_index(axes + ["controller"])["E"].unstack("controller")
    share = values[values["controller"] == PAPER].set_index(axes)["friction_share"]
    return table.join(share.rename("friction_share")).reset_index()


def ordering_summary(frame: pd.DataFrame, spec: SweepSpec, mass: float) -> dict:
    axes = [a.name for a in spec.axes]
    table = wide(frame, axes)
    base_mass = spec.base["payload"]["mass"]
    if "payload_scale" in table:
        table["payload_ratio"] = table["payload_scale"] * base_mass / mass
    else:
        table["payload_ratio"] = base_mass / mass
    inside = (table["payload_ratio"].between(PAYLOAD_RATIO[0] - 1e-6, PAYLOAD_RATIO[1] + 1e-6)
              & table["friction_share"].between(*FRICTION_SHARE))
    mb_beats_pid = table["model_based"] < table["pid"]
    adaptive_beats_mb = table[PAPER] < table["model_based"]
    adaptive_beats_pid = table[PAPER] < table["pid"]
    full = mb_beats_pid & adaptive_beats_mb
    points = lambda mask: [  # noqa: E731
        {**{a: float(row[a]) for a in axes}, "payload_ratio": float(row["payload_ratio"]),
         "friction_share": float(row["friction_share"]),
         **{c: float(row[c]) for c in ("pid", "model_based", PAPER, "adaptive_robust")}}
        for _, row in table[mask].iterrows()]
    return {
        "points": int(len(table)), "inside_conditions": int(inside.sum()),
        "share_model_based_beats_pid": float(mb_beats_pid.mean()),
        "share_adaptive_beats_model_based": float(adaptive_beats_mb.mean()),
        "share_adaptive_beats_pid": float(adaptive_beats_pid.mean()),
        "share_full_paper_ordering": float(full.mean()),
        "inside": {"model_based_beats_pid": int((mb_beats_pid & inside).sum()),
                   "adaptive_beats_model_based": int((adaptive_beats_mb & inside).sum()),
                   "adaptive_beats_pid": int((adaptive_beats_pid & inside).sum()),
                   "full_paper_ordering": int((full & inside).sum())},
        "full_ordering_points": points(full),
        "full_ordering_inside_points": points(full & inside),
        "diverged_runs": int((frame["status"] != "ok").sum()),
        "ratio_ranges": {name: [float(np.nanmin(r)), float(np.nanmax(r))] for name, r in {
            "model_based/pid": table["model_based"] / table["pid"],
            "adaptive/pid": table[PAPER] / table["pid"],
            "adaptive/model_based": table[PAPER] / table["model_based"]}.items()},
    }


def monte_carlo_summary(frame: pd.DataFrame, spec: SweepSpec) -> dict:
    axes = [a.name for a in spec.axes]
    out = {"draws": int(frame[axes].drop_duplicates().shape[0]), "controllers": {}}
    for controller, rows in frame.groupby("controller", sort=False):
        ok = rows.loc[rows["status"] == "ok", "E_A"]
        out["controllers"][controller] = {
            "runs": int(len(rows)),
            "diverged_share": float((rows["status"] == "diverged").mean()),
            "error_share": float((rows["status"] == "error").mean()),
            "E_A_quantiles": {q: float(ok.quantile(float(q))) for q in ("0.1", "0.25", "0.5",
                                                                        "0.75", "0.9")}}
        failed = rows[rows["status"] != "ok"]
        out["controllers"][controller]["failed_draw_ranges"] = {
            axis: [float(failed[axis].min()), float(failed[axis].max())] if len(failed) else None
            for axis in axes if axis != "sensing_seed"}
        out["controllers"][controller]["diverged_joints"] = (
            failed["message"].str.extract(r"joint '([^']+)'")[0].value_counts().to_dict())
    table = wide(frame, axes)
    for controller in ADAPTIVE:
        # Beats both: it finished and its E_A is below each baseline's (a diverged
        # baseline counts as beaten).
        beats = table[controller].notna()
        for baseline in BASELINES:
            beats &= table[baseline].isna() | (table[controller] < table[baseline])
        out[f"share_{controller}_beats_both"] = float(beats.mean())
    out["share_all_diverge"] = float(table[list(BASELINES + ADAPTIVE)].isna().all(axis=1).mean())
    out["share_model_based_beats_pid"] = float((table["model_based"] < table["pid"]).mean())
    out["share_full_paper_ordering"] = float(((table["model_based"] < table["pid"])
                                              & (table[PAPER] < table["model_based"])).mean())
    out["median_ratios"] = {  # over the draws where both finished
        "model_based/pid": float((table["model_based"] / table["pid"]).median()),
        "adaptive/pid": float((table[PAPER] / table["pid"]).median()),
        "adaptive/model_based": float((table[PAPER] / table["model_based"]).median())}
    # The small-inertia corner (docs/method.md §9: a wrist without its payload's inertia).
    small = table["payload_inertia_scale"] < 0.15
    out["draws_inertia_scale_below_0.15"] = int(small.sum())
    out["share_diverged_given_inertia_scale_below_0.15"] = {
        c: float(table.loc[small, c].isna().mean()) for c in BASELINES + ADAPTIVE}
    out["share_diverged_given_inertia_scale_above_0.15"] = {
        c: float(table.loc[~small, c].isna().mean()) for c in BASELINES + ADAPTIVE}
    return out


def inside_cells(frame, spec, y_axis, mass: float) -> list[tuple[int, int]]:
    """(row, column) of the map cells inside the paper's conditions."""
    table = wide(frame, [a.name for a in spec.axes])
    xs, ys = sorted(table["speed_scale"].unique()), sorted(table[y_axis].unique())
    base_mass = spec.base["payload"]["mass"]
    cells = []
    for _, row in table.iterrows():
        ratio = base_mass / mass * (row["payload_scale"] if "payload_scale" in row else 1.0)
        if (PAYLOAD_RATIO[0] - 1e-6 <= ratio <= PAYLOAD_RATIO[1] + 1e-6
                and FRICTION_SHARE[0] <= row["friction_share"] <= FRICTION_SHARE[1]):
            cells.append((ys.index(row[y_axis]), xs.index(row["speed_scale"])))
    return cells


def ordering_figure(frame, spec, y_axis, y_label, y_ticks, marks, figures: Path, name):
    pairs = [("model_based", "pid"), (PAPER, "pid"), (PAPER, "model_based")]
    figure = plots.ratio_maps(frame, "speed_scale", y_axis, pairs,
                              "reference speed scale (1 = the paper's)", y_label,
                              y_ticks=y_ticks, marks=marks,
                              suptitle=f"{spec.name}: SCARA, T = 2.2 s (dashed cells: inside the "
                                       "paper's conditions, payload 15-25 %, friction "
                                       "10-15 % of the effort)")
    return plots.save(figure, figures / f"sweep_{name}.png")


def report(out: Path, figures: Path, studies: Path = STUDIES) -> dict:
    """The figures and numbers of the studies' rows in OUT/NAME, each read with its spec
    STUDIES/NAME.toml."""
    document: dict = {}
    written = []
    for name in ORDERING:
        spec = SweepSpec.from_toml(studies / f"{name}.toml")
        frame = results.read(out / name)
        mass = link_mass(spec)
        summary = ordering_summary(frame, spec, mass)
        document[name] = summary
        table = wide(frame, [a.name for a in spec.axes])
        if name == "ordering_speed_payload":
            scales = sorted(table["payload_scale"].unique())
            ticks = [f"{fmt(s * spec.base['payload']['mass'] / mass, 3)}" for s in scales]
            written.append(ordering_figure(frame, spec, "payload_scale",
                                           "payload mass / links' mass", ticks,
                                           inside_cells(frame, spec, "payload_scale", mass),
                                           figures, name))
        else:
            scales = sorted(table["friction_scale"].unique())
            at_nominal = table[table["speed_scale"] == 1.0].set_index("friction_scale")
            ticks = [f"{fmt(s)} ({fmt(100 * at_nominal.loc[s, 'friction_share'], 3)} %)" for s in scales]
            written.append(ordering_figure(frame, spec, "friction_scale",
                                           "friction scale (share of effort at speed 1)", ticks,
                                           inside_cells(frame, spec, "friction_scale", mass),
                                           figures, name))
    frames = {}
    for name in MONTE_CARLO:
        spec = SweepSpec.from_toml(studies / f"{name}.toml")
        frame = results.read(out / name)
        document[name] = monte_carlo_summary(frame, spec)
        frames[spec.base["name"]] = frame
    if frames:
        figure = plots.distributions(frames, ("pid", "model_based", PAPER, "adaptive_robust"),
                                     suptitle="Monte Carlo: payload 0-2x, friction 0.5-2x, "
                                              "v_sw guess 0.01-0.2, noise seed; 'good' "
                                              "sensing (500 draws per robot)")
        written.append(plots.save(figure, figures / "sweep_monte_carlo_E_A.png"))
        written.append(monte_carlo_map(frames, figures))
    document["figures"] = written
    return document


def monte_carlo_map(frames: dict, figures: Path) -> str:
    """Per robot: adaptive / PID E_A binned over the payload-mass and friction draws."""
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, len(frames), figsize=(5.0 * len(frames), 4.2),
                                constrained_layout=True, squeeze=False)
    image = None
    for ax, (robot, frame) in zip(axes[0], frames.items()):
        names = [c for c in ("payload_mass_scale", "payload_inertia_scale", "friction_scale",
                             "v_sw", "sensing_seed") if c in frame]
        table = wide(frame, names)
        table["mass_bin"] = pd.cut(table["payload_mass_scale"], np.linspace(0, 2, 6))
        table["friction_bin"] = pd.cut(table["friction_scale"], np.geomspace(0.5, 2, 6))
        table["ratio"] = table[PAPER] / table["pid"]
        binned = table.groupby(["friction_bin", "mass_bin"], observed=False)["ratio"].median()
        grid = binned.unstack("mass_bin")
        image = plots.heatmap(
            ax, grid, f"{robot}: median E_A adaptive / PID per bin (finished runs)", "payload mass scale",
            "friction scale",
            x_ticks=[f"{fmt(b.left)}-{fmt(b.right)}" for b in grid.columns],
            y_ticks=[f"{fmt(b.left)}-{fmt(b.right)}" for b in grid.index])
    plots.colorbar(figure, image, axes, "ratio (< 1: adaptive wins)")
    return plots.save(figure, figures / "sweep_monte_carlo_ratio_map.png")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", action="append", choices=ORDERING + MONTE_CARLO)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--resume", action="store_true")
    parser.add_argument("--report-only", action="store_true")
    parser.add_argument("--out", default="out/sweeps")
    parser.add_argument("--figures", default="docs/img")
    parser.add_argument("--json", default="docs/sweep_studies.json")
    parser.add_argument("--studies", default=str(STUDIES), help="the directory of the specs")
    args = parser.parse_args(argv)
    out, studies = Path(args.out), Path(args.studies)
    if not args.report_only:
        for name in args.study or ORDERING + MONTE_CARLO:
            run_report: dict = {}
            try:
                sweep(studies / f"{name}.toml", workers=args.workers, out=out / name,
                      resume=args.resume, report=run_report)
            except ValueError as error:  # a results directory in the way, a bad spec
                print(f"sweep_studies: {name}: {error}", file=sys.stderr)
                return 2
            print(f"{name}: {run_report['runs']} runs, {run_report['status']}, "
                  f"{fmt(run_report['wall_s'])} s on {run_report['workers']} workers",
                  file=sys.stderr)
    document = report(out, Path(args.figures), studies)
    Path(args.json).write_text(json.dumps(document, indent=2) + "\n")
    print(json.dumps(document, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
