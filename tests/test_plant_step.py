"""The plant step (docs/method.md §2, §2.1, §2.2): the Rosenbrock step against an
independent continuous-time reference of the whole closed loop (scipy's Radau), its
observed order, its stability with stiff friction at the largest step, the old step's
runs bit for bit, and bad input."""

import hashlib
import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pinocchio
import pytest
from scipy.integrate import solve_ivp

from apfc import _core
from apfc.errors import ScenarioError
from apfc.simulation.metrics import tracking_metrics
from apfc.simulation.mujoco_plant import build_plant
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA, SCENARIO_DIR
from apfc.simulation import simulate

GOLDEN = Path(__file__).parent / "data" / "semi_implicit_euler_runs.json"


def variant(path, **timing) -> Scenario:
    """The scenario at `path` with its [timing] table updated (a field given as None is
    removed, as a plant_tolerance the fixed step cannot take)."""
    path = Path(path)
    document = tomllib.loads(path.read_text())
    timing = {**document.get("timing", {}), **timing}
    document["timing"] = {key: value for key, value in timing.items() if value is not None}
    return Scenario.from_dict(document, source=path)


def digest(result) -> str:
    h = hashlib.sha256()
    for name in ("q", "v", "tau", "tau_F"):
        h.update(np.ascontiguousarray(getattr(result, name), dtype="<f8").tobytes())
    return h.hexdigest()


# ------------------------------------------------------------- the old step, bit for bit


@pytest.mark.parametrize("case", json.loads(GOLDEN.read_text()),
                         ids=lambda c: f"{c['scenario']}-{c['controller']}-{c['plant']}")
def test_semi_implicit_euler_by_name_reproduces_the_runs_before_it_bit_for_bit(case):
    """The digests were written by main before the Rosenbrock step (commit be59166, the
    shipped timing: semi-implicit Euler at 1e-4 s) with this same digest of q, v, tau and
    tau_F at every control instant."""
    timing = {"plant_method": "semi_implicit_euler", "plant_step": 1e-4, "plant_tolerance": None}
    if case["duration"] is not None:
        timing["duration"] = case["duration"]
    result = simulate(variant(SCENARIO_DIR / case["scenario"], **timing), case["controller"],
                      case["plant"])
    assert float(result.metrics["E_A"]).hex() == case["E_A"]
    assert digest(result) == case["sha256"]


# ------------------------------------------------- the observed order, on a smooth case


def open_loop_error(method, h, reference_h, with_friction):
    """max |q - q_ref| and |v - v_ref| after 0.2 s of a constant torque that keeps every
    joint moving one way (no velocity reversal), from a sliding state at z = z_ss."""
    scenario = Scenario.from_toml(PAPER_SCARA)
    robot = scenario.robot_model()
    payload = scenario.payload
    lugre = [f.core for f in scenario.friction_models()] if with_friction else []
    q0 = np.array(scenario.reference.start)
    v0 = np.array([0.8, -0.9, 0.08, 1.5])
    z0 = np.array([f.steady_state_z(v) for f, v in zip(scenario.friction_models(), v0)]) \
        if with_friction else np.zeros(4)
    tau = np.array([2.0, -1.0, 10.0, 0.1])

    def final(method, h):
        plant = _core.PinocchioPlant(robot.core, payload.mass, payload.inertia, lugre, h, method)
        plant.reset(q0, v0, z0)
        for _ in range(int(round(0.2 / h))):
            plant.substep(tau)
        assert np.all(np.sign(plant.v) == np.sign(v0))  # no reversal
        return np.concatenate([plant.q, plant.v])

    return np.abs(final(method, h) - final("rosenbrock2", reference_h)).max()


@pytest.mark.parametrize("with_friction", [False, True], ids=["frictionless", "sliding"])
@pytest.mark.parametrize("method", ["semi_implicit_euler", "rosenbrock2"])
def test_observed_order_on_a_smooth_case_is_the_methods_order(method, with_friction):
    coarse, fine = 1e-3, 5e-4
    e1 = open_loop_error(method, coarse, 1e-6, with_friction)
    e2 = open_loop_error(method, fine, 1e-6, with_friction)
    order = math.log(e1 / e2) / math.log(coarse / fine)
    assert abs(order - _core.plant_method_order(method)) <= 0.2, (e1, e2, order)


# --------------------------------------------- stiff friction at the largest step


