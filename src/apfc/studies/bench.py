"""`apfc bench`: the cost of the core's hot paths, measured in one process in one run.

For each robot (the paper's SCARA and the Panda), as medians over repeats:

- ``rnea_us``: one pinocchio ``rnea`` on the arm, called from C++;
- ``controller_step_us``: one step of the adaptive controller, called from C++ (tracking
  error, regressors Y_R, Y_m, Y_I, adaptation (18), control law (17));
- ``recommended_step_us``: one step of the soak's recommended adaptive variant, the default
  law (desired regressor, composite adaptation of m, I and theta_FS with the least-squares
  gain in information form and the scaled forgetting, docs/method.md §9.5) on the same
  states; ``recommended_vs_controller`` its ratio to ``controller_step_us`` (the two
  alternate per repeat);
- ``least_squares_step_us`` and ``information_step_us``: the recommended variant with the
  other forms of the least-squares gain and the plain forgetting (covariance P, the
  recommended_covariance variant; information Omega = P^-1, §9.5), in the same
  alternation; ``least_squares_vs_controller`` and ``information_vs_controller`` their
  ratios to ``controller_step_us``;
- ``plant_substep_us``: one plant substep with the scenario's plant method and step
  (docs/method.md §2, §2.1; the shipped scenarios take rosenbrock2: two crba and bias
  passes, LuGre per joint, two Cholesky solves, integration);
- ``closed_loop_step_us``: a whole closed-loop run (``runClosedLoop``, logs included)
  divided by its number of plant substeps: one substep plus a share of the controller;
- ``mujoco_step_us``: MuJoCo's ``mj_step`` on the same arm with the same payload body, the
  same step and the ``implicitfast`` integrator, called as ``mj_step(m, d, nstep)`` so that
  the loop runs in C (no friction: MuJoCo has no LuGre);
- ``paper_run_ms``: one whole 2.2 s experiment through ``apfc.simulation.simulate``
  (the Python call: building the plant and controller, the core run, the metrics) on the
  robot's shipped scenario (``apfc.scenario.shipped.SCENARIOS``: the paper's for the SCARA, the
  same experiment for the Panda). ``paper_core_ms`` is the core run alone.
- ``mujoco_plant_substep_us`` and ``mujoco_bare_step_us``: a substep of the MuJoCo plant
  (``_core.MujocoPlant``: LuGre friction on every joint, its implicit coupling through
  ``dof_damping`` and ``qfrc_applied``, one ``mj_step``) against a bare ``mj_step`` on a copy
  of the same model (no damping, the torque as ``qfrc_applied``), one call per step from C++
  in both, alternating per repeat; their ratio is ``mujoco_friction_vs_bare``;
- ``substep_thermal_us`` and ``substep_thermal_vs_constant``: a plant substep (the
  scenario's plant) with the published warm-up's friction drift on (the joint thermal model
  and the parameters' temperature functions, docs/method.md §12, refreshed at the control
  instants under the refresh tolerance as in a run, its joints cooling from the warm state
  at the warm-up's fastest rate: drift_settings) against the same plant without drift,
  alternating per repeat (and which goes first): the median of the paired ratios;
- ratios ``controller_vs_rnea`` and ``closed_loop_vs_mujoco``, and
  ``plant_substep_vs_mujoco`` (the plant's substep alone over ``mj_step``, the same h).
  ``closed_loop_vs_mujoco`` has no target since the shipped scenarios take one plant step per
  control period (docs/method.md §2.1): each substep then carries a whole controller step,
  where it carried a tenth of one at the ten substeps of before, against which issue 5's
  target (≤ 1) was set; and the step is rosenbrock2, second order, two dynamics evaluations;
- ``parallel_slowdown``: the core run (the adaptive controller on the robot's scenario,
  ``runClosedLoop`` in C++) timed alone and with two such runs at once on two threads (the
  core releases the GIL; each thread has its own plant and controller), alternating per
  round in the same call: the median over the rounds of (per-run time when two run at
  once) / (time alone). ``parallel_core_ms`` is
  the per-run time of the two at once; ``parallel_efficiency_bound`` = 1 / slowdown, the
  parallel efficiency that two workers on this machine can reach whatever the engine does;
- ``aba_us``: one pinocchio ``aba`` (world convention) on the arm, called from C++, and
  ``aba_vs_plant_substep`` its ratio to ``plant_substep_us``: ABA on a model whose armature
  includes h c1 would give the substep's velocity (docs/method.md §2) in place of crba, the
  bias pass and the Cholesky solve, which are about two thirds of a substep;
- ``substep_euler_us``, ``substep_rosenbrock2_us`` and their ratio
  ``rosenbrock2_vs_euler_substep``: one substep of each plant step method (docs/method.md
  §2, §2.1) at the same h = 1e-4 s, alternating per repeat; ``run_shipped_vs_euler``: the
  core run at the scenario's own plant setting over the same run with semi-implicit Euler
  at 1e-4 s (the setting before the Rosenbrock step), the median of per-round ratios;
- ``sensing_overhead``: the closed-loop run with the full sensing and actuation switched
  on (the "good" sensing preset, position noise, a one-period delay, torque and rate
  limits that never bind) against the ideal run, alternating in the same run (median of
  the per-repeat ratios), with the model-based controller.

The timed loops are in C++ (``apfc._core.bench``), with the GIL released. States cycle
through a fixed set of samples drawn from the scenario's own reference (seeded), so the
numbers do not depend on a lucky configuration. Benchmarks are not tests: nothing here
asserts a time.
"""

