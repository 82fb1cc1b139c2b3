"""Running an experiment: `simulate(experiment, controller, plant)` builds the controller
in the C++ core and the plant, runs the closed loop, and returns a Result with the logs and
the metrics. The loop (sensing, actuation, payload events, divergence checks, logs) is
the C++ one (`_core.run_closed_loop`, GIL released), for either C++ plant: "pinocchio"
(`_core.PinocchioPlant`) or "mujoco" (`_core.MujocoPlant`, built by apfc.simulation.mujoco_plant).
`build_plant` and `closed_loop` are its two halves, for a study that steps the plant itself or
keeps every k-th instant of an hour (the layer the studies use instead of `_core`)."""

from __future__ import annotations

import json
import typing
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from apfc import _core
from apfc.controllers import registry
from apfc.controllers import per_joint
from apfc.simulation.metrics import (event_metrics, friction_share, friction_tracking_at_end,
                                     saturation_share, tracking_metrics)
from apfc.errors import ScenarioError
from apfc.robot.units import fmt
from apfc.scenario import Experiment, Scenario, TimingSpec
from apfc.simulation.status import estimate_groups, largest_estimates, run_status
from apfc.trajectory import RepeatedReference

PLANTS = ("pinocchio", "mujoco")
# timing.plant_method's choices (§2, §2.1), as the schema declares them
PLANT_METHODS = typing.get_args(TimingSpec.model_fields["plant_method"].annotation)
RUNAWAY_SPEED = 1e3  # rad/s or m/s: beyond this a run counts as diverged

SimulationDiverged = _core.SimulationDiverged
"""Raised when a run diverges, on either plant (the MuJoCo plant raises a subclass). Its
`time` (s) and `joint` (index) say where; on the C++ loop its `log` holds the logs up to
the divergence (a dict of arrays, as `_core.run_closed_loop` returns), and from `simulate`
its `result` is the Result of those logs (without metrics)."""


def plant_method_order(method: str) -> int:
    """The order of accuracy of the plant step `method` (1 for semi_implicit_euler, 2 for
    rosenbrock2; docs/method.md §2.1), as the core declares it: what a convergence study's
    Richardson estimate needs."""
    if method not in PLANT_METHODS:
        raise ValueError(f"unknown plant method {method!r}; known: {', '.join(PLANT_METHODS)}")
    return int(_core.plant_method_order(method))


def __getattr__(name):  # CONTROLLERS: the registry's names now (apfc.controllers.registry)
    if name == "CONTROLLERS":
        return registry.names()
    raise AttributeError(f"module 'apfc.simulation' has no attribute {name!r}")


LOGS = ("t", "q", "v", "q_measured", "v_measured", "q_d", "tau", "tau_applied", "saturated",
        "rate_limited", "tau_F", "S", "V", "estimates", "z", "temperature", "friction_scales")