def test_rosenbrock_is_stable_and_keeps_z_bounded_at_sigma0_1e5_with_one_substep():
    """Every joint's sigma0 raised to 1e5 (sigma1 to critical damping of the presliding
    spring on the joint's inertia at the start), one substep per control period (the
    largest step a scenario allows): the paper run stays bounded, each z inside
    max Fs / sigma0, and tracks as the fine step does (E_A within 0.5 %, e(t) within 1 %
    of max |e|; measured 5.5e-5 and 0.36 %)."""
    document = tomllib.loads(PAPER_SCARA.read_text())
    for table in document["friction"]:
        table["sigma0"] = 1e5
    base = Scenario.from_dict(document, source=PAPER_SCARA)
    inertia = np.diag(base.robot_model().terms(np.array(base.reference.start),
                                               np.zeros(4)).H(2.34, 0.0243))
    for table, J in zip(document["friction"], inertia):
        table["sigma1"] = 2.0 * math.sqrt(1e5 * J)
    results = {}
    for substeps in (1, 100):
        document["timing"] = {**document["timing"], "plant_method": "rosenbrock2",
                              "plant_step": document["timing"]["control_period"] / substeps}
        # the paper's law, whose run the docstring's numbers measure (the test predates the
        # default law's name: with the default, whose adaptation amplifies the plants'
        # difference on joint 4, e(t) is within 2.2 % and E_A within 0.06 %)
        results[substeps] = simulate(Scenario.from_dict(document, source=PAPER_SCARA),
                                     "adaptive_paper")
    coarse = results[1]
    bounds = np.array([max(t["Fs"]) / t["sigma0"] for t in document["friction"]])
    assert np.all(np.isfinite(coarse.q)) and np.all(np.isfinite(coarse.z))
    assert np.all(np.abs(coarse.z) <= bounds * (1 + 1e-12))
    assert np.abs(coarse.z).max(axis=0).min() > 0.5 * bounds.min()  # z does move
    assert abs(coarse.metrics["E_A"] / results[100].metrics["E_A"] - 1) < 5e-3
    assert np.abs(coarse.e - results[100].e).max() <= 0.01 * np.abs(results[100].e).max()


# ------------------------------------------- the two plants share the Rosenbrock step


def test_mujoco_plant_takes_the_same_rosenbrock_step_to_round_off():
    scenario = Scenario.from_toml(PAPER_SCARA)
    robot = scenario.robot_model()
    lugre = [f.core for f in scenario.friction_models()]
    rng = np.random.default_rng(7)
    h = 5e-4
    pin = _core.PinocchioPlant(robot.core, 2.34, 0.0243, lugre, h, "rosenbrock2")
    mj = build_plant(robot, 2.34, 0.0243, lugre, h, method="rosenbrock2")
    assert pin.method == mj.method == "rosenbrock2"
    for trial in range(6):
        q = np.array(scenario.reference.start) + 0.2 * rng.normal(size=4)
        v = rng.normal(size=4) * (1e-3 if trial % 2 else 1.0)
        z = np.array([rng.uniform(-1, 1) * f.z_bound for f in lugre])
        tau = 5.0 * rng.normal(size=4)
        for plant in (pin, mj):
            plant.reset(q, v, z)
            for _ in range(5):
                plant.substep(tau)
        np.testing.assert_allclose(mj.q, pin.q, rtol=0, atol=1e-10)
        np.testing.assert_allclose(mj.v, pin.v, rtol=0, atol=1e-8)
        np.testing.assert_allclose(mj.z, pin.z, rtol=0, atol=1e-12)


def _plant(kind, method, robot, lugre, h):
    if kind == "mujoco":
        return build_plant(robot, 2.34, 0.0243, lugre, h, method=method)
    return _core.PinocchioPlant(robot.core, 2.34, 0.0243, lugre, h, method)


@pytest.mark.parametrize("kind", ["pinocchio", "mujoco"])
@pytest.mark.parametrize("method,tolerance", [("semi_implicit_euler", 0.0), ("rosenbrock2", 0.0),
                                              ("rosenbrock2", 1e-5)])