from __future__ import annotations

import json
import math
import os
import platform
import statistics
import threading
import time
from pathlib import Path

import numpy as np

from apfc import _core
from apfc.controllers import variants
from apfc.robot.units import fmt
from apfc.scenario import Scenario, friction_drift
from apfc.scenario import shipped as scenarios
from apfc.scenario.shipped import sensing_table
from apfc.simulation import build_controller, simulate

# MuJoCo's model builder and the sweep engine (dask, pandas) are imported where they are timed:
# `apfc --help` imports this module for its options, and they cost about a second there.

ROBOTS = ("scara", "panda")
TARGETS = {
    "controller_vs_rnea": ("<=", 3.0),
    "paper_run_ms": ("<=", 50.0),
    "sensing_overhead": ("<=", 1.1),
    "mujoco_friction_vs_bare": ("<=", 1.3),
    "substep_thermal_vs_constant": ("<=", 1.05),
    "recommended_vs_controller": ("<=", 3.0),  # issue 23: the default law's step
}
KEYS = ("rnea_us", "controller_step_us", "plant_substep_us", "closed_loop_step_us",
        "mujoco_step_us", "paper_run_ms", "paper_core_ms", "controller_vs_rnea",
        "closed_loop_vs_mujoco", "plant_substep_vs_mujoco", "sensing_overhead",
        "mujoco_plant_substep_us",
        "mujoco_bare_step_us", "mujoco_friction_vs_bare", "parallel_core_ms",
        "parallel_slowdown", "parallel_efficiency_bound", "aba_us", "aba_vs_plant_substep",
        "recommended_step_us", "recommended_vs_controller", "least_squares_step_us",
        "least_squares_vs_controller", "information_step_us", "information_vs_controller",
        "substep_euler_us",
        "substep_rosenbrock2_us", "rosenbrock2_vs_euler_substep", "run_shipped_vs_euler",
        "substep_thermal_us", "substep_thermal_vs_constant", "instrument_step_us",
        "instrument_vs_recommended")
SAMPLES = 64  # distinct states cycled through by the per-call loops
SEED = 20070101


def scenario_for(name: str):
    """The bench's scenario for robot `name`: the shipped one (apfc.scenario.shipped.SCENARIOS;
    the paper's for the SCARA)."""
    if name not in ROBOTS:
        raise ValueError(f"apfc bench knows the robots {', '.join(ROBOTS)}, not {name!r}")
    return Scenario.from_toml(scenarios.SCENARIOS[name])


def _median(values) -> float:
    return float(statistics.median(values))


def core_plant(scenario, method: str | None = None, step: float | None = None):
    """The scenario's Pinocchio plant at its own setting (its plant_tolerance included), or
    at the `method` and `step` given, which take no tolerance."""
    robot = scenario.robot_model()
    friction = [lugre.core for lugre in scenario.friction_models()]
    plant = _core.PinocchioPlant(robot.core, scenario.payload.mass, scenario.payload.inertia,
                                 friction, step or scenario.timing.plant_step,
                                 method or scenario.timing.plant_method)
    if method is None and step is None and scenario.timing.plant_tolerance is not None:
        plant.tolerance = scenario.timing.plant_tolerance
    return plant


# Today's step before the Rosenbrock step: semi-implicit Euler at 1e-4 s (10 substeps of 1 ms).
EULER_STEP = 1e-4


def _plant_methods(scenario, q0, tau0, repeats: int, iterations: int, run_repeats: int) -> dict:
    """The two plant steps in the same call, alternating per repeat (docs/method.md §2.1):
    one substep of each at the same h (``substep_euler_us``, ``substep_rosenbrock2_us``,
    their ratio ``rosenbrock2_vs_euler_substep``), and the whole core run at the
    scenario's own setting against semi-implicit Euler at 1e-4 s
    (``run_shipped_vs_euler``: the cost per simulated second, new over old)."""
    nv = len(q0)
    h = EULER_STEP
    euler, rosenbrock = core_plant(scenario, "semi_implicit_euler", h), \
        core_plant(scenario, "rosenbrock2", h)
    times = {"euler": [], "rosenbrock": []}
    for _ in range(repeats):
        times["euler"] += _core.bench.plant_substep_us(euler, q0, np.zeros(nv), tau0, 1, iterations)
        times["rosenbrock"] += _core.bench.plant_substep_us(rosenbrock, q0, np.zeros(nv), tau0, 1,
                                                            iterations)
    out = {"substep_euler_us": _median(times["euler"]),
           "substep_rosenbrock2_us": _median(times["rosenbrock"])}
    out["rosenbrock2_vs_euler_substep"] = out["substep_rosenbrock2_us"] / out["substep_euler_us"]

    reference = scenario.reference_samples()
    timing = scenario.timing
    shipped = core_plant(scenario)
    old = core_plant(scenario, "semi_implicit_euler", h)
    old_substeps = int(round(timing.control_period / h))
    ratios = []
    for _ in range(run_repeats):
        runs = []
        for plant, substeps in ((shipped, timing.substeps), (old, old_substeps)):
            runs.append(_median(_core.bench.closed_loop_s(
                plant, build_controller(scenario, "adaptive"), q0, reference.q, reference.v,
                reference.a, timing.control_period, substeps, 1)))
        ratios.append(runs[0] / runs[1])
    out["run_shipped_vs_euler"] = _median(ratios)
    return out