@dataclass
class Result:
    """One run: logs at the control instants, and metrics."""

    scenario: str
    controller: str
    plant: str
    joint_names: list[str]
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    q_d: np.ndarray
    tau: np.ndarray
    tau_F: np.ndarray
    S: np.ndarray
    V: np.ndarray
    estimates: np.ndarray  # (samples, 2 + 10 nv): m, I, theta_FS row-major, theta_FD row-major
    truth: dict
    metrics: dict = field(default_factory=dict)
    v_sw: list = field(default_factory=list)  # the adaptive controller's guess, per joint (+, -)
    # What the controller saw, what the plant got (q, v above are the true state; tau the
    # commanded torque). None on a loop that does not log them (the Python MuJoCo loop).
    q_measured: np.ndarray | None = None
    v_measured: np.ndarray | None = None
    tau_applied: np.ndarray | None = None
    saturated: np.ndarray | None = None     # 1 where the torque limit bound
    rate_limited: np.ndarray | None = None  # 1 where the rate limit bound
    z: np.ndarray | None = None  # the true LuGre bristle states (samples, nv)
    # The drifting friction's truth (docs/method.md §12.4), None without drift: each joint's
    # temperature (samples, nv) and the scales of its Fc, Fs, Fv, vs (samples, 4 nv).
    temperature: np.ndarray | None = None
    friction_scales: np.ndarray | None = None

    @property
    def e(self) -> np.ndarray:
        return self.q - self.q_d

    def estimate_history(self) -> dict[str, np.ndarray]:
        """m^, I^ (samples,), theta^_FS (samples, nv, 8), theta^_FD (samples, nv, 2)."""
        n = len(self.joint_names)
        if self.estimates.shape[1] == 0:
            return {}
        return {
            "m": self.estimates[:, 0],
            "I": self.estimates[:, 1],
            "theta_FS": self.estimates[:, 2:2 + 8 * n].reshape(-1, n, 8),
            "theta_FD": self.estimates[:, 2 + 8 * n:].reshape(-1, n, 2),
        }

    def friction_truth(self) -> dict | None:
        """The plant's true friction parameters over time (docs/method.md §12.4):
        {"Fc": {"positive": (samples, nv), "negative": ...}, "Fs": ..., "Fv": ..., "vs": ...},
        each the nominal value (truth["friction"]) times its logged scale. None without drift."""
        if self.friction_scales is None or "friction" not in self.truth:
            return None
        from apfc.scenario.friction_drift import truth_from_nominal

        return truth_from_nominal(self.truth["friction"], self.friction_scales)

    def save(self, directory) -> list[Path]:
        """Write <scenario>_<controller>.npz (all logs) and .json (the metrics)."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        stem = directory / f"{self.scenario}_{self.controller}_{self.plant}"
        arrays = {name: getattr(self, name) for name in LOGS if getattr(self, name) is not None}
        np.savez_compressed(stem.with_suffix(".npz"), joint_names=np.array(self.joint_names),
                            **arrays)
        summary = {"scenario": self.scenario, "controller": self.controller, "plant": self.plant,
                   "joint_names": self.joint_names, "metrics": self.metrics, "truth": self.truth}
        stem.with_suffix(".json").write_text(json.dumps(summary, indent=2))
        return [stem.with_suffix(".npz"), stem.with_suffix(".json")]


def build_controller(experiment: Experiment | Scenario, name: str):
    """The C++ controller `name` with the experiment's gains."""
    return _experiment(experiment).controller(name)


def _experiment(experiment: Experiment | Scenario) -> Experiment:
    if isinstance(experiment, Scenario):
        return experiment.build()
    if not isinstance(experiment, Experiment):
        raise ValueError(f"simulate needs an Experiment or a Scenario, got {type(experiment).__name__}")
    return experiment


def simulate(experiment: Experiment | Scenario, controller: str = registry.DEFAULT,
             plant: str | None = None) -> Result:
    """Run `controller` (apfc.controllers.registry; default: the default law "adaptive") on a plant
    from rest at q_d(0): `plant` is "pinocchio" (the C++ plant) or "mujoco"
    (apfc.simulation.mujoco_plant: MuJoCo with the same friction step); None takes the scenario's
    `plant` field. The metrics hold the run's status (apfc.simulation.status). A Scenario is built
    first (Scenario.build()). Raises apfc.SimulationDiverged (naming the time and the
    joint, with the logs up to it) if the run diverges, on either plant."""
    experiment = _experiment(experiment)
    plant = plant or experiment.plant
    if plant not in PLANTS:
        raise ValueError(f"unknown plant {plant!r}; known: {', '.join(PLANTS)}")
    robot = experiment.robot
    reference = experiment.reference
    timing = experiment.timing
    payload = experiment.payload
    check_run_size(experiment)
    law = experiment.controller(controller)
    adaptive = registry.get(controller).adaptive
    truth = (payload.mass, payload.inertia, experiment.true_theta_FS, experiment.true_theta_FD)

    plant_model = build_plant(experiment, plant)
    try:
        log = _core.run_closed_loop(
            plant_model, law, reference.q, reference.v, reference.a, timing.control_period,
            timing.substeps, RUNAWAY_SPEED, truth if adaptive else None,
            sensing=experiment.sensing, actuation=experiment.actuation,
            payload_events=list(experiment.payload_events))
    except SimulationDiverged as error:
        # What led there: the logs up to the divergence, as a Result without metrics.
        error.result = _result(experiment, controller, plant, error.log)
        raise

    _raise_if_not_finite(experiment, controller, plant, log)
    result = _result(experiment, controller, plant, log)
    if adaptive:
        result.v_sw = experiment.v_sw.tolist()
    result.metrics = run_metrics(experiment, result)
    history = result.estimate_history()
    if history:
        result.metrics["final_estimates"] = {
            "m": float(history["m"][-1]), "I": float(history["I"][-1]),
            "m_true": payload.mass, "I_true": payload.inertia,
            "theta_FS": history["theta_FS"][-1].tolist(),
            "theta_FS_true": experiment.true_theta_FS.tolist(),
            "theta_FD": history["theta_FD"][-1].tolist(),
        }
    if history and experiment.friction_drift is not None:  # docs/method.md §7.2, §12
        result.metrics["friction_tracking"] = friction_tracking_at_end(result, experiment)
    if timing.plant_tolerance is not None:  # whether the plant met it (docs/method.md §2.1)
        result.metrics["plant_tolerance"] = tolerance_report(plant_model, timing.plant_tolerance)
    # A run that finished but lost tracking says so (apfc.simulation.status, docs/method.md §8).
    status, why = run_status(experiment.scenario, result.metrics["per_joint"]["E_A"],
                             _largest_estimates(log, result, robot.nv))
    result.metrics["status"], result.metrics["status_reason"] = status, why
    return result


