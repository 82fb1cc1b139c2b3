"""The soak run of the adaptation laws (docs/method.md §9): `apfc soak SCENARIO [--hours H]`.

The scenario's reference repeats for H simulated hours under sensing (quantized positions,
a backward-difference velocity through a first-order filter), torque limits and a payload
event every 30 s. Each controller (PID, model-based, and the adaptive law in named
variants) runs the same hour; the table gives E_A per 10-minute window, the torque's total
variation against the PID's, the largest value of every estimate and the wall time.

Until the loop's own sensing (issue 9) is merged, the sensing is emulated by
_core.SensedController around the controller, in the C++ loop; the run is split at the
payload events (one run_closed_loop call per 30 s, the plant and controller carrying their
state; the sample at each split is stepped twice by the controller, once per call).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from apfc import _core, controllers
from apfc.scenario import Scenario
from apfc.simulation import RUNAWAY_SPEED, build_controller

# Encoder resolution of the revolute joints in bits per turn, the prismatic joints'
# resolution [m], and the velocity filter's cutoff [Hz]. "coarse" is the sensing of the
# real-world-loop issue (14-bit link encoders, 200 Hz); "good" a 20-bit encoder.
SENSING = {
    "ideal": None,
    "good": {"bits": 20, "prismatic_resolution": 1e-7, "filter_cutoff": 500.0},
    "coarse": {"bits": 14, "prismatic_resolution": 1e-5, "filter_cutoff": 200.0},
}
# The true payload is scaled by these factors in turn, one every event period (the first
# period carries the scenario's payload): half, one and a half, dropped, back.
PAYLOAD_FACTORS = (1.0, 0.5, 1.5, 0.0)
EVENT_PERIOD = 30.0  # s
WINDOW = 600.0  # s, the E_A windows
TORQUE_LIMIT_FACTOR = 1.5  # tau_max = 1.5 x the model-based peak |tau| on one ideal cycle
RATED_LOAD_FACTOR = 2.0  # the box: m^ <= 2 m, I^ <= 2 I (the arm's rated load)
CONTROLLERS = ("pid", "model_based", "paper", "robust", "projection", "sigma", "e_mod",
               "desired", "dead_zone", "composite", "recommended")


def resolution(scenario: Scenario, sensing: str) -> np.ndarray:
    """Encoder resolution per joint (0 for ideal sensing)."""
    robot = scenario.robot_model()
    spec = SENSING[sensing]
    if spec is None:
        return np.zeros(robot.nv)
    model = robot.pinocchio_model()
    kinds = [model.joints[i].shortname() for i in range(1, model.njoints)]
    return np.array([spec["prismatic_resolution"] if "P" in kind.replace("JointModel", "")[:1]
                     else 2 * np.pi / 2 ** spec["bits"] for kind in kinds])


def variant_modifications(scenario: Scenario, name: str, sensing: str) -> dict:
    """The [controllers.adaptive] overrides of the named adaptive variant.

    The box comes from physics and the arm's rating (RATED_LOAD_FACTOR times the nominal
    payload), theta_FD in [0, D_FM] and |theta_FS| <= 4 D_FM / v_sw; the leakage rates are
    sigma gamma = 0.01 /s toward 0; the dead zone follows the documented rule
    (controllers.dead_zone_width); composite uses T_f = 0.1 s and R = 10/K_S (the
    best of R in {1, 3, 10, 100}/K_S x T_f in {0.02, 0.1, 0.2} s for the two-cycle goal)."""
    robot = scenario.robot_model()
    n = robot.nv
    a, c = scenario.controllers.adaptive, scenario.controllers
    D_FM = controllers.per_joint(a.D_FM, n, "D_FM")
    v_sw = controllers.per_joint_rows(a.v_sw, n, 2, "v_sw").min(axis=1)
    K_S = controllers.per_joint(c.K_S, n, "K_S")
    Lambda = controllers.per_joint(c.Lambda, n, "Lambda")
    m, inertia = scenario.payload.mass, scenario.payload.inertia
    box = {"m_bounds": [0.0, RATED_LOAD_FACTOR * m], "I_bounds": [0.0, RATED_LOAD_FACTOR * inertia],
           "theta_FD_bounds": [0.0, D_FM.tolist()],
           "theta_FS_bounds": [(-4 * D_FM / v_sw).tolist(), (4 * D_FM / v_sw).tolist()]}
    rate = 0.01
    sigma = {"sigma_m": rate / max(a.gamma_m, 1e-300), "sigma_I": rate / max(a.gamma_I, 1e-300),
             "sigma_FS": rate / max(float(np.max(a.Gamma_FS)), 1e-300),
             "sigma_FD": rate / max(float(np.max(a.Gamma_FD)), 1e-300)}
    spec = SENSING[sensing]
    zone = (np.zeros(n) if spec is None else controllers.dead_zone_width(
        resolution(scenario, sensing), Lambda, scenario.timing.control_period,
        spec["filter_cutoff"]))
    composite = {"composite": True, "composite_time_constant": 0.1,
                 "composite_weight": (10.0 / K_S).tolist()}
    variants = {
        "paper": {},
        "robust": {},  # the "robust" law of docs/method.md §6 (build_controller's adaptive_robust)
        "projection": box,
        "sigma": {**box, "leakage": "sigma", **sigma},
        "e_mod": {**box, "leakage": "e", **sigma},
        "desired": {**box, "regressor": "desired"},
        "dead_zone": {**box, "dead_zone": zone.tolist()},
        "composite": {**box, **composite},
        # desired compensation + the box + composite adaptation: see docs/method.md §9 for
        # why (the dead zone of the rule costs more tracking than it saves under 14 bits).
        "recommended": {**box, "regressor": "desired", **composite},
    }
    if name not in variants:
        raise ValueError(f"unknown adaptive variant {name!r}; known: {', '.join(variants)}")
    return variants[name]


def variant_scenario(scenario: Scenario, name: str, sensing: str) -> Scenario:
    """The scenario with [controllers.adaptive] set to the variant (validated again)."""
    document = scenario.model_dump(exclude={"source"})
    overrides = variant_modifications(scenario, name, sensing)
    document["controllers"]["adaptive"] = {
        key: value for key, value in {**document["controllers"]["adaptive"], **overrides}.items()
        if value is not None}
    return Scenario.from_dict(document, source=Path(scenario.source) if scenario.source else None)


def torque_limits(scenario: Scenario) -> np.ndarray:
    """TORQUE_LIMIT_FACTOR x the per-joint peak |tau| of the model-based controller on one
    cycle of the reference with ideal sensing (a limit the arm's motors would have)."""
    from apfc.simulation import simulate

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
    torque_variation: float
    largest: dict
    history: dict = field(repr=False)  # every second: t, m, I, max theta_FD, max |theta_FS|, m_true, I_true

    def summary(self) -> dict:
        windows = np.asarray(self.window_E_A)
        return {"controller": self.controller, "sensing": self.sensing, "hours": self.hours,
                "diverged_at": self.diverged_at, "wall_time": self.wall_time,
                "cpu_time": self.cpu_time,
                "E_A_last_window": float(windows[-1]) if windows.size else None,
                "E_A_best_window": float(windows.min()) if windows.size else None,
                "last_over_best": float(windows[-1] / windows.min()) if windows.size else None,
                "E_A_mean": float(windows.mean()) if windows.size else None,
                "torque_variation": self.torque_variation, "largest": self.largest,
                "window_E_A": self.window_E_A}


def soak(scenario: Scenario, controller: str, sensing: str = "coarse", hours: float = 1.0,
         tau_max: np.ndarray | None = None) -> SoakResult:
    """One controller for `hours` simulated hours (see the module's docstring)."""
    if sensing not in SENSING:
        raise ValueError(f"unknown sensing {sensing!r}; known: {', '.join(SENSING)}")
    if not hours > 0:
        raise ValueError(f"--hours must be > 0, got {hours}")
    robot = scenario.robot_model()
    n = robot.nv
    dt = scenario.timing.control_period
    if controller in ("pid", "model_based"):
        law = build_controller(scenario, controller)
    elif controller == "robust":
        law = build_controller(scenario, "adaptive_robust")
    else:
        law = build_controller(variant_scenario(scenario, controller, sensing), "adaptive")
    tau_max = torque_limits(scenario) if tau_max is None else tau_max
    spec = SENSING[sensing]
    sensed = _core.SensedController(law, resolution(scenario, sensing),
                                    spec["filter_cutoff"] if spec else 0.0, tau_max, dt)
    reference = scenario.reference_samples()
    period = len(reference.q) - 1  # the last sample of a cycle is the next one's first
    m, inertia = scenario.payload.mass, scenario.payload.inertia
    offset = np.asarray(scenario.robot.payload_offset, float)
    plant = _core.PinocchioPlant(robot.core, m, inertia,
                                 [f.core for f in scenario.friction_models()],
                                 scenario.timing.plant_step)
    plant.reset(reference.q[0], np.zeros(n))

    chunk = int(round(EVENT_PERIOD / dt))
    chunks = int(np.ceil(hours * 3600.0 / EVENT_PERIOD))
    per_window = int(round(WINDOW / EVENT_PERIOD))
    error_sums, variation, last_tau = [], 0.0, None
    largest = {"m": 0.0, "I": 0.0, "theta_FS": 0.0, "theta_FD": 0.0}
    history = {k: [] for k in ("t", "m", "I", "theta_FD", "theta_FS", "m_true", "I_true")}
    diverged_at = None
    start, cpu_start = time.perf_counter(), time.process_time()
    for c in range(chunks):
        factor = PAYLOAD_FACTORS[c % len(PAYLOAD_FACTORS)]
        plant.set_payload(factor * m, factor * inertia, offset)
        index = (c * chunk + np.arange(chunk + 1)) % period
        try:
            log = _core.run_closed_loop(plant, sensed, reference.q[index], reference.v[index],
                                        reference.a[index], dt, scenario.timing.substeps,
                                        RUNAWAY_SPEED, None)
        except _core.SimulationDiverged as error:
            diverged_at = c * EVENT_PERIOD + float(getattr(error, "time", 0.0) or 0.0)
            break
        e = np.asarray(log["q"])[:chunk] - np.asarray(log["q_d"])[:chunk]
        error_sums.append(float(np.abs(e).sum()) * dt)
        tau = np.asarray(log["tau"])[:chunk]
        if last_tau is not None:
            variation += float(np.abs(tau[0] - last_tau).sum())
        variation += float(np.abs(np.diff(tau, axis=0)).sum())
        last_tau = tau[-1]
        estimates = np.asarray(log["estimates"])[:chunk]
        if estimates.shape[1]:
            fs = estimates[:, 2:2 + 8 * n]
            fd = estimates[:, 2 + 8 * n:]
            if not np.all(np.isfinite(estimates)):
                diverged_at = c * EVENT_PERIOD
                break
            for key, values in (("m", estimates[:, 0]), ("I", estimates[:, 1]),
                                ("theta_FS", fs), ("theta_FD", fd)):
                largest[key] = max(largest[key], float(np.abs(values).max()))
            step = int(round(1.0 / dt))
            history["t"].extend((c * chunk + np.arange(0, chunk, step)) * dt)
            history["m"].extend(estimates[::step, 0])
            history["I"].extend(estimates[::step, 1])
            history["theta_FD"].extend(fd[::step].max(axis=1))
            history["theta_FS"].extend(np.abs(fs[::step]).max(axis=1))
            history["m_true"].extend([factor * m] * len(estimates[::step]))
            history["I_true"].extend([factor * inertia] * len(estimates[::step]))
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    sums = np.asarray(error_sums)
    full = len(sums) // per_window
    windows = [float(sums[w * per_window:(w + 1) * per_window].sum() / (n * WINDOW))
               for w in range(full)]
    if not windows and len(sums):  # shorter than one window: the whole run is one window
        windows = [float(sums.sum() / (n * len(sums) * EVENT_PERIOD))]
    return SoakResult(controller, sensing, hours, diverged_at, wall, cpu, windows, variation,
                      largest if law.num_estimates else {},
                      {k: np.asarray(v, float) for k, v in history.items()})


def identification(scenario: Scenario, variant: str = "composite", cycles: int = 2) -> dict:
    """m^ and I^ after `cycles` cycles of the reference, ideal sensing, no events: the
    composite law's goal (m^ within 5 %, I^ within 20 %)."""
    from apfc.simulation import simulate

    name = "paper" if variant == "robust" else variant
    document = variant_scenario(scenario, name, "ideal").model_dump(exclude={"source"})
    document["reference"]["period"] = document["reference"].get("period") or \
        document["timing"]["duration"]
    document["timing"]["duration"] = cycles * document["reference"]["period"]
    run = simulate(Scenario.from_dict(document, source=Path(scenario.source)),
                   "adaptive_robust" if variant == "robust" else "adaptive")
    final = run.metrics["final_estimates"]
    return {"variant": variant, "cycles": cycles, "m": final["m"], "I": final["I"],
            "m_error": final["m"] / scenario.payload.mass - 1,
            "I_error": final["I"] / scenario.payload.inertia - 1, "E_A": run.metrics["E_A"]}


def ideal_run(scenario: Scenario, variant: str) -> float:
    """E_A of the variant on the scenario as it is, ideal sensing (for paper_scara: the
    paper's experiment)."""
    from apfc.simulation import simulate

    if variant == "robust":
        return simulate(scenario, "adaptive_robust").metrics["E_A"]
    return simulate(variant_scenario(scenario, variant, "ideal"), "adaptive").metrics["E_A"]


def plot(results: list[SoakResult], scenario: Scenario, out: Path) -> list[Path]:
    """m^/m_true, I^/I_true and the largest theta^_FD over the run, one line per variant."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from apfc import figures

    adaptive = [r for r in results if len(r.history["t"])]
    figure, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for r in adaptive:
        t = r.history["t"] / 60.0
        axes[0].plot(t, r.history["m"], lw=0.8, label=r.controller)
        axes[1].plot(t, r.history["I"], lw=0.8, label=r.controller)
        axes[2].semilogy(t, np.maximum(r.history["theta_FD"], 1e-6), lw=0.8, label=r.controller)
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
                      f"payload event every {EVENT_PERIOD:g} s)")
    # Runaway estimates would flatten the others: clip the view at 3x the rated load.
    for ax, truth in ((axes[0], scenario.payload.mass), (axes[1], scenario.payload.inertia)):
        low, high = ax.get_ylim()
        limit = 3 * RATED_LOAD_FACTOR * truth
        ax.set_ylim(max(low, -limit), min(high, limit))
    figure.tight_layout()
    return figures.save(figure, out, formats=("png",))


def format_table(rows: list[dict], pid_variation: float | None) -> str:
    head = (f"{'controller':12s} {'E_A mean':>10s} {'last 10 min':>11s} {'last/best':>9s} "
            f"{'TV/PID':>7s} {'max m^':>8s} {'max I^':>9s} {'max FS':>8s} {'max FD':>8s} "
            f"{'wall s':>7s} {'cpu s':>7s} status")
    lines = [head]
    for r in rows:
        big = r["largest"]
        tv = r["torque_variation"] / pid_variation if pid_variation else float("nan")
        fmt = lambda x: f"{x:.3g}" if x is not None else "-"  # noqa: E731
        lines.append(
            f"{r['controller']:12s} {fmt(r['E_A_mean']):>10s} {fmt(r['E_A_last_window']):>11s} "
            f"{fmt(r['last_over_best']):>9s} {tv:7.2f} {fmt(big.get('m')):>8s} "
            f"{fmt(big.get('I')):>9s} {fmt(big.get('theta_FS')):>8s} "
            f"{fmt(big.get('theta_FD')):>8s} {r['wall_time']:7.1f} {r['cpu_time']:7.1f} "
            + ("ok" if r["diverged_at"] is None else f"diverged at {r['diverged_at']:.1f} s"))
    return "\n".join(lines)


def configure(parser) -> None:
    parser.add_argument("scenario", help="scenario TOML")
    parser.add_argument("--hours", type=float, default=1.0, help="simulated hours")
    parser.add_argument("--sensing", default="coarse", choices=tuple(SENSING),
                        help="emulated sensing preset (see SENSING in apfc.soak)")
    parser.add_argument("--controllers", default="all",
                        help=f"comma-separated, from {', '.join(CONTROLLERS)}; all: every one")
    parser.add_argument("--identify", action="store_true", default=None,
                        help="instead, ideal sensing: each variant's E_A on the scenario "
                             "and its m^, I^ after two cycles")
    parser.add_argument("--out", default=None, help="directory (default out/soak-SCENARIO-SENSING)")
    parser.add_argument("--figure", default=None, help="estimates plot (default OUT/estimates.png)")


def run(args) -> int:
    """Soak the controllers for --hours simulated hours; print the table, write JSON and plot."""
    scenario = Scenario.from_toml(args.scenario)
    if args.identify:
        # Ideal sensing, no events, no torque limits: E_A on the scenario as it is (the
        # paper's experiment for paper_scara) and m^, I^ after two cycles.
        print(f"{'variant':12s} {'E_A':>10s} {'m^ (2 cycles)':>22s} {'I^ (2 cycles)':>24s}")
        for variant in CONTROLLERS[2:]:
            one = ideal_run(scenario, variant)
            r = identification(scenario, variant)
            print(f"{variant:12s} {one:10.4g} {r['m']:10.4f} ({100 * r['m_error']:+6.1f} %) "
                  f"{r['I']:12.6f} ({100 * r['I_error']:+6.1f} %)")
        return 0
    names = list(CONTROLLERS) if args.controllers == "all" else \
        [name.strip() for name in args.controllers.split(",") if name.strip()]
    unknown = sorted(set(names) - set(CONTROLLERS))
    if unknown:
        raise ValueError(f"unknown controller(s) {', '.join(unknown)}; known: {', '.join(CONTROLLERS)}")
    out = Path(args.out or f"out/soak-{scenario.name}-{args.sensing}")
    out.mkdir(parents=True, exist_ok=True)
    tau_max = torque_limits(scenario)
    results = [soak(scenario, name, args.sensing, args.hours, tau_max) for name in names]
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
