"""The soak run of the adaptation laws (docs/method.md §9): `apfc soak SCENARIO [--hours H]`.

The scenario's reference repeats for H simulated hours (rounded up to whole cycles) on the
real closed loop, set up through the scenario itself: [sensing] from a preset of
apfc.scenario.shipped.SENSING_PRESETS, [actuation] torque limits, and [[payload_events]] every
30 s. Each controller (PID, model-based, and the adaptive law in named variants) runs the
hour in one run_closed_loop call, which reports the simulated time to a progress bar about
every simulated second; the loop streams what the table needs (RunStatistics:
the per-window sums of |e|, the applied torque's total variation, the largest |estimate|)
and logs one sample a second for the plots. The table gives E_A per 10-minute window, the
torque's total variation against the PID's, the largest value of every estimate and the
wall time.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from apfc.controllers import registry, variants
from apfc.robot.units import fmt
from apfc.scenario import Scenario
from apfc.scenario.shipped import SENSING_PRESETS
from apfc.simulation import (SimulationDiverged, build_plant, closed_loop, simulate,
                             tolerance_report, tolerance_summary)
from apfc.simulation.status import run_status

# "ideal": no [sensing] table; the others are the presets of apfc.scenario.shipped.
SENSING = ("ideal", *SENSING_PRESETS)
# The true payload is scaled by these factors in turn, one every event period (the first
# period carries the scenario's payload): half, one and a half, dropped, back.
PAYLOAD_FACTORS = (1.0, 0.5, 1.5, 0.0)
EVENT_PERIOD = 30.0  # s
WINDOW = 600.0  # s, the E_A windows
HISTORY_PERIOD = 1.0  # s between the logged samples (the estimates' plot)
TORQUE_LIMIT_FACTOR = 1.5  # tau_max = 1.5 x the model-based peak |tau| on one ideal cycle
# The named variants and their rules live in the library (apfc.controllers.variants).
RATED_LOAD_FACTOR = variants.RATED_LOAD_FACTOR
THETA_FD_FACE = variants.THETA_FD_FACE
COMPOSITE_FORGETTING = variants.COMPOSITE_FORGETTING
# The baselines that adapt nothing run as their registry entries; the rest are variants.
BASELINES = ("pid", "model_based", "friction_feedforward")
CONTROLLERS = (*BASELINES, *variants.NAMES)
prismatic_joints = variants.prismatic_joints


def sensing_spec(scenario: Scenario, sensing: str) -> dict | None:
    """The [sensing] table of the preset (None for ideal sensing)."""
    if sensing not in SENSING:
        raise ValueError(f"unknown sensing {sensing!r}; known: {', '.join(SENSING)}")
    return variants.sensing_spec(scenario, sensing)


def variant_modifications(scenario: Scenario, name: str, sensing: str,
                          theta_fd_face: float = THETA_FD_FACE) -> dict:
    """The [controllers.adaptive] overrides of the named variant (apfc.controllers.variants)."""
    return variants.modifications(scenario, name, sensing, theta_fd_face)


def variant_scenario(scenario: Scenario, name: str, sensing: str,
                     theta_fd_face: float = THETA_FD_FACE) -> Scenario:
    """The scenario with [controllers.adaptive] set to the variant (validated again)."""
    return variants.scenario_with(scenario, name, sensing, theta_fd_face)


def variant_table(scenario: Scenario, name: str, sensing: str) -> str:
    """The TOML of the scenario's [controllers.adaptive] with the variant's overrides."""
    return variants.table(scenario, name, sensing)


def torque_limits(scenario: Scenario) -> np.ndarray:
    """TORQUE_LIMIT_FACTOR x the per-joint peak |tau| of the model-based controller on one
    cycle of the reference with ideal sensing (a limit the arm's motors would have)."""
    result = simulate(scenario, "model_based", "pinocchio")
    return TORQUE_LIMIT_FACTOR * np.abs(result.tau).max(axis=0)


@dataclass
class SoakResult:
    controller: str
    sensing: str
    hours: float
    diverged_at: float | None
    wall_time: float
    cpu_time: float  # this process's CPU time: the wall time on an unloaded core
    window_E_A: list[float]
    torque_variation: float  # of the applied torque, summed over the joints
    largest: dict
    history: dict = field(repr=False)  # every second: t, m, I, max theta_FD, max |theta_FS|, m_true, I_true
    simulated: float = 0.0  # simulated seconds (the whole run, or up to a divergence)
    status: str = "ok"  # apfc.simulation.status: ok, tracking_lost, estimates_runaway; or diverged
    status_reason: str = ""
    plant_tolerance: dict | None = None  # apfc.simulation.tolerance_report, with a tolerance

    def summary(self) -> dict:
        windows = np.asarray(self.window_E_A)
        return {"controller": self.controller, "sensing": self.sensing, "hours": self.hours,
                "diverged_at": self.diverged_at, "wall_time": self.wall_time,
                "cpu_time": self.cpu_time, "simulated_time": self.simulated,
                "E_A_last_window": float(windows[-1]) if windows.size else None,
                "E_A_best_window": float(windows.min()) if windows.size else None,
                "last_over_best": float(windows[-1] / windows.min()) if windows.size else None,
                "E_A_mean": float(windows.mean()) if windows.size else None,
                "torque_variation": self.torque_variation, "largest": self.largest,
                "status": self.status, "status_reason": self.status_reason,
                "window_E_A": self.window_E_A, "plant_tolerance": self.plant_tolerance}


def soak_scenario(scenario: Scenario, controller: str, sensing: str, hours: float,
                  tau_max: np.ndarray, theta_fd_face: float = THETA_FD_FACE,
                  tables: dict | None = None, payload_events: bool = True) -> Scenario:
    """The scenario of one soak: the controller's variant, the reference repeated for
    `hours` (rounded up to whole cycles), the sensing preset, the torque limits and a
    payload event every EVENT_PERIOD (none with payload_events False). `tables`: more
    top-level tables to set, e.g. {"friction_thermal": {}} for the warm-up."""
    if not hours > 0:
        raise ValueError(f"--hours must be > 0, got {hours}")
    if scenario.reference.kind != "back_and_forth":
        raise ValueError("the soak repeats a back_and_forth reference; this scenario's is "
                         f"{scenario.reference.kind!r}")
    base = (scenario if controller in (*BASELINES, "robust")
            else variant_scenario(scenario, controller, sensing, theta_fd_face))
    document = base.model_dump(exclude={"source"})
    period, duration = _cycle_and_duration(document, hours)
    document["reference"]["period"] = period
    document["timing"]["duration"] = duration
    document["sensing"] = sensing_spec(scenario, sensing)
    document["actuation"] = {"torque_limit": np.asarray(tau_max, float).tolist()}
    m, inertia = scenario.payload.mass, scenario.payload.inertia
    events = []
    for c in range(1, math.ceil(duration / EVENT_PERIOD - 1e-9)):
        factor = PAYLOAD_FACTORS[c % len(PAYLOAD_FACTORS)]
        events.append({"t": c * EVENT_PERIOD, "mass": factor * m, "inertia": factor * inertia})
    document["payload_events"] = events if payload_events else []
    document.update(tables or {})
    return Scenario.from_dict(document, source=Path(scenario.source) if scenario.source else None)


def _cycle_and_duration(document: dict, hours: float) -> tuple[float, float]:
    """(the reference's period, the soak's duration: `hours` rounded up to whole periods)."""
    period = document["reference"].get("period") or document["timing"]["duration"]
    return period, math.ceil(hours * 3600.0 / period - 1e-9) * period


def soak_duration(scenario: Scenario, hours: float) -> float:
    """The simulated seconds of a soak of `hours`: whole cycles of the reference, at least
    `hours`, as the loop counts them (k dt at its last control instant: the progress bar's
    total)."""
    duration = _cycle_and_duration(scenario.model_dump(include={"reference", "timing"}), hours)[1]
    dt = scenario.timing.control_period
    return round(duration / dt) * dt


def true_payload_factor(t: np.ndarray) -> np.ndarray:
    """The factor on the true payload at the times t (the event schedule)."""
    index = np.floor(np.asarray(t) / EVENT_PERIOD + 1e-9).astype(int) % len(PAYLOAD_FACTORS)
    return np.asarray(PAYLOAD_FACTORS)[index]


def soak(scenario: Scenario, controller: str, sensing: str = "coarse", hours: float = 1.0,
         tau_max: np.ndarray | None = None, theta_fd_face: float = THETA_FD_FACE,
         tables: dict | None = None, payload_events: bool = True,
         progress: Callable[[float], object] | None = None) -> SoakResult:
    """One controller for `hours` simulated hours (see the module's docstring; `tables`
    and `payload_events` as in soak_scenario). progress: called with the simulated time
    (s) about every simulated second and at the end (from inside the C++ loop; an exception
    it raises, KeyboardInterrupt too, stops the soak and propagates)."""
    if sensing not in SENSING:
        raise ValueError(f"unknown sensing {sensing!r}; known: {', '.join(SENSING)}")
    tau_max = torque_limits(scenario) if tau_max is None else tau_max
    experiment = soak_scenario(scenario, controller, sensing, hours, tau_max,
                               theta_fd_face, tables, payload_events).build()
    # a variant is its [controllers.adaptive] table as given: the paper's law's entry runs it
    law = experiment.controller({**{name: name for name in BASELINES},
                                 "robust": "adaptive_robust"}.get(controller, registry.PAPER))
    n = experiment.robot.nv
    dt = experiment.timing.control_period
    # The loop repeats the reference's one cycle (closed_loop), so the hour is never tiled.
    plant = build_plant(experiment)
    window = int(round(WINDOW / dt))
    diverged_at = None
    start, cpu_start = time.perf_counter(), time.process_time()
    try:
        log = closed_loop(experiment, law, plant, log_every=int(round(HISTORY_PERIOD / dt)),
                          statistics_window=window, progress=progress)
    except SimulationDiverged as error:
        diverged_at = float(error.time)
        log = error.log
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    tolerance = experiment.timing.plant_tolerance  # whether the plant met it, up to the end
    accuracy = tolerance_report(plant, tolerance) if tolerance is not None else None
    stats = log["statistics"]
    counted = stats["window_samples"]
    full = counted >= window
    if not full.any() and counted[0] > 0:  # shorter than one window: the run is one window
        full = counted > 0
    per_window = stats["window_abs_error"][full] / counted[full][:, None]  # mean |e_i|
    windows = per_window.mean(axis=1).tolist()
    largest, history, estimates_gone_at = _estimates_history(
        log, n, law.num_estimates, true_payload_factor if payload_events else None,
        scenario.payload.mass, scenario.payload.inertia)
    if diverged_at is None:  # estimates gone, the arm still held
        diverged_at = estimates_gone_at
    status, why = "diverged", ""
    if diverged_at is None:  # apfc.simulation.status, on each joint's worst window
        worst = per_window.max(axis=0) if per_window.size else np.zeros(n)
        status, why = run_status(scenario, worst, largest or None)
    return SoakResult(controller, sensing, hours, diverged_at, wall, cpu, windows,
                      float(stats["torque_variation"].sum()), largest, history,
                      simulated=float(stats["samples"]) * dt, status=status,
                      status_reason=why, plant_tolerance=accuracy)


def _estimates_history(log: dict, n: int, adapts: bool, payload_factor, m: float,
                       inertia: float) -> tuple[dict, dict, float | None]:
    """The largest estimates, the history the plots and studies read (every logged second:
    t, m^, I^, max theta^_FD, max |theta^_FS|, the whole estimates, the true payload, and a
    drifting friction's temperatures and scales), and when the estimates went non-finite."""
    stats = log["statistics"]
    t = np.asarray(log["t"])
    history = {k: np.zeros(0) for k in ("t", "m", "I", "theta_FD", "theta_FS", "m_true",
                                        "I_true")}
    history["t_log"] = t
    for key in ("temperature", "friction_scales"):  # docs/method.md §12.4
        if key in log and np.size(log[key]):
            history[key] = np.asarray(log[key])
    if not adapts:
        return {}, history, None
    big = stats["largest_estimate"]
    largest = {"m": float(big[0]), "I": float(big[1]), "theta_FS": float(big[2:2 + 8 * n].max()),
               "theta_FD": float(big[2 + 8 * n:].max())}
    estimates = np.asarray(log["estimates"])
    finite = np.all(np.isfinite(estimates), axis=1)
    gone_at = None if finite.all() else float(t[np.argmin(finite)])
    factor = payload_factor(t) if payload_factor is not None else np.ones_like(t)
    history.update({"t": t, "m": estimates[:, 0], "I": estimates[:, 1],
                    "theta_FD": estimates[:, 2 + 8 * n:].max(axis=1),
                    "theta_FS": np.abs(estimates[:, 2:2 + 8 * n]).max(axis=1),
                    "m_true": factor * m, "I_true": factor * inertia, "estimates": estimates})
    return largest, history, gone_at


def identification(scenario: Scenario, variant: str = "composite", cycles: int = 2) -> dict:
    """m^ and I^ after `cycles` cycles of the reference, ideal sensing, no events: the
    composite law's goal (m^ within 5 %, I^ within 20 %)."""
    name = "paper" if variant == "robust" else variant
    document = variant_scenario(scenario, name, "ideal").model_dump(exclude={"source"})
    document["reference"]["period"] = document["reference"].get("period") or \
        document["timing"]["duration"]
    document["timing"]["duration"] = cycles * document["reference"]["period"]
    run = simulate(Scenario.from_dict(document, source=Path(scenario.source)),
                   "adaptive_robust" if variant == "robust" else registry.PAPER)
    final = run.metrics["final_estimates"]
    return {"variant": variant, "cycles": cycles, "m": final["m"], "I": final["I"],
            "m_error": final["m"] / scenario.payload.mass - 1,
            "I_error": final["I"] / scenario.payload.inertia - 1, "E_A": run.metrics["E_A"]}


def ideal_run(scenario: Scenario, variant: str) -> float:
    """E_A of the variant on the scenario as it is, ideal sensing (for paper_scara: the
    paper's experiment)."""
    if variant == "robust":
        return simulate(scenario, "adaptive_robust").metrics["E_A"]
    return simulate(variant_scenario(scenario, variant, "ideal"), registry.PAPER).metrics["E_A"]


def plot(results: list[SoakResult], scenario: Scenario, out: Path) -> list[Path]:
    """m^/m_true, I^/I_true and the largest theta^_FD over the run, one line per variant."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from apfc import figures  # matplotlib: not at `apfc --help`, which imports this module

    adaptive = [r for r in results if len(r.history["t"])]
    figure, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    # One colour per variant (tab20 has 20; the default cycle repeats after 10).
    colours = plt.get_cmap("tab20").colors
    for index, r in enumerate(adaptive):
        t = r.history["t"] / 60.0
        style = {"lw": 0.8, "label": r.controller, "color": colours[index % len(colours)]}
        if r.controller == variants.DEFAULT:  # the default law: the line to see first
            style.update(lw=1.6, color="tab:red", zorder=5, label=f"{r.controller} (default)")
        axes[0].plot(t, r.history["m"], **style)
        axes[1].plot(t, r.history["I"], **style)
        axes[2].semilogy(t, np.maximum(r.history["theta_FD"], 1e-6), **style)
    if adaptive:
        t = adaptive[0].history["t"] / 60.0
        axes[0].plot(t, adaptive[0].history["m_true"], "k--", lw=0.8, label="true")
        axes[1].plot(t, adaptive[0].history["I_true"], "k--", lw=0.8, label="true")
    axes[0].set_ylabel("m^ [kg]")
    axes[1].set_ylabel("I^ [kg m²]")
    axes[2].set_ylabel("max θ^_FD")
    axes[2].set_xlabel("time [min]")
    axes[0].legend(fontsize=7, ncol=4)
    sensing = results[0].sensing if results else ""
    axes[0].set_title(f"{scenario.name}: estimates over the soak ({sensing} sensing, "
                      f"payload event every {fmt(EVENT_PERIOD)} s)")
    # Runaway estimates would flatten the others: clip the view at 3x the rated load.
    for ax, truth in ((axes[0], scenario.payload.mass), (axes[1], scenario.payload.inertia)):
        low, high = ax.get_ylim()
        limit = 3 * RATED_LOAD_FACTOR * truth
        ax.set_ylim(max(low, -limit), min(high, limit))
    figure.tight_layout()
    return figures.save(figure, out, formats=("png",))


def format_table(rows: list[dict], pid_variation: float | None) -> str:
    width = max(len("controller"), *(len(r["controller"]) for r in rows))
    head = (f"{'controller':{width}s} {'E_A mean':>10s} {'last 10 min':>11s} {'last/best':>9s} "
            f"{'TV/PID':>7s} {'max m^':>8s} {'max I^':>9s} {'max FS':>8s} {'max FD':>8s} "
            f"{'wall s':>7s} {'cpu s':>7s} status")
    lines = [head]
    for r in rows:
        big = r["largest"]
        tv = r["torque_variation"] / pid_variation if pid_variation else float("nan")
        number = lambda x: fmt(x, 3) if x is not None else "-"  # noqa: E731
        lines.append(
            f"{r['controller']:{width}s} {number(r['E_A_mean']):>10s} "
            f"{number(r['E_A_last_window']):>11s} {number(r['last_over_best']):>9s} "
            f"{fmt(tv, 3):>7} {number(big.get('m')):>8s} {number(big.get('I')):>9s} "
            f"{number(big.get('theta_FS')):>8s} {number(big.get('theta_FD')):>8s} "
            f"{fmt(r['wall_time']):>7} {fmt(r['cpu_time']):>7} "
            + (r.get("status", "ok") if r["diverged_at"] is None
               else f"diverged at {fmt(r['diverged_at'])} s"))
    # whether each run's plant met its tolerance (docs/method.md §2.1)
    lines += ["plant, " + r["controller"] + ": " + tolerance_summary(r["plant_tolerance"])
              for r in rows if r.get("plant_tolerance")]
    return "\n".join(lines)


def configure(parser) -> None:
    parser.add_argument("scenario", help="scenario TOML")
    parser.add_argument("--hours", type=float, default=1.0, help="simulated hours")
    parser.add_argument("--sensing", default="coarse", choices=SENSING,
                        help="the [sensing] preset (apfc.scenario.shipped.SENSING_PRESETS)")
    parser.add_argument("--controllers", default="all",
                        help=f"comma-separated, from {', '.join(CONTROLLERS)}; all: every one")
    parser.add_argument("--identify", action="store_true", default=None,
                        help="instead, ideal sensing: each variant's E_A on the scenario "
                             "and its m^, I^ after two cycles")
    parser.add_argument("--out", default=None, help="directory (default out/soak-SCENARIO-SENSING)")
    parser.add_argument("--figure", default=None, help="estimates plot (default OUT/estimates.png)")
    parser.add_argument("--warmup", action="store_true", default=None,
                        help="instead, the warm-up soak (docs/drift.md): from a cold start "
                             "with the published joint warm-up, the controllers "
                             "pid,model_based,friction_feedforward,paper,recommended (or "
                             "--controllers), and the recommended law on the warm friction")
    parser.add_argument("--show-variant", default=None, metavar="NAME",
                        help="instead, print the scenario's [controllers.adaptive] table with "
                             "the adaptive variant NAME (e.g. recommended) for --sensing, to "
                             "paste into the scenario in place of its own")


def identify_table(scenario: Scenario, names: list[str], every: bool) -> None:
    """`soak --identify`: ideal sensing, no events, no torque limits: each adaptive
    variant's E_A on the scenario as it is (the paper's experiment for paper_scara) and its
    m^, I^ after two cycles. Baselines have no estimates: skipped (an error when named)."""
    adaptive = [name for name in names if name in variants.NAMES]
    baselines = [name for name in names if name not in variants.NAMES]
    if baselines and not every:
        raise ValueError(f"--identify: {', '.join(baselines)} adapt(s) no estimates; name "
                         f"adaptive variants ({', '.join(variants.NAMES)})")
    width = max(len("variant"), *(len(v) for v in adaptive))
    print(f"{'variant':{width}s} {'E_A':>10s} {'m^ (2 cycles)':>22s} {'I^ (2 cycles)':>24s}")
    for variant in adaptive:
        one = ideal_run(scenario, variant)
        r = identification(scenario, variant)
        print(f"{variant:{width}s} {fmt(one):>10} {fmt(r['m']):>10} "
              f"({fmt(100 * r['m_error'], 3, signed=True):>6} %) "
              f"{fmt(r['I']):>12} ({fmt(100 * r['I_error'], 3, signed=True):>6} %)")


def soak_all(scenario: Scenario, names: list[str], sensing: str, hours: float, tau_max,
             progress: bool | None = None, file=None) -> list[SoakResult]:
    """soak() for each controller in turn, with a tqdm bar per controller (on `file`,
    default stderr) whose total is the soak's simulated duration in s, advanced with the
    simulated time as the C++ loop reports it (about every simulated second); its rate is
    the simulated seconds per wall second. progress None: when stderr is a terminal."""
    import sys

    from tqdm import tqdm

    show = sys.stderr.isatty() if progress is None else progress
    duration = soak_duration(scenario, hours)
    results = []
    for index, name in enumerate(names, start=1):
        # unit_scale: tqdm prints n and total to 3 significant digits (3.6k), no float noise
        with tqdm(total=duration, unit=" sim s", unit_scale=True, disable=not show, file=file,
                  desc=f"soak {index}/{len(names)} {name}", leave=True) as bar:
            def advance(t, bar=bar):
                bar.update(t - bar.n)
            result = soak(scenario, name, sensing, hours, tau_max, progress=advance)
            bar.set_postfix_str("diverged" if result.diverged_at is not None else "ok")
        results.append(result)
    return results


def run(args) -> int:
    """Soak the controllers for --hours simulated hours; print the table, write JSON and plot."""
    scenario = Scenario.from_toml(args.scenario)
    if args.show_variant:
        print(variant_table(scenario, args.show_variant, args.sensing))
        return 0
    names = list(CONTROLLERS) if args.controllers == "all" else \
        [name.strip() for name in args.controllers.split(",") if name.strip()]
    unknown = sorted(set(names) - set(CONTROLLERS))
    if unknown:
        raise ValueError(f"unknown controller(s) {', '.join(unknown)}; known: {', '.join(CONTROLLERS)}")
    if args.identify:
        identify_table(scenario, names, args.controllers == "all")
        return 0
    if args.warmup:
        return warmup_run(scenario, args, None if args.controllers == "all" else names)
    out = Path(args.out or f"out/soak-{scenario.name}-{args.sensing}")
    out.mkdir(parents=True, exist_ok=True)
    tau_max = torque_limits(scenario)
    results = soak_all(scenario, names, args.sensing, args.hours, tau_max)
    rows = [r.summary() for r in results]
    pid = next((r["torque_variation"] for r in rows if r["controller"] == "pid"), None)
    print(format_table(rows, pid))
    document = {"scenario": scenario.name, "sensing": args.sensing, "hours": args.hours,
                "tau_max": tau_max.tolist(), "payload_factors": PAYLOAD_FACTORS,
                "event_period": EVENT_PERIOD, "rows": rows}
    (out / "soak.json").write_text(json.dumps(document, indent=2))
    print(f"wrote {out / 'soak.json'}")
    for path in plot(results, scenario, Path(args.figure) if args.figure else out / "estimates.png"):
        print(f"wrote {path}")
    return 0


def warmup_run(scenario: Scenario, args, names: list[str] | None) -> int:
    """`apfc soak --warmup`: apfc.studies.warmup_soak on the scenario; prints the table
    and the goals, writes OUT/warmup.json."""
    from apfc.studies import warmup_soak

    document = warmup_soak.arm(scenario, args.sensing, args.hours,
                               names or warmup_soak.CONTROLLERS, progress=True)
    document["goals"] = warmup_soak.goals(document)
    rows = document["rows"]
    pid = next((r["torque_variation"] for r in rows if r["controller"] == "pid"), None)
    print(format_table(rows, pid))
    print("\n".join(warmup_soak.goal_lines(document)))
    out = Path(args.out or f"out/warmup-{scenario.name}-{args.sensing}")
    out.mkdir(parents=True, exist_ok=True)
    (out / "warmup.json").write_text(json.dumps(document, indent=1))
    print(f"wrote {out / 'warmup.json'}")
    return 0