def tolerance_report(plant, tolerance: float) -> dict:
    """What the plant's tolerance did since its reset (_core.StepTally): the substeps, the
    Rosenbrock steps they took, how many substeps were kept above the tolerance at the finest
    split (2^6 steps: there the run is less accurate than the tolerance asks), and the
    largest scaled error estimate (2.1e) kept, a multiple of the tolerance."""
    tally = plant.step_tally
    return {"tolerance": tolerance, "substeps": tally.substeps, "steps": tally.steps,
            "missed": tally.missed, "worst_error": tally.worst_error}


def tolerance_summary(report: dict) -> str:
    """tolerance_report in words: met at every substep, or missed at how many."""
    done = f"{report['substeps']} substeps in {report['steps']} Rosenbrock steps"
    tolerance = f"plant_tolerance {fmt(report['tolerance'])}"
    if report["missed"] == 0:
        return f"{tolerance} met at every substep ({done})"
    return (f"{tolerance} NOT met at {report['missed']} of {done}, even at 64 steps a "
            f"substep (largest error estimate {fmt(report['worst_error'], 3)} x the tolerance): "
            "there the run is less accurate than it asks; a smaller timing.plant_step splits "
            "further (docs/method.md §2.1)")


def velocity_lag(experiment: Experiment | Scenario) -> np.ndarray:
    """Per joint, the DC group delay [s] of the velocity estimate the scenario's [sensing]
    gives its controllers (docs/method.md §9.2: half a period for the backward difference,
    1/2 + a/(1 - a) periods for the filter; 0 without a [sensing] table): what
    velocity_lag_compensation multiplies the reference's acceleration by."""
    experiment = _experiment(experiment)
    sensing = _core.Sensing(experiment.sensing, experiment.robot.nv,
                            experiment.timing.control_period)
    return np.array(sensing.lag)


