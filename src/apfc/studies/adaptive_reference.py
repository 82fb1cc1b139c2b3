"""Bit-for-bit reference runs of every adaptive variant, for refactoring the adaptive law
(issue 23): record them once on the code before a change, compare after it.

    python -m apfc.studies.adaptive_reference record DIR   # writes DIR/*.npz, DIR/soak.json
    python -m apfc.studies.adaptive_reference compare DIR NEW_DIR [--rtol 1e-12]
    python -m apfc.studies.adaptive_reference sensitivity [VARIANT ...]

What is recorded, for paper_scara and panda and every variant of apfc.studies.soak.CONTROLLERS:
  - the per-step logs (tau, tau_applied, q, S, V, estimates) of a short run of the soak's
    scenario (coarse sensing with a one-period delay, torque limits), SHORT seconds;
  - with `apfc reproduce --robot R --out DIR/repro_R --json DIR/reproduce_R.json` run
    by hand in DIR, its JSON and the logs of each run (compared when present);
  - the soak rows (apfc.studies.soak.soak, coarse sensing) of SOAK_HOURS on paper_scara and
    SOAK_HOURS_PANDA on panda: E_A per window, the torque variation, the largest estimates
    and the 1 Hz history of the estimates.
`compare` exits 1 and names every entry that differs (exactly, or beyond --rtol), on the
robots whose steps_R.npz the reference directory holds. `sensitivity` is the closed loop's
own: each variant's run against the same run one ulp away (docs/performance.md).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from apfc.scenario import Scenario
from apfc.controllers import registry
from apfc.scenario.shipped import SCENARIOS
from apfc.simulation import simulate
from apfc.studies import soak
from apfc.robot.units import fmt

ROBOTS = ("scara", "panda")
SHORT = 3.0  # s of the per-step runs (rounded up to whole cycles of the reference)
SOAK_HOURS = 3.0 / 60.0
SOAK_HOURS_PANDA = 1.0 / 60.0
LOGS = ("tau", "tau_applied", "q", "S", "V", "estimates")


def _delayed_coarse(scenario: Scenario, variant: str, tau_max,
                    seconds: float = SHORT) -> Scenario:
    document = soak.soak_scenario(scenario, variant, "coarse", seconds / 3600.0,
                                  tau_max).model_dump(exclude={"source"})
    document["sensing"]["delay"] = 1
    return Scenario.from_dict(document, source=Path(scenario.source))


def _law(variant: str) -> str:
    # a variant is its [controllers.adaptive] table as given: the paper's law's entry runs it
    # (as apfc.studies.soak.soak does); "adaptive" would add the default law's modifications
    return {"pid": "pid", "model_based": "model_based", "robust": "adaptive_robust"}.get(
        variant, registry.PAPER)


def record(out: Path, soak_rows: bool = True, robots=ROBOTS, variants=None,
           controllers=None, seconds: float = SHORT) -> None:
    """Write out/steps_R.npz per robot (the per-step logs of `variants`, default every one of
    apfc.studies.soak.CONTROLLERS, and of the registered `controllers`, default all) and, with
    soak_rows, out/soak.json. `seconds` is the per-step runs' length (whole cycles)."""
    unknown = sorted(set(robots) - set(SCENARIOS))
    if unknown:
        raise ValueError(f"unknown robot {unknown[0]!r}; known: {', '.join(sorted(SCENARIOS))}")
    variants = soak.CONTROLLERS if variants is None else variants
    controllers = registry.names() if controllers is None else controllers
    out.mkdir(parents=True, exist_ok=True)
    rows = {}
    for robot in robots:
        scenario = Scenario.from_toml(SCENARIOS[robot])
        tau_max = soak.torque_limits(scenario)
        arrays = {}
        for variant in variants:
            try:
                run = simulate(_delayed_coarse(scenario, variant, tau_max, seconds),
                               _law(variant))
                for key in LOGS:
                    arrays[f"{variant}/{key}"] = np.asarray(getattr(run, key))
            except Exception as error:  # a diverging variant is a result too
                print(f"{robot} {variant}: {error}", flush=True)
                arrays[f"{variant}/error"] = np.asarray(str(error))
        # Every registered controller as a user gets it (the default law with its derived
        # modifications), on the same delayed coarse sensing.
        base = _delayed_coarse(scenario, "pid", tau_max, seconds)
        for name in controllers:
            try:
                run = simulate(base, name)
                for key in LOGS:
                    if getattr(run, key, None) is not None:
                        arrays[f"registry:{name}/{key}"] = np.asarray(getattr(run, key))
            except Exception as error:
                print(f"{robot} registry {name}: {error}", flush=True)
                arrays[f"registry:{name}/error"] = np.asarray(str(error))
        np.savez(out / f"steps_{robot}.npz", **arrays)
        if not soak_rows:
            continue
        hours = SOAK_HOURS if robot == "scara" else SOAK_HOURS_PANDA
        for variant in variants:
            result = soak.soak(scenario, variant, "coarse", hours, tau_max)
            row = result.summary()
            for key in ("wall_time", "cpu_time"):
                row.pop(key)
            row["history"] = {k: np.asarray(v).tolist() for k, v in result.history.items()}
            rows[f"{robot}/{variant}"] = row
            print(robot, variant, row["E_A_mean"], flush=True)
    if soak_rows:
        (out / "soak.json").write_text(json.dumps(rows))


