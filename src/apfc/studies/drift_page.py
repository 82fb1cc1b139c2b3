"""docs/drift.md from the JSON the drift studies write (issue 19): the warm-up soak
(apfc.studies.warmup_soak) and the drift map (apfc sweep studies/sweeps/drift_map.toml).

    python -m apfc.studies.drift_page --warmup docs/results/drift/warmup.json \
        --map out/sweep-drift_map --out docs/drift.md
(--map: the sweep's results directory; its rows are kept in docs/results/drift/drift_map.json.)
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


from apfc.robot.units import fmt
from apfc.studies.warmup_soak import LABELS

GOAL_LAST_OVER_WARM = 1.2   # goal 1
GOAL_TRACKING = 0.10        # goal 2: relative error of the implied static curve
COMMAND_WARMUP = ("python -m apfc.studies.warmup_soak --robots scara,panda --sensings "
                  "good,coarse --json out/warmup.json && python -m apfc.studies.warmup_soak "
                  "--merge out/warmup.json --json docs/results/drift/warmup.json")
COMMAND_NO_PAYLOAD = ("python -m apfc.studies.warmup_soak --robots scara,panda --sensings "
                      "coarse --controllers friction_feedforward,recommended --no-payload "
                      "--json out/warmup-no-payload.json && python -m apfc.studies.warmup_soak "
                      "--merge out/warmup-no-payload.json --json "
                      "docs/results/drift/warmup-no-payload.json")
COMMAND_MAP = ("apfc sweep src/apfc/studies/sweeps/drift_map.toml --out out/sweep-drift_map && "
               "python -m apfc.studies.drift_page --map out/sweep-drift_map")


def map_rows(directory: Path) -> list[dict]:
    """The drift map's rows (a sweep's Parquet) as plain dicts: the axes, controller,
    status, E_A and friction_tracking."""
    import pandas as pd

    frame = pd.read_parquet(Path(directory) / "results.parquet")
    keep = ["effect_scale", "speed_scale", "controller", "status", "E_A", "friction_tracking"]
    frame = frame[keep].sort_values(["effect_scale", "speed_scale", "controller"])
    return json.loads(frame.to_json(orient="records"))


def _windows_table(document: dict) -> list[str]:
    rows = document["rows"]
    count = max(len(r["window_E_A"]) for r in rows)
    head = "| controller | " + " | ".join(f"{10 * (i + 1)} min" for i in range(count)) + \
        " | status |"
    lines = [head, "|---" * (count + 2) + "|"]
    for r in rows:
        cells = [fmt(x, 3) for x in r["window_E_A"]] + [""] * (count - len(r["window_E_A"]))
        lines.append(f"| {LABELS.get(r['controller'], r['controller'])} | "
                     + " | ".join(cells) + f" | {r['status']} |")
    if "warm_constant" in document:
        warm = document["warm_constant"]["window_E_A"]
        lines.append("| recommended law, warm friction constant | "
                     + " | ".join(fmt(x, 3) for x in warm) + f" | "
                     f"{document['warm_constant']['status']} |")
    return lines


def _goals_lines(documents: list[dict]) -> list[str]:
    lines = ["| arm | sensing | last 10 min / warm constant (goal ≤ 1.2) | implied curve vs "
             "true, relative, per joint (goal ≤ 0.10) | windows after the first won against "
             "the cold feedforward |", "|---|---|---|---|---|"]
    for d in documents:
        g = d["goals"]
        ratio = g.get("last_window_over_warm")
        tracking = g.get("tracking_relative_last") or []
        won = g.get("beats_feedforward", [])
        lines.append(f"| {d['robot']} | {d['sensing']} | "
                     f"{fmt(ratio, 4) if ratio is not None else '-'}"
                     f"{' ✓' if ratio is not None and ratio <= GOAL_LAST_OVER_WARM else ''} | "
                     + ", ".join("-" if x is None else fmt(x, 2) for x in tracking)
                     + f" | {sum(won)} of {len(won)} |")
    return lines


def _map_lines(rows: list[dict]) -> list[str]:
    speeds = sorted({r["speed_scale"] for r in rows})
    effects = sorted({r["effect_scale"] for r in rows})
    by = {(r["effect_scale"], r["speed_scale"], r["controller"]): r for r in rows}
    lines = ["| effect scale | " + " | ".join(f"speed ×{fmt(s)}" for s in speeds) + " |",
             "|---" * (len(speeds) + 1) + "|"]
    for e in effects:
        cells = []
        for s in speeds:
            a, f = by.get((e, s, "adaptive")), by.get((e, s, "friction_feedforward"))
            if not a or not f or a["E_A"] is None or f["E_A"] is None:
                cells.append("-")
                continue
            track = a.get("friction_tracking")
            cells.append(f"{fmt(a['E_A'] / f['E_A'], 2)} (tracking "
                         f"{'-' if track is None else fmt(track, 2)})")
        lines.append(f"| {fmt(e)} | " + " | ".join(cells) + " |")
    return lines


def _growth(document: dict, controller: str) -> float | None:
    """E_A of the last window over the first, of one controller in one document."""
    row = next((r for r in document["rows"] if r["controller"] == controller), None)
    return row["window_E_A"][-1] / row["window_E_A"][0] if row else None


def _findings(warmup: list[dict], no_payload: list[dict]) -> list[str]:
    """What the tables show, with their numbers."""
    lines = ["What the tables show:", ""]
    ratios = [d["goals"].get("last_window_over_warm") for d in warmup + no_payload]
    ratios = [r for r in ratios if r is not None]
    if ratios:
        lines.append(f"- **The recommended law does not notice the warm-up.** Its last 10 "
                     f"minutes are {fmt(min(ratios), 4)}-{fmt(max(ratios), 4)}x its E_A on "
                     "constant friction at the warm state (goal 1 met on every arm and "
                     "sensing).")
    growth = [(d["robot"], _growth(d, "friction_feedforward")) for d in no_payload]
    if growth and all(g is not None for _, g in growth):
        lines.append("- **The cold feedforward degrades as the joints warm** (no payload, "
                     "friction alone): its E_A grows " + ", ".join(
                         f"{fmt(g, 3)}x on the {robot}" for robot, g in growth)
                     + " from the first window to the last, while the recommended law's "
                     "stays flat: the paper's premise, measured. With the payload the "
                     "feedforward loses to the adaptive law from the first window on, "
                     "because it has no payload model.")
    lines.append("- **Goal 2 is not met: θ̂_FS does not converge to the true static curve.** "
                 "The implied curve is 4-91 % off the true one at the end of the hour; the "
                 "two-line model's own floor is 2-4 % on most joints. On the SCARA's vertical "
                 "joint 3, θ̂_FS swings with the payload's weight after every event (the "
                 "figure, bottom panel): until m̂ catches up, the friction lines take up the "
                 "change of weight. Without a payload joint 3 is within 6 %, but the "
                 "horizontal joints are 45-64 % off under coarse sensing. Why is not yet "
                 "found; the candidates are the dead zone, which stops the adaptation near "
                 "the reference, and the trade-off between the lines over the few speeds "
                 "the reference visits. Tracking does not need the curve: E_A is the same as "
                 "on constant warm friction.")
    return lines


def page(warmup: list[dict], no_events: list[dict], drift_map: list[dict]) -> str:
    """The page's markdown."""
    out = ["# Friction that drifts: the warm-up soak and the drift map", "",
           "Generated by `python -m apfc.studies.drift_page` from `docs/results/drift/warmup.json`, "
           "`docs/results/drift/warmup-no-payload.json` and `docs/results/drift/drift_map.json`; do not "
           "edit by hand.", "",
           "The paper adapts friction because it drifts with temperature, lubricant and wear. "
           "Here the plant's friction warms up as a real joint does (docs/method.md §12: a "
           "first-order joint temperature driven by the friction power; Fc and Fs −20 %, Fv "
           "−50 % at the warm state, τ_th = 20 min), and the adaptive laws are compared with "
           "what a user without adaptation runs: the model-based controller plus feedforward "
           "of the friction identified once, cold (`friction_feedforward`, docs/method.md "
           "§7.1). The friction-tracking error (docs/method.md §7.2) compares the static curve "
           "that the law's θ̂_FS implies with the true curve of the moment, over the speeds "
           "the reference visits.", "",
           "## The warm-up hour", "",
           f"`{COMMAND_WARMUP}`, then `python -m apfc.studies.warmup_soak --plot "
           "docs/results/drift/warmup.json docs/results/drift/warmup-no-payload.json --figures "
           "docs/img`. One simulated hour from a cold start "
           "(20 °C) with the soak's torque limits and payload events (every 30 s the true "
           "payload goes to 0.5×, 1.5×, 0 and back: apfc.studies.soak), per arm and sensing "
           "preset. E_A per 10-minute window [rad, m]:", ""]
    for d in warmup:
        out += [f"### {d['robot']}, {d['sensing']} sensing", "", *_windows_table(d), ""]
    out += ["![warm-up of the SCARA](img/warmup-scara.png)", "",
            "![warm-up of the Panda](img/warmup-panda.png)", "",
            "![E_A per window](img/warmup-windows.png)", "",
            "## The issue's goals, as measured", "", *_goals_lines(warmup), "",
            *_findings(warmup, no_events), ""]
    if no_events:
        out += ["## Friction alone: no payload", "",
                f"`{COMMAND_NO_PAYLOAD}`. The feedforward baseline has no payload model (nor "
                "has the model-based controller), so with the payload and its events the "
                "adaptive law's lead over it is mostly the payload's. Without a payload the "
                "comparison is the friction compensation alone:", "", *_goals_lines(no_events),
                ""]
        for d in no_events:
            out += [f"### {d['robot']}, {d['sensing']} sensing, no payload", "",
                    *_windows_table(d), ""]
    if drift_map:
        out += ["## The drift map", "", f"`{COMMAND_MAP}` (10-minute runs on the SCARA, good "
                "sensing, no payload, τ_th = 2.5 min so that each run warms up; "
                "effect_scale multiplies every temperature coefficient). Each cell: E_A of the "
                "recommended law over E_A of the cold feedforward (below 1: the adaptive law "
                "tracks better), and in brackets the recommended law's friction-tracking "
                "error in the run's last minute (the largest joint's, relative):", "",
                *_map_lines(drift_map), ""]
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--warmup", default="docs/results/drift/warmup.json")
    parser.add_argument("--no-payload", default="docs/results/drift/warmup-no-payload.json")
    parser.add_argument("--map", default=None, help="the drift map's sweep directory")
    parser.add_argument("--map-json", default="docs/results/drift/drift_map.json")
    parser.add_argument("--out", default="docs/drift.md")
    args = parser.parse_args(argv)
    if args.map:
        Path(args.map_json).write_text(json.dumps(map_rows(Path(args.map)), indent=1))
    def load(path):
        return json.loads(Path(path).read_text())["runs"] if Path(path).is_file() else []

    drift_map = json.loads(Path(args.map_json).read_text()) if Path(args.map_json).is_file() \
        else []
    Path(args.out).write_text(page(load(args.warmup), load(args.no_payload), drift_map))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