def build_plant(experiment: Experiment | Scenario, plant: str = "pinocchio"):
    """The experiment's plant, as `simulate` runs it, at rest at q_d(0): "pinocchio"
    (_core.PinocchioPlant) or "mujoco" (apfc.simulation.mujoco_plant), with the true payload
    and friction, the timing's plant step, method and tolerance, and the friction drift
    (docs/method.md §12) if the scenario has one. For a caller that steps the plant itself
    (plant.substep(tau), plant.q, plant.v, plant.friction_torque) or runs it with
    `closed_loop`. A Scenario is built first."""
    experiment = _experiment(experiment)
    if plant not in PLANTS:
        raise ValueError(f"unknown plant {plant!r}; known: {', '.join(PLANTS)}")
    robot, payload, timing = experiment.robot, experiment.payload, experiment.timing
    friction = [lugre.core for lugre in experiment.friction]
    if plant == "mujoco":
        from apfc.simulation import mujoco_plant
        model = mujoco_plant.build_plant(robot, payload.mass, payload.inertia, friction,
                                         timing.plant_step, method=timing.plant_method)
    else:
        model = _core.PinocchioPlant(robot.core, payload.mass, payload.inertia,
                                     friction, timing.plant_step, timing.plant_method)
    if timing.plant_tolerance is not None:
        model.tolerance = timing.plant_tolerance
    if experiment.friction_drift is not None:
        model.set_friction_drift(experiment.friction_drift)  # docs/method.md §12
    reference = experiment.reference  # a repeated one starts where its cycle does (untiled)
    start = (reference.cycle if isinstance(reference, RepeatedReference) else reference).q[0]
    model.reset(start, np.zeros(robot.nv))
    return model


def closed_loop(experiment: Experiment, law, plant, *, log_every: int = 1, truth=None,
                statistics_window: int = 0, progress=None) -> dict:
    """The C++ closed loop (_core.run_closed_loop, GIL released) of `law` (a controller:
    Experiment.controller(name)) on `plant` (build_plant) from the plant's current state,
    with the scenario's sensing, actuation and payload events, over the whole reference.
    A repeated reference (an hour of cycles) runs from its one cycle, which the loop
    repeats, so the hour is never tiled. Keeps every `log_every`-th instant (0: none);
    `truth`, `statistics_window` and `progress` as in _core.run_closed_loop. Returns the
    logs (a dict of arrays, with "statistics"), the raw form of simulate's Result; raises
    SimulationDiverged, with the logs up to the divergence."""
    if isinstance(log_every, bool) or not isinstance(log_every, int) or log_every < 0:
        raise ValueError(f"log_every must be a whole number >= 0, got {log_every!r}")
    reference, timing = experiment.reference, experiment.timing
    if isinstance(reference, RepeatedReference):
        rows = list(reference.one_cycle_rows())
    else:
        rows = [np.ascontiguousarray(x) for x in (reference.q, reference.v, reference.a)]
    return _core.run_closed_loop(
        plant, law, *rows, timing.control_period, timing.substeps, RUNAWAY_SPEED, truth,
        sensing=experiment.sensing, actuation=experiment.actuation,
        payload_events=list(experiment.payload_events), samples=len(reference),
        log_every=log_every, statistics_window=statistics_window, progress=progress)


def _largest_estimates(log: dict, result: Result, n: int) -> dict | None:
    """largest_estimates of the run: from the core's statistics, which hold max |estimate|
    over every instant (the logged ones: all of them here; the same numbers), else from
    the logs."""
    statistics = log.get("statistics")
    if statistics is not None and statistics["samples"] == len(result.estimates):
        return estimate_groups(statistics["largest_estimate"], n)
    return largest_estimates(result.estimates, n)


def run_bytes(experiment: Experiment) -> float:
    """About the memory one run holds: the reference at every control instant (t, q, v,
    a) and the logs (LOGS: 2 + 11 nv numbers a sample, and 2 + 10 nv estimates), 8 bytes
    each."""
    n = experiment.robot.nv
    drift = 5 * n if experiment.friction_drift is not None else 0  # temperature, scales
    return float(experiment.reference.n_samples) * ((1 + 3 * n) + (2 + 11 * n) + (2 + 10 * n)
                                                    + drift) * 8


def check_run_size(experiment: Experiment) -> None:
    """ScenarioError stating the size if the run's memory is over scenario.MAX_RUN_BYTES."""
    from apfc.scenario import MAX_RUN_BYTES, format_bytes

    size = run_bytes(experiment)
    if size > MAX_RUN_BYTES:
        source = experiment.scenario.source
        where = f"scenario '{source}'" if source else "scenario"
        raise ScenarioError(
            f"{where}: timing: {experiment.reference.n_samples} control instants of "
            f"{experiment.robot.nv} joints would take {format_bytes(size)} of logs and reference, "
            f"over the limit of {format_bytes(MAX_RUN_BYTES)}; shorten timing.duration or lengthen "
            "timing.control_period")


