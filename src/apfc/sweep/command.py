"""`apfc sweep SPEC.toml [--scheduler ADDRESS] [--workers N] [--out DIR] [--resume]
[--json FILE] [--dashboard] [--tls-ca F --tls-cert F --tls-key F | --dask-config F]`: run
a sweep, write its rows to Parquet, print a summary per controller."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

HELP = "Run a sweep spec on Dask (a LocalCluster, or --scheduler), rows to Parquet"


def configure(parser) -> None:
    parser.add_argument("spec", help="sweep spec TOML (see docs/sweeps.md)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="an existing Dask scheduler (e.g. tcp://127.0.0.1:8786); "
                             "default: a LocalCluster on this machine")
    parser.add_argument("--workers", type=int, default=None,
                        help="LocalCluster workers (default: as many as cores)")
    parser.add_argument("--out", default=None,
                        help="results directory (default: out/sweep-NAME)")
    parser.add_argument("--resume", action="store_true",
                        help="complete the sweep in --out, skipping the runs already done")
    parser.add_argument("--batch-size", type=int, default=None,
                        help="runs per Dask task (default: from the spec, else automatic)")
    parser.add_argument("--plots", action=argparse.BooleanOptionalAction, default=True,
                        help="write the figures into --out: E_A box plots per controller, "
                             "and E_A ratio maps over the first two grid axes")
    parser.add_argument("--json", default=None, metavar="FILE",
                        help="write the summary as JSON (and show no progress bar); - for "
                             "stdout alone")
    parser.add_argument("--dashboard", action="store_true",
                        help="run the LocalCluster's Dask dashboard, on 127.0.0.1 (off by "
                             "default: it has no authentication)")
    tls = parser.add_argument_group(
        "TLS", "a --scheduler off this machine is reached only with TLS (docs/sweeps.md)")
    tls.add_argument("--tls-ca", default=None, metavar="FILE",
                     help="the CA certificate that signed the scheduler's (PEM)")
    tls.add_argument("--tls-cert", default=None, metavar="FILE",
                     help="this client's certificate (PEM)")
    tls.add_argument("--tls-key", default=None, metavar="FILE",
                     help="this client's private key (PEM)")
    tls.add_argument("--dask-config", default=None, metavar="FILE",
                     help="a Dask YAML configuration giving distributed.comm.tls.* instead")


def run(args) -> int:
    from apfc.sweep.engine import security, sweep
    from apfc.sweep.spec import SweepSpec

    if args.workers is not None and args.workers < 1:
        raise ValueError("--workers must be >= 1")
    if args.batch_size is not None and args.batch_size < 1:
        raise ValueError("--batch-size must be >= 1")
    if args.workers is not None and args.scheduler:
        raise ValueError("give --workers (a LocalCluster) or --scheduler, not both")
    tls_given = args.tls_ca or args.tls_cert or args.tls_key or args.dask_config
    if tls_given and not args.scheduler:
        raise ValueError("--tls-ca, --tls-cert, --tls-key and --dask-config are for a "
                         "--scheduler (a LocalCluster stays on loopback)")
    if args.dashboard and args.scheduler:
        raise ValueError("--dashboard is the LocalCluster's; a --scheduler has its own")
    spec = SweepSpec.from_toml(args.spec)
    out = Path(args.out or f"out/sweep-{spec.name}")
    report: dict = {}
    tls = security(args.tls_ca, args.tls_cert, args.tls_key, args.dask_config) \
        if args.scheduler else None
    frame = sweep(spec, args.scheduler, workers=args.workers, out=out, resume=args.resume,
                  batch_size=args.batch_size, progress=False if args.json else None,
                  report=report, dashboard=args.dashboard, security=tls)
    report["summary"] = summary(frame)
    figures = write_plots(frame, spec, out) if args.plots else []
    if args.json == "-":  # machine-readable output alone on stdout, as in `apfc simulate`
        print(json.dumps(report, indent=2, default=float))
        return 0
    if args.json:
        path = Path(args.json)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(report, indent=2, default=float) + "\n")
    print(format_summary(report))
    print(f"wrote {out / 'results.parquet'}" + (f" and {args.json}" if args.json else ""))
    for path in figures:
        print(f"wrote {path}")
    return 0


# The ratio maps drawn when their controllers ran: the adaptive law against each baseline.
MAP_PAIRS = (("adaptive", "pid"), ("adaptive", "model_based"), ("adaptive_robust", "pid"))


def write_plots(frame, spec, out: Path) -> list[str]:
    """The README's figures of a sweep, into `out`: the E_A distribution per controller
    (violin and box plots, the share that diverged under each label), and, with two or more
    grid axes, the E_A ratio maps of MAP_PAIRS over the first two (other axes: median)."""
    from apfc.sweep import plots

    by_plant = {f"plant: {plant}": rows for plant, rows in frame.groupby("plant", sort=False)}
    written = [plots.save(plots.distributions(by_plant, list(spec.controllers),
                                              f"sweep {spec.name}: E_A per controller"),
                          out / "E_A_distribution.png")]
    grid = [axis.name for axis in spec.axes if not axis.is_random]
    pairs = [pair for pair in MAP_PAIRS if set(pair) <= set(spec.controllers)]
    if len(grid) >= 2 and pairs:
        x, y = grid[:2]
        figure = plots.ratio_maps(frame, x, y, pairs, x, y,
                                  suptitle=f"sweep {spec.name}: E_A ratios over {x} and {y}")
        written.append(plots.save(figure, out / f"E_A_ratio_{x}_{y}.png"))
    return written


def summary(frame) -> dict:
    """Per controller and plant: runs, shares of each status, E_A quantiles of the
    finished runs (ok, and those that lost tracking: apfc.simulation.status)."""
    from apfc.sweep.results import FINISHED

    out = {}
    for (controller, plant), group in frame.groupby(["controller", "plant"], sort=False):
        ok = group.loc[group["status"].isin(FINISHED), "E_A"]
        out[f"{controller}/{plant}"] = {
            "runs": int(len(group)),
            "ok": int((group["status"] == "ok").sum()),
            "lost": int(group["status"].isin(("tracking_lost", "estimates_runaway")).sum()),
            "diverged": int((group["status"] == "diverged").sum()),
            "error": int((group["status"] == "error").sum()),
            "E_A_median": float(ok.median()) if len(ok) else None,
            "E_A_p10": float(ok.quantile(0.1)) if len(ok) else None,
            "E_A_p90": float(ok.quantile(0.9)) if len(ok) else None,
            # runs whose plant missed its tolerance somewhere (docs/method.md §2.1)
            "tolerance_missed": int((group["plant_tolerance_missed"] > 0).sum())
            if "plant_tolerance_missed" in group else 0,
        }
    return out


def format_summary(report: dict) -> str:
    copied = (f", {report['copied']} copied from an identical run (same_as)"
              if report.get("copied") else "")
    lines = [f"sweep {report['spec']}: {report['runs']} runs ({report['ran']} run now, "
             f"{report['skipped_done']} already done{copied}) on {report['workers']} worker(s) in "
             f"{report['wall_s']:.1f} s",
             f"{'controller/plant':<28}{'runs':>6}{'ok':>6}{'lost':>6}{'diverged':>9}{'error':>6}"
             f"{'E_A median':>12}{'p10':>11}{'p90':>11}"]
    for name, entry in report["summary"].items():
        quantiles = "".join(f"{entry[k]:>11.3e}" if entry[k] is not None else f"{'-':>11}"
                            for k in ("E_A_median", "E_A_p10", "E_A_p90"))
        lines.append(f"{name:<28}{entry['runs']:>6}{entry['ok']:>6}{entry.get('lost', 0):>6}"
                     f"{entry['diverged']:>9}"
                     f"{entry['error']:>6} {quantiles}")
    lines += [f"{name}: in {entry['tolerance_missed']} run(s) the plant missed its "
              "plant_tolerance at some substep (column plant_tolerance_missed, docs/method.md §2.1)"
              for name, entry in report["summary"].items() if entry.get("tolerance_missed")]
    return "\n".join(lines)