def test_mass_matrix_between_substeps_leaves_the_steps_bit_for_bit(kind, method, tolerance):
    """mass_matrix() (the loop's V at every logged instant) leaves M at q in the plant, and
    the next substep's first evaluation reads it instead of computing it again: the
    states must be bit for bit those of a plant never asked for M, also across a payload
    change made right after mass_matrix() (which makes the kept M stale) and a reset."""
    scenario = Scenario.from_toml(PAPER_SCARA)
    robot = scenario.robot_model()
    lugre = [f.core for f in scenario.friction_models()]
    rng = np.random.default_rng(11)
    asked, plain = (_plant(kind, method, robot, lugre, 5e-4) for _ in range(2))
    for plant in (asked, plain):
        plant.tolerance = tolerance
    for trial in range(3):
        q = np.array(scenario.reference.start) + 0.2 * rng.normal(size=4)
        v, tau = rng.normal(size=4), 5.0 * rng.normal(size=4)
        z = np.array([rng.uniform(-1, 1) * f.z_bound for f in lugre])
        for plant in (asked, plain):
            plant.reset(q, v, z)
        for k in range(40):
            H = np.array(asked.mass_matrix())
            np.testing.assert_array_equal(asked.mass_matrix(), H)  # asked twice: the same
            if k == 20:
                for plant in (asked, plain):
                    plant.set_payload(4.0 + trial, 0.05, np.array([0.01, 0.0, 0.02]))
            for plant in (asked, plain):
                plant.substep(tau)
            for name in ("q", "v", "z"):
                np.testing.assert_array_equal(getattr(asked, name), getattr(plain, name))
        # and M itself is that of a fresh plant at the same state and payload
        fresh = _plant(kind, method, robot, lugre, 5e-4)
        fresh.set_payload(4.0 + trial, 0.05, np.array([0.01, 0.0, 0.02]))
        fresh.reset(np.array(asked.q), np.array(asked.v), np.array(asked.z))
        np.testing.assert_array_equal(asked.mass_matrix(), fresh.mass_matrix())


# ---------------------------------------------------------------------- bad input


def test_unknown_method_name_is_one_line_error():
    with pytest.raises(ScenarioError) as error:
        variant(PAPER_SCARA, plant_method="rk4")
    assert "plant_method" in str(error.value)
    scenario = Scenario.from_toml(PAPER_SCARA)
    with pytest.raises(ValueError) as error:
        _core.PinocchioPlant(scenario.robot_model().core, 1.0, 0.01, [], 1e-4, "rk4")
    message = str(error.value)
    assert "\n" not in message and "rk4" in message and "rosenbrock2" in message
    with pytest.raises(ValueError, match="unknown plant method 'rk4'"):
        build_plant(scenario.robot_model(), 1.0, 0.01, [], 1e-4, method="rk4")


@pytest.mark.parametrize("step", [0.0, -1e-4])
def test_non_positive_step_is_one_line_error(step):
    with pytest.raises(ScenarioError) as error:
        variant(PAPER_SCARA, plant_method="rosenbrock2", plant_step=step)
    assert "plant_step" in str(error.value)


# ---------------------------------- an independent continuous-time closed loop (Radau)


class RadauPlant:
    """The arm with its payload (pinocchio's own appended body, Robot.augmented_model) and
    LuGre friction written out from docs/method.md §2, (1) and (3), integrated by scipy's
    Radau between control instants under the held torque."""

    def __init__(self, experiment):
        robot = experiment.robot
        self.model = robot.augmented_model(experiment.payload.mass, experiment.payload.inertia)
        self.data = self.model.createData()
        self.n = robot.nv
        self.friction = [f.core for f in experiment.friction]
        self.zero = np.zeros(self.n)
        self.lower = np.tril_indices(self.n, -1)  # below the diagonal, and its mirror
        self.upper = self.lower[::-1]

    def _side(self, f, v):
        return f.positive if v >= 0 else f.negative

    def rhs(self, t, y, tau):
        n = self.n
        q, v, z = y[:n], y[n:2 * n], y[2 * n:]
        M = pinocchio.crba(self.model, self.data, q).copy()
        M[self.lower] = M[self.upper]  # the upper triangle mirrored (np.triu's twice the cost)
        b = pinocchio.rnea(self.model, self.data, q, v, self.zero)
        dz = np.empty(n)
        tau_F = np.empty(n)
        for i, f in enumerate(self.friction):
            p = self._side(f, v[i])
            g = p.Fc + (p.Fs - p.Fc) * math.exp(-abs(v[i]) / p.vs)
            dz[i] = v[i] - f.sigma0 * abs(v[i]) * z[i] / g
            tau_F[i] = f.sigma0 * z[i] + f.sigma1 * dz[i] + p.Fv * v[i]
        return np.concatenate([v, np.linalg.solve(M, tau - b - tau_F), dz])