def _raise_if_not_finite(experiment: Experiment, controller: str, plant: str, log: dict) -> None:
    """A run whose logs hold a NaN or an inf has diverged numerically even if no speed ran
    away: SimulationDiverged at the first such sample, never a result with NaN metrics.
    The logs the C++ loop has checked already are skipped (_core_checked_logs)."""
    bad_rows = None
    checked = _core_checked_logs(log)
    for name in [name for name in LOGS_CHECKED if name not in checked]:
        values = np.asarray(log.get(name, np.zeros((0,))), dtype=float)
        with np.errstate(over="ignore", invalid="ignore"):
            # one pass: a NaN or an inf makes the sum non-finite (so may huge finite values,
            # which the row-wise check below then clears)
            if values.size == 0 or np.isfinite(values.sum()):
                continue
        finite = np.isfinite(values.reshape(len(values), -1)).all(axis=1)
        if not finite.all():
            first = int(np.argmin(finite))
            if bad_rows is None or first < bad_rows[0]:
                bad_rows = (first, name)
    if bad_rows is None:
        return
    row, name = bad_rows
    time = float(np.asarray(log["t"])[row])
    error = SimulationDiverged(f"{controller} on the {plant} plant: {name} is not finite at "
                               f"t = {time:g} s")
    error.time, error.joint, error.log = time, -1, log
    error.result = _result(experiment, controller, plant, log)
    raise error


# The logs _raise_if_not_finite checks, in this order (the first of two bad at one sample
# names it).
LOGS_CHECKED = ("q", "v", "tau", "tau_F", "S", "V", "estimates")


def _core_checked_logs(log: dict) -> tuple[str, ...]:
    """The logs the C++ loop has already found finite at every logged instant: q and v
    (it raises SimulationDiverged after any substep whose state is not finite:
    simulation.cpp's divergedJoint), and the estimates when its statistics, of every
    instant, cover every logged row and hold no infinity (an estimate that was ever
    not finite makes its largest |estimate| +inf). Checking them again was three
    quarters of the check's work (the estimates are 2 + 10 nv columns)."""
    statistics = log.get("statistics")
    estimates_checked = (statistics is not None
                         and statistics["samples"] == len(log.get("estimates", ()))
                         and bool(np.isfinite(statistics["largest_estimate"]).all()))
    return ("q", "v", "estimates") if estimates_checked else ("q", "v")


def _result(experiment: Experiment, controller: str, plant: str, log: dict) -> Result:
    payload = experiment.payload
    return Result(
        scenario=experiment.name, controller=controller, plant=plant,
        joint_names=experiment.robot.joint_names, truth={
            "m": payload.mass, "I": payload.inertia,
            "theta_FS": experiment.true_theta_FS.tolist(),
            "theta_FD": experiment.true_theta_FD.tolist(),
            **_nominal_friction(experiment)},
        **{key: np.asarray(value) for key, value in log.items() if key in LOGS})


def _nominal_friction(experiment: Experiment) -> dict:
    """With drift, truth["friction"]: the nominal parameters the logged scales multiply."""
    if experiment.friction_drift is None:
        return {}
    from apfc.scenario.friction_drift import nominal_parameters

    return {"friction": nominal_parameters(experiment.friction)}


def run_metrics(experiment: Experiment, result: Result) -> dict:
    """The metrics of one run (docs/method.md §8): E_A and the other tracking errors, the
    friction share, the saturated time share per joint, and with payload events E_A per
    segment and the re-convergence time after each event."""
    metrics = {
        **tracking_metrics(result.t, result.q, result.q_d),
        "friction_share": friction_share(result.t, result.tau_F, result.tau),
    }
    if result.saturated is not None:
        metrics["saturated_share"] = saturation_share(result.saturated).tolist()
    if experiment.payload_events:
        gains = experiment.scenario.controllers
        n = experiment.robot.nv
        band = per_joint(gains.adaptive.Phi, n, "Phi") / per_joint(gains.Lambda, n, "Lambda")
        metrics["events"] = event_metrics(
            result.t, result.q, result.q_d, [e.time for e in experiment.payload_events], band)
    return metrics