def drift_settings(scenario) -> dict:
    """{"constant": no drift, "thermal": the published warm-up's drift (docs/method.md §12)}
    for the scenario's plant: what substep_thermal_vs_constant compares. The substeps are
    timed at rest (substep_state), where no friction heats the joints: so the joints start
    at the warm state, warm_rise above ambient, and cool at warm_rise / tau_th, the rate at
    which a cold start warms at its first instant (the fastest of the warm-up), so that the
    scales are refreshed as often as in a warm-up's first minutes (§12.4)."""
    experiment = scenario.build()
    warm = friction_drift.DEFAULT_AMBIENT + friction_drift.DEFAULT_WARM_RISE
    thermal = friction_drift.FrictionThermalSpec(initial=warm,
                                                 reference=friction_drift.DEFAULT_AMBIENT)
    drift = friction_drift.build(thermal, [], None,
                                 list(experiment.friction), experiment.reference,
                                 list(experiment.robot.joint_names), scenario.timing.duration,
                                 scenario.timing.substeps)
    return {"constant": _core.FrictionDrift(), "thermal": drift}


def substep_state(scenario) -> tuple[np.ndarray, np.ndarray]:
    """(q0, tau0) of the substep timings: the reference's start, and gravity's torque there."""
    q0 = np.array(scenario.reference_samples().q[0])
    return q0, _gravity_torque(scenario, q0)


def _substep_thermal_vs_constant(scenario, q0, tau0, repeats: int, iterations: int) -> dict:
    """A substep with the published warm-up's drift (docs/method.md §12) against the same
    plant without it, alternating per repeat from the same state. One plant object, its
    drift switched on and off: two plant objects timed against each other differ by up to
    5 % on this machine (their memory's placement), more than the drift's cost."""
    plant = core_plant(scenario)
    settings = drift_settings(scenario)
    nv = len(q0)
    times = {"constant": [], "thermal": []}
    order = ("constant", "thermal")
    for r in range(repeats):  # which goes first alternates
        for name in (order if r % 2 == 0 else order[::-1]):
            plant.set_friction_drift(settings[name])
            times[name] += _core.bench.plant_substep_us(plant, q0, np.zeros(nv), tau0, 1,
                                                        iterations)
    ratios = [t / c for t, c in zip(times["thermal"], times["constant"])]
    return {"substep_thermal_us": _median(times["thermal"]),
            "substep_thermal_vs_constant": _median(ratios)}


def controller_states(scenario, rng):
    """SAMPLES states along the reference, perturbed (a tracking error, v != v_d)."""
    reference = scenario.reference_samples()
    index = rng.integers(0, reference.q.shape[0], size=SAMPLES)
    n = reference.q.shape[1]
    q_d, v_d, a_d = reference.q[index], reference.v[index], reference.a[index]
    q = q_d + rng.normal(scale=1e-3, size=(SAMPLES, n))
    v = v_d + rng.normal(scale=1e-2, size=(SAMPLES, n))
    return q, v, q_d, v_d, a_d


def _gravity_torque(scenario, q0) -> np.ndarray:
    """The payload-carrying arm's gravity torque at q0 (holds the plant roughly still)."""
    robot = scenario.robot_model()
    terms = robot.terms(q0, np.zeros(robot.nv))
    return terms.D_R + scenario.payload.mass * terms.D_m


def _mujoco_step_us(scenario, q0, tau, repeats: int, iterations: int) -> float:
    import mujoco

    from apfc.simulation.mujoco_model import joint_map, load_mujoco, mujoco_qpos

    robot = scenario.robot_model()
    m, d = load_mujoco(robot, scenario.payload.mass, scenario.payload.inertia,
                       timestep=scenario.timing.plant_step)
    index = joint_map(robot, m)
    qpos0 = mujoco_qpos(robot, q0)
    times = []
    for _ in range(repeats):
        mujoco.mj_resetData(m, d)
        d.qpos[index] = qpos0
        d.ctrl[:] = tau  # one motor per joint, in robot joint order
        start = time.perf_counter()
        mujoco.mj_step(m, d, iterations)
        times.append(1e6 * (time.perf_counter() - start) / iterations)
    return _median(times)


def _full_sensing(scenario):
    """Every sensing and actuation stage switched on (see the module docstring)."""
    model = scenario.robot_model().pinocchio_model()
    prismatic = ["P" in model.joints[j].shortname() for j in range(1, model.njoints)]
    table = sensing_table("good", prismatic)
    n = len(prismatic)
    sensing = _core.SensingSettings()
    sensing.encoder_resolution = np.array(table["encoder_resolution"])
    sensing.position_noise = np.full(n, 1e-7)
    sensing.velocity = _core.VelocityEstimate.difference
    sensing.velocity_filter = np.full(n, table["velocity_filter"])
    sensing.delay = 1
    actuation = _core.ActuationSettings()
    actuation.torque_limit = np.full(n, 1e4)
    actuation.torque_rate_limit = np.full(n, 1e7)
    return sensing, actuation


def _mujoco_friction_vs_bare(scenario, q0, tau, repeats: int, iterations: int) -> dict:
    """The MuJoCo plant's substep with the scenario's LuGre friction against MuJoCo's bare
    mj_step on the same model, timed in one C++ call (see the module docstring)."""
    from apfc.simulation.mujoco_plant import build_plant

    robot = scenario.robot_model()
    friction = [lugre.core for lugre in scenario.friction_models()]
    plant = build_plant(robot, scenario.payload.mass, scenario.payload.inertia, friction,
                        scenario.timing.plant_step)
    with_friction, bare = _core.bench.mujoco_friction_vs_bare_us(plant, q0, tau, repeats,
                                                                 iterations)
    return {"mujoco_plant_substep_us": _median(with_friction),
            "mujoco_bare_step_us": _median(bare),
            "mujoco_friction_vs_bare": _median(with_friction) / _median(bare)}