def _differ(a, b, rtol: float) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape or a.dtype.kind != b.dtype.kind:
        return True
    if a.dtype.kind not in "fc":
        return not np.array_equal(a, b)
    if rtol == 0.0:
        return not np.array_equal(a, b, equal_nan=True)
    scale = np.maximum(np.abs(a), np.abs(b))
    return bool(np.any((np.abs(a - b) > rtol * scale) & ~(np.isnan(a) & np.isnan(b))))


def _flatten(prefix: str, value, into: dict) -> None:
    if isinstance(value, dict):
        for key, item in value.items():
            _flatten(f"{prefix}/{key}", item, into)
    elif isinstance(value, list) and any(isinstance(item, (str, dict, list)) for item in value):
        for k, item in enumerate(value):
            _flatten(f"{prefix}/{k}", item, into)
    elif isinstance(value, str):
        into[prefix] = np.asarray(value)
    else:
        into[prefix] = np.asarray(value if value is not None else np.nan, dtype=float)


def _document_differences(prefix: str, old, new, rtol: float, label: str) -> int:
    """How many entries of the JSON document `old` (flattened under `prefix`) `new` lacks
    or holds otherwise beyond rtol; each is printed after `label`."""
    old_flat, new_flat = {}, {}
    _flatten(prefix, old, old_flat)
    _flatten(prefix, new, new_flat)
    failures = 0
    for key, value in old_flat.items():
        if key not in new_flat or _differ(value, new_flat[key], rtol):
            print(f"{label}{key} differs")
            failures += 1
    return failures