@pytest.mark.slow
def test_shipped_paper_run_matches_a_radau_closed_loop():
    """paper_scara, the adaptive controller stepped through the binding at every control
    instant, the plant integrated by Radau (rtol 1e-9) under the zero-order hold: the
    shipped setting's E_A within 0.1 %, its e(t) within 1 % of max |e|."""
    scenario = Scenario.from_toml(PAPER_SCARA)
    experiment = scenario.build()
    timing = experiment.timing
    shipped = simulate(scenario, "adaptive")
    controller = experiment.controller("adaptive")
    reference = experiment.reference
    plant = RadauPlant(experiment)
    n = plant.n
    y = np.concatenate([reference.q[0], np.zeros(2 * n)])
    samples = len(shipped.t)
    q = np.empty((samples, n))
    T = timing.control_period
    for k in range(samples):
        t = k * T
        q[k] = y[:n]
        tau, _ = controller.step(t, y[:n], y[n:2 * n], reference.q[k], reference.v[k],
                                 reference.a[k])
        controller.observe_applied_torque(tau)
        if k + 1 < samples:
            solution = solve_ivp(plant.rhs, (t, t + T), y, method="Radau", rtol=1e-9,
                                 atol=1e-12, args=(tau,))
            assert solution.success, solution.message
            y = solution.y[:, -1]
    q_d = reference.q[:samples]
    radau = tracking_metrics(shipped.t, q, q_d)
    assert abs(shipped.metrics["E_A"] / radau["E_A"] - 1) <= 1e-3
    e_radau = q - q_d
    assert np.abs(shipped.e - e_radau).max() <= 0.01 * np.abs(e_radau).max()


# ------------------------------------------------------------------ apfc convergence


def test_convergence_report_measures_both_methods_against_the_reference(tmp_path, capsys):
    from apfc.cli import main

    path = PAPER_SCARA  # the whole paper run: about 10 s for the report
    out = tmp_path / "report.json"
    assert main(["convergence", str(path), "--repeats", "1", "--json", str(out)]) == 0
    report = json.loads(out.read_text())
    rows = {(r["method"], r["substeps"]): r for r in report["rows"]}
    assert {m for m, _ in rows} == {"semi_implicit_euler", "rosenbrock2"}
    # The errors fall with the step for each method, and the reference's own error (by
    # Richardson) is at least 20 times below every row's.
    for method in ("semi_implicit_euler", "rosenbrock2"):
        ladder = sorted(s for m, s in rows if m == method)
        errors = [rows[method, s]["e_error"] for s in ladder]
        assert all(a > b for a, b in zip(errors, errors[1:])), errors
        assert all("order" in rows[method, s] for s in ladder[1:])
    assert report["reference"]["error_estimate"]["e_error"] < 0.05 * min(
        r["e_error"] for r in report["rows"])
    assert rows["rosenbrock2", 2]["e_error"] < rows["semi_implicit_euler", 10]["e_error"]
    assert "| rosenbrock2 | 0.0005 |" in capsys.readouterr().out