def _parallel_slowdown(scenario, run_repeats: int) -> dict:
    """The core run timed alone and as two runs at once on two threads, alternating per
    round (see the module docstring); the slowdown is the median of the rounds' ratios,
    so that a load that drifts during the bench moves both sides of a ratio alike."""
    reference = scenario.reference_samples()
    timing = scenario.timing
    q0 = np.array(reference.q[0])
    pairs = [(core_plant(scenario), build_controller(scenario, "adaptive_paper")) for _ in range(2)]

    def core_run(k):
        plant, controller = pairs[k]
        return _core.bench.closed_loop_s(
            plant, controller, q0, reference.q, reference.v, reference.a, timing.control_period,
            timing.substeps, 1)[0]

    times = [0.0, 0.0]
    barrier = threading.Barrier(2)  # the two runs start together

    def at_once(k):
        barrier.wait()
        times[k] = core_run(k)

    core_run(0)  # warm
    together, ratios = [], []
    for _ in range(max(3, run_repeats)):
        alone = core_run(0)
        threads = [threading.Thread(target=at_once, args=(k,)) for k in range(2)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        together += times
        ratios.append(0.5 * (times[0] + times[1]) / alone)
    slowdown = _median(ratios)
    return {"parallel_core_ms": 1e3 * _median(together), "parallel_slowdown": slowdown,
            "parallel_efficiency_bound": 1.0 / slowdown, "ratios": ratios}


def recommended_with_gain(scenario, composite_gain: str | None = None,
                          fields: dict | None = None):
    """The recommended variant's controller (its table as given: the information form with
    the scaled forgetting), or with another form of its least-squares gain and the plain
    forgetting: "least_squares", the covariance form (recommended_covariance), or
    "information", the information form forgetting at lambda_0 (docs/method.md §9.5);
    `fields` more set in its table."""
    from apfc.studies import soak

    variant = soak.variant_scenario(scenario, "recommended", "coarse")
    if composite_gain is not None or fields:
        document = variant.model_dump(exclude={"source"})
        table = document["controllers"]["adaptive"]
        table.update(variants.GAIN_FORMS[composite_gain] if composite_gain else {})
        table.update(fields or {})
        variant = Scenario.from_dict(document, source=variant.source)
    return variant.build().controller("adaptive_paper")


def _controller_steps(scenario, states, repeats: int, iterations: int) -> dict:
    """``controller_step_us`` (the paper's law), ``recommended_step_us``, the two forms of
    the least-squares gain, the recommended law with the reference as its instrument
    (docs/method.md (9.5e)), and their ratios. The laws alternate per repeat, so that a
    change of the machine's load between them moves every median alike."""
    laws = {"controller": build_controller(scenario, "adaptive_paper"),
            "recommended": recommended_with_gain(scenario),
            "least_squares": recommended_with_gain(scenario, "least_squares"),
            "information": recommended_with_gain(scenario, "information"),
            "instrument": recommended_with_gain(
                scenario, fields={"composite_regression": "instrument"})}
    times = {name: [] for name in laws}
    for _ in range(repeats):
        for name, law in laws.items():
            times[name] += _core.bench.controller_step_us(law, *states, 1, iterations)
    out = {f"{name}_step_us": _median(values) for name, values in times.items()}
    for name in ("recommended", "least_squares", "information"):
        out[f"{name}_vs_controller"] = out[f"{name}_step_us"] / out["controller_step_us"]
    out["instrument_vs_recommended"] = out["instrument_step_us"] / out["recommended_step_us"]
    return out


# The soak's variants that add one part of the recommended law at a time (docs/method.md §9),
# in that order: (label, variant, fields changed in its [controllers.adaptive] table).
PARTS = (("paper", "paper", {}),
         ("desired", "desired", {}),
         ("composite(meas.reg, grad)", "composite", {}),
         ("recommended_gradient", "recommended_gradient", {}),
         ("recommended_friction", "recommended_friction", {}),
         ("recommended", "recommended", {}),
         ("recommended w/o forgetting", "recommended", {"composite_forgetting": 0.0}))


def law_parts(name: str, repeats: int = 15, iterations: int = 3000) -> dict:
    """Where the recommended law's step spends its time (`apfc bench --parts`,
    docs/performance.md "Where the time goes"): one controller step of each of PARTS (coarse
    sensing's tables) on the bench's states, the laws interleaved per repeat in this process.
    {"steps_us": {label: median}, "vs_paper": {label: median / the paper's median},
    "repeats", "iterations"}."""
    from apfc.studies import soak

    if repeats < 1 or iterations < 1:
        raise ValueError(f"law_parts needs repeats and iterations >= 1, got {repeats}, {iterations}")
    scenario = scenario_for(name)
    states = controller_states(scenario, np.random.default_rng(SEED))
    laws = {}
    for label, variant, fields in PARTS:
        chosen = soak.variant_scenario(scenario, variant, "coarse")
        if fields:
            document = chosen.model_dump(exclude={"source"})
            document["controllers"]["adaptive"].update(fields)
            chosen = Scenario.from_dict(document, source=chosen.source)
        laws[label] = chosen.build().controller("adaptive_paper")
    times = {label: [] for label in laws}
    for _ in range(repeats):  # interleaved: a change of the machine's load moves them alike
        for label, law in laws.items():
            times[label] += _core.bench.controller_step_us(law, *states, 1, iterations)
    steps = {label: _median(values) for label, values in times.items()}
    return {"steps_us": steps, "vs_paper": {label: t / steps["paper"] for label, t in steps.items()},
            "repeats": repeats, "iterations": iterations}


def format_parts(name: str, parts: dict) -> str:
    lines = [f"{name}: (median of {parts['repeats']} x {parts['iterations']} steps)"]
    for label, step in parts["steps_us"].items():
        lines.append(f"  {label:30s} {fmt(step, 4):>7} us  {fmt(parts['vs_paper'][label], 3):>5}x paper")
    return "\n".join(lines)


def bench_robot(name: str, repeats: int = 15, iterations: int = 10000,
                run_repeats: int | None = None) -> dict:
    """The numbers of one robot (see the module docstring)."""
    run_repeats = run_repeats or max(1, min(repeats, 15))
    rng = np.random.default_rng(SEED)
    scenario = scenario_for(name)
    robot = scenario.robot_model()
    q, v, q_d, v_d, a_d = controller_states(scenario, rng)
    a = rng.normal(size=q.shape)

    out: dict = {"nv": robot.nv}
    out["rnea_us"] = _median(_core.bench.rnea_us(robot.core, q, v, a, repeats, iterations))
    controller = build_controller(scenario, "adaptive_paper")
    out.update(_controller_steps(scenario, (q, v, q_d, v_d, a_d), repeats, iterations))

    reference = scenario.reference_samples()
    q0, tau0 = substep_state(scenario)
    plant = core_plant(scenario)
    out["plant_substep_us"] = _median(_core.bench.plant_substep_us(
        plant, q0, np.zeros(robot.nv), tau0, repeats, iterations))

    # The velocity solve as a forward dynamics (docs/method.md §2): pinocchio's aba with
    # armature + h c1 would replace crba, the bias pass and the Cholesky solve.
    taus = tau0 + rng.normal(size=q.shape)
    out["aba_us"] = _median(_core.bench.aba_us(robot.core, q, v, taus,
                                                 scenario.timing.plant_step * 50.0,
                                                 repeats, iterations))
    out["aba_vs_plant_substep"] = out["aba_us"] / out["plant_substep_us"]
    out.update(_plant_methods(scenario, q0, tau0, repeats, iterations, run_repeats))
    out.update(_substep_thermal_vs_constant(scenario, q0, tau0, repeats, iterations))

    timing = scenario.timing
    substeps_per_run = (reference.q.shape[0] - 1) * timing.substeps
    run_s = _core.bench.closed_loop_s(
        plant, controller, q0, reference.q, reference.v, reference.a, timing.control_period,
        timing.substeps, run_repeats)
    out["closed_loop_step_us"] = 1e6 * _median(run_s) / substeps_per_run
    out["paper_core_ms"] = 1e3 * _median(run_s)
    contention = _parallel_slowdown(scenario, run_repeats)
    contention.pop("ratios")
    out.update(contention)

    out["mujoco_step_us"] = _mujoco_step_us(scenario, q0, tau0, repeats, iterations)
    out.update(_mujoco_friction_vs_bare(scenario, q0, tau0, repeats, iterations))

    # The model-based controller: the adaptive law on the Panda diverges with a one-period
    # delay (docs: the sensing study), and a cheaper step makes the ratio a harder test.
    sensing, actuation = _full_sensing(scenario)
    pairs = _core.bench.sensing_overhead_s(
        plant, build_controller(scenario, "model_based"), q0, reference.q, reference.v,
        reference.a, timing.control_period,
        timing.substeps, sensing, actuation, run_repeats)
    out["sensing_overhead"] = _median([with_sensing / ideal for ideal, with_sensing in pairs])

    simulate(scenario, "adaptive_paper")  # warm (imports, caches)
    walls = []
    for _ in range(run_repeats):
        start = time.perf_counter()
        result = simulate(scenario, "adaptive_paper")
        walls.append(time.perf_counter() - start)
    out["paper_run_ms"] = 1e3 * _median(walls)
    out["E_A"] = result.metrics.get("E_A")

    out["controller_vs_rnea"] = out["controller_step_us"] / out["rnea_us"]
    out["closed_loop_vs_mujoco"] = out["closed_loop_step_us"] / out["mujoco_step_us"]
    out["plant_substep_vs_mujoco"] = out["plant_substep_us"] / out["mujoco_step_us"]
    out["settings"] = {"repeats": repeats, "iterations": iterations, "run_repeats": run_repeats,
                       "substeps_per_run": substeps_per_run, "samples": SAMPLES,
                       "scenario": scenario.name}
    return out


SWEEP_RUNS = 1000
SWEEP_TARGETS = {"wall_s": ("<=", 15.0), "efficiency": (">=", 0.85),
                 "wall_vs_legacy_step": ("<=", 0.5)}  # issue 21
CONTENTION_ROUNDS = 4  # rounds of the contention measurement, before the sweep and after


def fixed_step_timing(**fields) -> dict:
    """paper_scara's [timing] as a whole table, without its plant_tolerance, and with
    `fields` set. A sweep's `set` of {"timing": this} replaces the table, and so drops the
    tolerance, which a fixed step (and semi-implicit Euler) cannot take."""
    timing = scenario_for("scara").timing
    return {**timing.model_dump(exclude={"plant_tolerance"}), **fields}


def legacy_step() -> dict:
    """The plant step every run used before docs/method.md §2.1 (issue 21), as a sweep's
    `set`: the sweep is timed with it too, in the same call, for `wall_vs_legacy_step`. A
    function, not a constant: the CLI imports this module for `apfc --help`, where reading
    the scenario file cost every command about 50 ms."""
    return {"timing": fixed_step_timing(plant_method="semi_implicit_euler", plant_step=1e-4)}


def sweep_document(runs: int = SWEEP_RUNS, settings: dict | None = None) -> dict:
    """The bench sweep's spec: `runs` adaptive runs of paper_scara.toml, the payload drawn
    uniformly within +-5 % of the paper's (every run distinct); `settings` (scenario fields)
    set on every run."""
    document = {
        "name": "bench_sweep", "scenario": "scara", "controllers": ["adaptive_paper"],
        "samples": runs, "seed": SEED,
        "axes": [{"name": "payload", "path": ["payload.mass", "payload.inertia"],
                  "scale": True, "distribution": "uniform", "low": 0.95, "high": 1.05}]}
    return {**document, "set": dict(settings)} if settings else document


def bench_sweep(runs: int = SWEEP_RUNS, workers: int | None = None,
                serial_runs: int = 200, legacy: bool = True) -> dict:
    """`runs` adaptive runs of paper_scara.toml through `apfc.sweep` on a fresh LocalCluster
    (one process per core; the payload drawn uniformly within +-5 % of the paper's so that
    every run is distinct). ``wall_s`` includes the cluster's start. ``serial_s`` is the
    same work done serially here, in this run: the engine's batch function on an evenly
    spaced subset of `serial_runs` runs (half before the sweep, half after), scaled to
    `runs`; the workers are warmed (imports) during the cluster's start, as this process is. ``efficiency`` =
    serial_s / (workers x the wall time from the cluster's readiness to the last row);
    ``efficiency_incl_start`` divides by the whole wall time instead. ``parallel_slowdown``
    is bench_robot's, measured in this call (a few rounds before the sweep, a few after):
    ``efficiency_bound`` = 1 / slowdown is what two processes at once can reach on this
    machine now, and ``efficiency_vs_bound`` = efficiency / bound the engine's share of the
    loss. ``cpu_efficiency`` = serial CPU per run / worker CPU per run. With `legacy`, the
    same sweep with the plant step of before §2.1 (legacy_step()) twice, then the shipped
    step's again (_legacy_sweep: ``wall_vs_legacy_step``, the mean walls' ratio)."""
    from apfc.sweep import engine
    from apfc.sweep.spec import SweepSpec

    document = sweep_document(runs)
    spec = SweepSpec.from_dict(document)
    every = spec.runs()
    subset = every[::max(1, len(every) // serial_runs)][:serial_runs]
    engine.run_batch(spec, subset[:1])  # warm (imports, caches), as the workers are
    # What two processes at once cost on this machine now (bench_robot's parallel_slowdown,
    # a few rounds before the sweep and after): the efficiency the engine can reach.
    contention = _parallel_slowdown(scenario_for("scara"), CONTENTION_ROUNDS)["ratios"]
    # The machine is shared and its load drifts: half the serial subset runs before the
    # sweep and half after, so that the baseline sees the same conditions on average.
    load_before = os.getloadavg()[0]
    start = time.perf_counter()
    serial_rows = engine.run_batch(spec, subset[0::2])
    serial_elapsed = time.perf_counter() - start

    wall_s, frame, report = timed_sweep(spec, workers)

    start = time.perf_counter()
    serial_rows += engine.run_batch(spec, subset[1::2])
    serial_elapsed += time.perf_counter() - start
    serial_s = serial_elapsed * len(every) / len(subset)
    contention += _parallel_slowdown(scenario_for("scara"), CONTENTION_ROUNDS)["ratios"]
    slowdown = _median(contention)
    n = report["workers"]
    legacy_figures = _legacy_sweep(document, workers, wall_s, frame) if legacy else {}
    return {**legacy_figures,
        "runs": len(frame), "workers": n, "ok": int((frame["status"] == "ok").sum()),
        "batch_size": report["batch_size"], "wall_s": wall_s,
        "cluster_start_s": report["cluster_start_s"],
        "compute_wall_s": report["compute_wall_s"], "serial_s": serial_s,
        "serial_run_ms": 1e3 * serial_s / len(every),
        "efficiency": serial_s / (n * report["compute_wall_s"]),
        "efficiency_incl_start": serial_s / (n * wall_s),
        # The share of the workers' time spent inside runs (the rest: scheduling, transfer,
        # imports, idle tail): independent of how fast a run is on a shared machine.
        "busy_share": float(frame["wall_time_s"].sum()) / (n * report["compute_wall_s"]),
        "worker_run_ms": 1e3 * float(frame["wall_time_s"].median()),
        # CPU time per run, serial and on the workers: what the engine costs a run, apart
        # from the other processes sharing the cores (which slow the 2 workers more than
        # the 1 serial process, so `efficiency` falls with the machine's load).
        "serial_cpu_ms": 1e3 * sum(r["cpu_time_s"] for r in serial_rows) / len(serial_rows),
        "worker_cpu_ms": 1e3 * float(frame["cpu_time_s"].mean()),
        "worker_cpu_share": float(frame["cpu_time_s"].sum() / frame["wall_time_s"].sum()),
        # The engine's own cost in CPU time: serial CPU per run / worker CPU per run.
        "cpu_efficiency": (sum(r["cpu_time_s"] for r in serial_rows) / len(serial_rows))
        / float(frame["cpu_time_s"].mean()),
        "parallel_slowdown": slowdown, "efficiency_bound": 1.0 / slowdown,
        "efficiency_vs_bound": serial_s / (n * report["compute_wall_s"]) * slowdown,
        "serial_ok": sum(r["status"] == "ok" for r in serial_rows),
        "load_average": list(os.getloadavg()),  # the machine is shared: say how busy it was
        "load_average_before": load_before,
        "targets": {key: f"{op} {fmt(value, 3)}" for key, (op, value) in SWEEP_TARGETS.items()},
    }


def timed_sweep(spec, workers):
    """(wall s, rows, the engine's report) of one whole sweep of `spec` on a fresh
    LocalCluster, its start included."""
    from apfc.sweep import engine

    report: dict = {}
    start = time.perf_counter()
    frame = engine.sweep(spec, workers=workers, progress=False, report=report)
    return time.perf_counter() - start, frame, report


def _legacy_sweep(document: dict, workers, wall_s: float, shipped) -> dict:
    """The bench sweep with legacy_step(), timed the same way (cluster start included), on the
    same engine as the shipped step's sweep: today's engine, with its default batching
    (``legacy_batch_size`` runs a task), so that only the plant step differs. The machine's
    load drifts within a call, so the sweeps run in the order shipped, legacy, legacy,
    shipped (the first is the section's own, `wall_s` and `shipped` its rows; the others
    run here), each a whole sweep on a cluster of its own: a load that rises or falls
    steadily over the four weighs the same on both steps. ``shipped_walls_s`` and
    ``legacy_walls_s``: the two walls of each step; ``shipped_wall_s``,
    ``legacy_wall_s``: their means, and ``wall_vs_legacy_step`` = shipped_wall_s /
    legacy_wall_s. ``shipped_worker_cpu_ms``, ``legacy_worker_cpu_ms``: the CPU time per
    run on a worker over both sweeps of each step, and ``worker_cpu_vs_legacy_step`` their
    ratio."""
    from apfc.sweep.spec import SweepSpec

    legacy = [timed_sweep(SweepSpec.from_dict({**document, "set": legacy_step()}), workers)
              for _ in range(2)]
    repeat_wall, repeat_frame, _ = timed_sweep(SweepSpec.from_dict(document), workers)
    shipped_walls = [wall_s, repeat_wall]
    legacy_walls = [wall for wall, _, _ in legacy]

    def cpu_ms(frames) -> float:  # CPU time per run on a worker, over the frames' runs
        return 1e3 * float(np.concatenate([f["cpu_time_s"].to_numpy() for f in frames]).mean())

    shipped_cpu, legacy_cpu = cpu_ms([shipped, repeat_frame]), cpu_ms([f for _, f, _ in legacy])
    return {"order": "shipped, legacy, legacy, shipped",
            "shipped_walls_s": shipped_walls, "legacy_walls_s": legacy_walls,
            "shipped_wall_s": float(np.mean(shipped_walls)),
            "legacy_wall_s": float(np.mean(legacy_walls)),
            "wall_vs_legacy_step": float(np.mean(shipped_walls) / np.mean(legacy_walls)),
            "legacy_ok": min(int((f["status"] == "ok").sum()) for _, f, _ in legacy),
            "legacy_step": legacy_step(),
            "legacy_batch_size": legacy[0][2]["batch_size"],
            "legacy_cluster_start_s": float(np.mean([r["cluster_start_s"] for _, _, r in legacy])),
            # CPU time per run on the workers: apart from the waits for a core that the
            # walls count on a machine shared with other processes
            "shipped_worker_cpu_ms": shipped_cpu, "legacy_worker_cpu_ms": legacy_cpu,
            "worker_cpu_vs_legacy_step": shipped_cpu / legacy_cpu,
            **_interleaved_cpu(document, workers, legacy[0][2]["batch_size"])}


def _interleaved_cpu(document: dict, workers, batch_size: int) -> dict:
    """The CPU time per run on a worker of both steps' runs, their batches alternating on
    one LocalCluster (one of the shipped step, one of the legacy step, ...; the sweeps'
    batching): the two see the same load at the same time, which no two sweeps run one
    after the other do (but neither has a wall of its own). ``interleaved_shipped_cpu_ms``,
    ``interleaved_legacy_cpu_ms``, and ``interleaved_cpu_vs_legacy_step`` their ratio."""
    from distributed import Client, as_completed

    from apfc.sweep import engine
    from apfc.sweep.spec import SweepSpec

    specs = {"shipped": SweepSpec.from_dict(document),
             "legacy": SweepSpec.from_dict({**document, "set": legacy_step()})}
    cpu: dict = {step: [] for step in specs}
    with engine.local_cluster(workers) as cluster, Client(cluster) as client:
        client.run(engine.warm_worker)
        step_of = {}
        for pair in zip(*(engine.batches(spec.runs(), batch_size) for spec in specs.values())):
            for (step, spec), batch in zip(specs.items(), pair):
                step_of[client.submit(engine.run_batch, spec, batch, pure=False)] = step
        for future in as_completed(list(step_of)):
            cpu[step_of[future]] += [row["cpu_time_s"] for row in future.result()]
    shipped, legacy = (1e3 * float(np.mean(cpu[step])) for step in specs)
    return {"interleaved_shipped_cpu_ms": shipped, "interleaved_legacy_cpu_ms": legacy,
            "interleaved_cpu_vs_legacy_step": shipped / legacy}


def run(robots=ROBOTS, repeats: int = 15, iterations: int = 10000,
        run_repeats: int | None = None, sweep_runs: int = SWEEP_RUNS) -> dict:
    """{"robots": {name: numbers}, "sweep": numbers or None, "targets": ..., "machine": ...}."""
    document = {
        "robots": {name: bench_robot(name, repeats, iterations, run_repeats) for name in robots},
        "targets": {key: f"{op} {fmt(value, 3)}" for key, (op, value) in TARGETS.items()},
        "machine": {"platform": platform.platform(), "processor": platform.processor(),
                    "cpus": os.cpu_count(), "python": platform.python_version()},
    }
    document["met"] = {
        name: {key: _meets(figures.get(key), *TARGETS[key]) for key in TARGETS}
        for name, figures in document["robots"].items()
    }
    document["sweep"] = bench_sweep(sweep_runs) if sweep_runs else None
    if document["sweep"]:
        # The targets are for SWEEP_RUNS runs; a shorter sweep is not judged.
        judged = document["sweep"]["runs"] >= SWEEP_RUNS
        document["met"]["sweep"] = {key: _meets(document["sweep"].get(key), *target) if judged
                                    else None for key, target in SWEEP_TARGETS.items()}
    return document


def _meets(value, op: str, bound: float):
    if value is None:
        return None
    return bool(value <= bound) if op == "<=" else bool(value >= bound)


def format_table(document: dict) -> str:
    names = list(document["robots"])
    rows = [("", *names)]
    for key in KEYS:
        cells = []
        for name in names:
            value = document["robots"][name].get(key)
            # 3 significant digits; 4 from 100 up, so that a count of microseconds stays whole
            cells.append("n/a" if value is None else fmt(value, 3 if abs(value) < 100 else 4))
        target = TARGETS.get(key)
        rows.append((key + (f"  (target {target[0]} {fmt(target[1])})" if target else ""), *cells))
    widths = [max(len(row[c]) for row in rows) for c in range(len(rows[0]))]
    lines = ["  ".join(cell.ljust(widths[c]) if c == 0 else cell.rjust(widths[c])
                       for c, cell in enumerate(row)) for row in rows]
    lines.insert(1, "-" * len(lines[0]))
    if document.get("sweep"):
        lines.append(format_sweep(document["sweep"]))
        if "legacy_wall_s" in document["sweep"]:
            lines.append(format_legacy_sweep(document["sweep"]))
    return "\n".join(lines)


def format_sweep(figures: dict) -> str:
    return (f"\nsweep: {figures['runs']} adaptive runs of paper_scara on {figures['workers']} "
            f"LocalCluster workers: {fmt(figures['wall_s'])} s wall incl. "
            f"{fmt(figures['cluster_start_s'])} s cluster start (target <= 15 s); serial "
            f"{fmt(figures['serial_run_ms'])} ms/run; parallel efficiency "
            f"{fmt(figures['efficiency'], 3)} (target >= 0.85), {fmt(figures['efficiency_incl_start'], 3)} "
            f"counting the cluster start; workers busy {fmt(100 * figures['busy_share'], 3)} % "
            f"of the time ({fmt(figures['worker_run_ms'])} ms/run on a worker, of which it had the "
            f"CPU {fmt(100 * figures.get('worker_cpu_share', math.nan), 3)} %); CPU per run "
            f"{fmt(figures.get('serial_cpu_ms', math.nan))} ms serial, "
            f"{fmt(figures.get('worker_cpu_ms', math.nan))} ms on a worker; two runs at once "
            f"{fmt(figures.get('parallel_slowdown', math.nan), 3)}x slower each, an efficiency "
            f"bound of {fmt(figures.get('efficiency_bound', math.nan), 3)} (reached "
            f"{fmt(100 * figures.get('efficiency_vs_bound', math.nan), 3)} %); load average "
            f"{fmt(figures.get('load_average_before', math.nan))} before, "
            f"{fmt(figures['load_average'][0])} after")


def format_legacy_sweep(figures: dict) -> str:
    return (f"the same sweep with the plant step of before docs/method.md §2.1 "
            f"(semi-implicit Euler at 1e-4 s; the same engine, "
            f"{fmt(figures.get('legacy_batch_size', 0))} runs a task): "
            f"{fmt(figures['legacy_wall_s'])} s wall (the mean of two; the sweeps ran in the order "
            f"{figures['order']}); the shipped step's {fmt(figures['shipped_wall_s'])} s is "
            f"{fmt(figures['wall_vs_legacy_step'])} of it (target <= 0.5); "
            f"CPU per run on a worker {fmt(figures.get('legacy_worker_cpu_ms', math.nan))} ms, "
            f"the shipped step's {fmt(figures.get('worker_cpu_vs_legacy_step', math.nan))} of it; "
            f"with the two steps' batches alternating on one cluster "
            f"{fmt(figures['interleaved_legacy_cpu_ms'])} ms, the shipped step's "
            f"{fmt(figures['interleaved_cpu_vs_legacy_step'])} of it")


def write_json(document: dict, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(document, indent=2) + "\n")
    return path


__all__ = ["KEYS", "PARTS", "ROBOTS", "SWEEP_RUNS", "SWEEP_TARGETS", "TARGETS", "bench_robot",
           "bench_sweep", "format_parts", "format_sweep", "format_table", "law_parts", "run",
           "scenario_for", "write_json"]