def compare(reference: Path, candidate: Path, rtol: float) -> int:
    robots = [robot for robot in ROBOTS if (reference / f"steps_{robot}.npz").exists()]
    if not robots:
        raise ValueError(f"{reference} holds no steps_R.npz (R: {', '.join(ROBOTS)}): "
                         "record it first")
    failures = 0
    worst = worst_normwise = 0.0
    for robot in robots:
        old = np.load(reference / f"steps_{robot}.npz")
        if not (candidate / f"steps_{robot}.npz").exists():
            print(f"steps_{robot}: missing in {candidate}")
            failures += 1
            continue
        new = np.load(candidate / f"steps_{robot}.npz")
        if sorted(old.files) != sorted(new.files):
            print(f"steps_{robot}: entries differ: {sorted(set(old.files) ^ set(new.files))}")
            failures += 1
        for key in old.files:
            if key in new.files and _differ(old[key], new[key], rtol):
                print(f"steps_{robot}: {key} differs")
                failures += 1
            if (key in new.files and old[key].dtype.kind == "f" and old[key].size
                    and old[key].shape == new[key].shape):
                a, b = old[key], new[key]
                finite = np.isfinite(a) & np.isfinite(b)
                if finite.any():
                    gap = np.abs(a[finite] - b[finite])
                    scale = np.maximum(np.maximum(np.abs(a[finite]), np.abs(b[finite])), 1e-300)
                    worst = max(worst, float(np.max(gap / scale)))
                    # against the series' largest entry (an entry near zero aside)
                    worst_normwise = max(worst_normwise, float(
                        np.max(gap) / max(float(np.max(np.abs(a[finite]))), 1e-300)))
    have_soak = all((d / "soak.json").exists() for d in (reference, candidate))
    old_rows, new_rows = ((json.loads((d / "soak.json").read_text()) if have_soak else {})
                          for d in (reference, candidate))
    failures += _document_differences("soak", old_rows, new_rows, rtol, "")
    for robot in ROBOTS:  # `apfc reproduce --robot R --out DIR/repro_R --json DIR/reproduce_R.json`
        path = reference / f"reproduce_{robot}.json"
        if not path.exists():
            continue
        old_doc, new_doc = (json.loads((d / f"reproduce_{robot}.json").read_text())
                            for d in (reference, candidate))
        failures += _document_differences("reproduce", old_doc, new_doc, rtol,
                                          f"reproduce_{robot}: ")
        for run in sorted((reference / f"repro_{robot}" / "runs").glob("*.npz")):
            old = np.load(run)
            new = np.load(candidate / f"repro_{robot}" / "runs" / run.name)
            for key in old.files:
                if key not in new.files or _differ(old[key], new[key], rtol):
                    print(f"repro_{robot}/runs/{run.name}: {key} differs")
                    failures += 1
    print(f"{'OK' if not failures else 'DIFFERENT'}: {failures} entries differ "
          f"(rtol {rtol}); largest relative difference in the step logs {fmt(worst, 3)} "
          f"(entrywise), {fmt(worst_normwise, 3)} (against each series' largest entry)")
    return 1 if failures else 0


def sensitivity(variants: list[str]) -> None:
    """The closed loop's own sensitivity, with this build alone: each variant's per-step
    run against the same run with the plant's payload mass one ulp larger (a change of the
    plant's torque in its last bit). Where the two differ beyond rounding, so does any
    change of rounding in the controller."""
    for robot in ROBOTS:
        scenario = Scenario.from_toml(SCENARIOS[robot])
        tau_max = soak.torque_limits(scenario)
        for variant in variants:
            base = _delayed_coarse(scenario, variant, tau_max)
            a = simulate(base, _law(variant))
            for what, table, field in (("the plant's payload mass", "payload", "mass"),
                                       ("the law's gamma_m", "adaptive", "gamma_m")):
                document = base.model_dump(exclude={"source"})
                entry = document["payload"] if table == "payload" else \
                    document["controllers"]["adaptive"]
                entry[field] = float(np.nextafter(entry[field], np.inf))
                b = simulate(Scenario.from_dict(document, source=Path(scenario.source)),
                             _law(variant))
                row = []
                for key in ("tau", "q", "estimates"):
                    x, y = np.asarray(getattr(a, key)), np.asarray(getattr(b, key))
                    row.append(f"{key} {fmt(np.max(np.abs(x - y)) / np.max(np.abs(x)), 2)}")
                print(f"{robot} {variant}: one ulp of {what} moves " + ", ".join(row)
                      + " (largest difference / largest entry)", flush=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    r = sub.add_parser("record")
    r.add_argument("out", type=Path)
    r.add_argument("--no-soak", action="store_true", help="the per-step logs only")
    r.add_argument("--robot", action="append", choices=ROBOTS,
                   help="record this robot only (repeatable; default: both)")
    sub.add_parser("sensitivity").add_argument("variants", nargs="*",
                                               default=["paper", "recommended"])
    c = sub.add_parser("compare")
    c.add_argument("reference", type=Path)
    c.add_argument("candidate", type=Path)
    c.add_argument("--rtol", type=float, default=0.0)
    args = parser.parse_args(argv)
    if args.command == "record":
        record(args.out, soak_rows=not args.no_soak, robots=args.robot or ROBOTS)
        return 0
    if args.command == "sensitivity":
        sensitivity(args.variants)
        return 0
    return compare(args.reference, args.candidate, args.rtol)


if __name__ == "__main__":
    sys.exit(main())