def test_convergence_bad_input_is_one_line(tmp_path, capsys):
    from apfc.cli import main

    assert main(["convergence", str(PAPER_SCARA), "--repeats", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--repeats" in err and len(err.splitlines()) == 1
    assert main(["convergence", str(tmp_path / "missing.toml")]) == 2
    err = capsys.readouterr().err.strip()
    assert "missing.toml" in err and len(err.splitlines()) == 1


@pytest.mark.parametrize("path", sorted((Path(__file__).resolve().parent.parent / "docs" / "results"
                                         / "convergence").glob("*.json")), ids=lambda p: p.stem)
def test_performance_page_holds_the_generated_convergence_tables(path):
    from apfc.studies.convergence import markdown_table

    page = (Path(__file__).resolve().parent.parent / "docs" / "performance.md").read_text()
    assert markdown_table(json.loads(path.read_text())) in page, (
        f"docs/performance.md is stale: run python -m apfc.studies.convergence {path}")


# ------------------------------------------------------------------ timing.plant_tolerance


def test_a_tolerance_splits_the_step_and_buys_accuracy():
    """rosenbrock2 at one substep per control period, with and without a tolerance, against
    the run at 100 substeps: the tolerance splits some substeps and lowers the e(t) error."""
    reference = simulate(variant(PAPER_SCARA, plant_method="rosenbrock2", plant_step=1e-5,
                                 plant_tolerance=None), "adaptive")
    scale = np.abs(reference.e).max()
    whole = simulate(variant(PAPER_SCARA, plant_method="rosenbrock2", plant_step=1e-3,
                             plant_tolerance=None), "adaptive")
    split = simulate(variant(PAPER_SCARA, plant_method="rosenbrock2", plant_step=1e-3,
                             plant_tolerance=1e-7), "adaptive")
    error_whole = np.abs(whole.e - reference.e).max() / scale
    error_split = np.abs(split.e - reference.e).max() / scale
    assert error_split < 0.5 * error_whole, (error_whole, error_split)


@pytest.mark.parametrize("plant", ["pinocchio", "mujoco"])
def test_the_tolerance_report_counts_the_splits_and_the_misses(plant):
    """The plant's step tally against the rule of docs/method.md §2.1, on both plants: a
    tolerance no step misses (1e3, 1e6 rad) never splits (one step a substep, none missed),
    and the same unsplit steps' scaled estimate (2.1e) is inversely proportional to it; one
    no split can meet (1e-14) takes the finest split, 2^6 steps, at every substep and
    misses at every one; the shipped 1e-3 splits some and misses none on paper_scara. The
    steps are also the sum of last_pieces over substeps stepped by hand, and reset zeroes
    the tally."""
    from apfc.simulation import build_plant as scenario_plant

    short = {"duration": 0.11, "plant_step": 1e-3}
    unscaled = []
    for tolerance, expect in ((1e3, "whole"), (1e6, "whole"), (1e-14, "finest"),
                              (1e-3, "shipped")):
        # the shipped case is the whole run: the 0.11 s one compresses the reference into
        # accelerations 400 times the paper's, and misses 1e-3 at a few substeps
        duration = 2.2 if expect == "shipped" else short["duration"]
        scenario = variant(PAPER_SCARA, **{**short, "duration": duration},
                           plant_tolerance=tolerance)
        report = simulate(scenario, "pid", plant).metrics["plant_tolerance"]
        substeps = round(duration / 1e-3)
        assert report["tolerance"] == tolerance and report["substeps"] == substeps
        if expect == "whole":
            assert report["steps"] == substeps and report["missed"] == 0
            assert report["worst_error"] <= 1.0
            unscaled.append(report["worst_error"] * tolerance)
        elif expect == "finest":
            assert report["steps"] == 64 * substeps and report["missed"] == substeps
            assert report["worst_error"] > 1.0
        else:
            assert substeps < report["steps"] < 64 * substeps and report["missed"] == 0
    assert unscaled[0] == pytest.approx(unscaled[1], rel=1e-12)
    model = scenario_plant(variant(PAPER_SCARA, **short, plant_tolerance=1e-6), plant)
    tau = np.array([5.0, -2.0, 30.0, 0.1])
    pieces = 0
    for _ in range(20):
        model.substep(tau)
        pieces += model.last_pieces
    assert model.step_tally.substeps == 20 and model.step_tally.steps == pieces
    model.reset(model.q, model.v)
    assert (model.step_tally.substeps, model.step_tally.steps, model.step_tally.missed,
            model.step_tally.worst_error) == (0, 0, 0, 0.0)


def test_a_run_without_a_tolerance_reports_none():
    result = simulate(variant(PAPER_SCARA, duration=0.11, plant_tolerance=None), "pid")
    assert "plant_tolerance" not in result.metrics


@pytest.mark.parametrize("tolerance", [0.0, -1e-3])
def test_a_non_positive_tolerance_is_one_error(tolerance):
    with pytest.raises(ScenarioError, match=r"timing\.plant_tolerance"):
        variant(PAPER_SCARA, plant_method="rosenbrock2", plant_tolerance=tolerance)
    scenario = Scenario.from_toml(PAPER_SCARA)
    plant = _core.PinocchioPlant(scenario.robot_model().core, 1.0, 0.01, [], 1e-4, "rosenbrock2")
    with pytest.raises(ValueError) as error:
        plant.tolerance = -1e-3
    assert "\n" not in str(error.value) and "tolerance" in str(error.value)


def test_a_tolerance_with_the_fixed_step_is_one_error():
    with pytest.raises(ScenarioError) as error:
        variant(PAPER_SCARA, plant_method="semi_implicit_euler", plant_step=1e-4,
                plant_tolerance=1e-6)
    assert "plant_tolerance" in str(error.value) and "rosenbrock2" in str(error.value)
    scenario = Scenario.from_toml(PAPER_SCARA)
    for plant in (_core.PinocchioPlant(scenario.robot_model().core, 1.0, 0.01, [], 1e-4),
                  build_plant(scenario.robot_model(), 1.0, 0.01, [], 1e-4)):
        with pytest.raises(ValueError) as error:
            plant.tolerance = 1e-6
        message = str(error.value)
        assert "\n" not in message and "semi_implicit_euler" in message
