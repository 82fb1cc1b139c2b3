"""Closed-loop properties of the paper's controllers on the simulated plant (docs/method.md §6-§8).

The plant (arm + true payload + LuGre, C++) is integrated independently of the
controllers' model; the expectations are the paper's Lyapunov argument, its tracking
guarantee, and parameter convergence under persistent excitation."""

import copy
import tomllib

import numpy as np
import pytest

import apfc
from apfc import _core, controllers
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA
from apfc.simulation import simulate

PAPER = tomllib.loads(PAPER_SCARA.read_text())


def paper_scenario(**edits) -> Scenario:
    """The shipped paper scenario with top-level tables replaced or updated."""
    document = copy.deepcopy(PAPER)
    for key, value in edits.items():
        if isinstance(value, dict) and isinstance(document.get(key), dict):
            document[key] = {**document[key], **value}
        else:
            document[key] = value
    return Scenario.from_dict(document, source=PAPER_SCARA)


@pytest.fixture(scope="module")
def paper_runs():
    scenario = Scenario.from_toml(PAPER_SCARA)
    return scenario, {name: simulate(scenario, name) for name in
                      ("pid", "model_based", "adaptive_paper", "adaptive_robust", "adaptive")}


# --------------------------------------------------------------------------- Lyapunov


def lyapunov_run(control_period):
    """No friction, the exact arm model, no friction adaptation: V' = -S^T K_S S exactly
    in continuous time (docs/method.md §6). The controller runs at every plant step."""
    adaptive = dict(PAPER["controllers"]["adaptive"], D_FM=0.0, Gamma_FS=0.0, Gamma_FD=0.0)
    scenario = paper_scenario(
        friction=[], timing={"duration": 2.2, "control_period": control_period,
                             "plant_step": control_period},
        controllers={**PAPER["controllers"], "adaptive": adaptive})
    return scenario, simulate(scenario, "adaptive_paper")


def test_lyapunov_function_never_rises_beyond_the_discretization_error():
    """V decreases; a step raises it only by the sampling error, which is O(dt^2) per step
    (it shrinks fourfold when the period halves), and all rises together stay below
    0.1 % of V(0) at a 10 kHz control rate."""
    worst = []
    for control_period in (1e-4, 5e-5):
        _, result = lyapunov_run(control_period)
        V = result.V
        assert V[0] > 0  # the payload estimates start at zero: a parameter error
        assert V[-1] < 1e-3 * V[0]
        rises = np.clip(np.diff(V), 0.0, None)
        assert rises.sum() < 1e-3 * V[0]
        worst.append(rises.max() / V[0])
    assert worst[0] < 1e-4
    assert worst[1] < worst[0] / 3


def test_lyapunov_derivative_is_minus_S_K_S_S():
    """V(t) - V(0) = -int S^T K_S S dt, with an error that shrinks with the period."""
    gaps = []
    for control_period in (1e-4, 5e-5):
        scenario, result = lyapunov_run(control_period)
        K_S = controllers.per_joint(scenario.controllers.K_S, 4, "K_S")
        dissipation = np.einsum("ki,i,ki->k", result.S, K_S, result.S)
        integral = np.concatenate([[0.0], np.cumsum(0.5 * (dissipation[1:] + dissipation[:-1])
                                                    * np.diff(result.t))])
        gap = np.abs(result.V - result.V[0] + integral).max() / result.V[0]
        gaps.append(gap)
    assert gaps[0] < 0.005, gaps
    assert gaps[1] < 0.6 * gaps[0], gaps


# ------------------------------------------------------------------ payload estimation


def test_payload_estimates_converge_under_exciting_motion():
    """No friction, an exciting multi-sine motion of every joint: m^ and I^ reach the true
    payload within 2 % (persistent excitation makes the estimates converge)."""
    robot = apfc.robot.builtin.scara()
    mass, inertia = 2.34, 0.0243
    dt, duration = 1e-3, 20.0
    t = np.arange(int(round(duration / dt)) + 1) * dt
    centre = np.array([0.0, 0.8, 0.1, 0.0])
    amplitude = np.array([0.8, 0.7, 0.06, 1.5])
    freqs = np.array([[0.31, 0.73], [0.43, 0.97], [0.37, 1.13], [0.53, 1.31]])
    w = 2 * np.pi * freqs
    # A smooth start: the envelope 1 - exp(-t/0.5) brings q, q', q'' in from rest.
    envelope = 1 - np.exp(-t / 0.5)
    d_env = np.exp(-t / 0.5) / 0.5
    dd_env = -np.exp(-t / 0.5) / 0.25
    s = np.sin(w[None, :, 0] * t[:, None]) + np.sin(w[None, :, 1] * t[:, None])
    ds = w[None, :, 0] * np.cos(w[None, :, 0] * t[:, None]) + w[None, :, 1] * np.cos(
        w[None, :, 1] * t[:, None])
    dds = -(w[None, :, 0] ** 2) * np.sin(w[None, :, 0] * t[:, None]) - (
        w[None, :, 1] ** 2) * np.sin(w[None, :, 1] * t[:, None])
    E, dE, ddE = envelope[:, None], d_env[:, None], dd_env[:, None]
    q = centre + amplitude * E * s / 2
    v = amplitude * (dE * s + E * ds) / 2
    a = amplitude * (ddE * s + 2 * dE * ds + E * dds) / 2

    law = controllers.adaptive(robot, Lambda=25.0, K_S=[120.0, 15.0, 150.0, 1.0], Phi=1e-3,
                               D_FM=0.0, gamma_m=100.0, gamma_I=2.0, Gamma_FS=0.0,
                               Gamma_FD=0.0, v_sw=0.05, dt=dt)
    plant = _core.PinocchioPlant(robot.core, mass, inertia, [], 1e-4)
    plant.reset(q[0], v[0])
    log = _core.run_closed_loop(plant, law, q, v, a, dt, 10, 1e3)
    m_hat, I_hat = log["estimates"][-1, :2]
    assert m_hat == pytest.approx(mass, rel=0.02)
    assert I_hat == pytest.approx(inertia, rel=0.02)


# ---------------------------------------------------------------- the paper's guarantee


def test_adaptive_controller_keeps_S_in_the_boundary_layer(paper_runs):
    """After the start-up transient (0.5 s), |S_i| <= Phi_i within 10 %, and so
    |e_i| <= Phi_i / lambda_i (docs/method.md §6), on the paper scenario with friction."""
    scenario, runs = paper_runs
    result = runs["adaptive_paper"]
    Phi = controllers.per_joint(scenario.controllers.adaptive.Phi, 4, "Phi")
    Lambda = controllers.per_joint(scenario.controllers.Lambda, 4, "Lambda")
    late = result.t > 0.5
    assert np.all(np.abs(result.S[late]) <= 1.1 * Phi)
    assert np.all(np.abs(result.e[late]) <= Phi / Lambda)


# --------------------------------------------------------------------------- ordering


def test_adaptive_beats_pid_and_model_based(paper_runs):
    _, runs = paper_runs
    E = {name: run.metrics["E_A"] for name, run in runs.items()}
    assert E["adaptive_paper"] < E["model_based"]
    assert E["adaptive_paper"] < E["pid"]
    assert E["adaptive"] < E["model_based"]  # the default law too
    assert E["adaptive"] < E["pid"]
    assert E["adaptive_robust"] < E["model_based"]
    assert E["adaptive_robust"] < E["pid"]


@pytest.mark.xfail(strict=True, reason=(
    "the paper has E_A(PID) > E_A(model-based). Here the PID's integral term removes the "
    "unknown payload's weight on the vertical joint 3, which the model-based controller "
    "cannot; see test_model_based_beats_the_same_gains_without_integral"))
def test_paper_ordering_pid_worse_than_model_based(paper_runs):
    _, runs = paper_runs
    assert runs["pid"].metrics["E_A"] > runs["model_based"].metrics["E_A"]


def test_model_based_beats_the_same_gains_without_integral(paper_runs):
    """With K_P = K_S Lambda, K_D = K_S and no integral term, the PID loses to the
    model-based controller, and it loses most on joint 3, which carries the payload."""
    scenario, runs = paper_runs
    pd = dict(PAPER["controllers"]["pid"], Ki=0.0)
    result = simulate(paper_scenario(controllers={**PAPER["controllers"], "pid": pd}), "pid")
    assert result.metrics["E_A"] > runs["model_based"].metrics["E_A"]
    pid_joint3 = runs["pid"].metrics["per_joint"]["E_A"][2]
    assert result.metrics["per_joint"]["E_A"][2] > 5 * pid_joint3


def test_calibration_matches_the_paper_setup(paper_runs):
    from apfc.studies.reproduce import calibration

    scenario, runs = paper_runs
    c = calibration(scenario, runs)
    assert c["payload_mass_ratio"] == pytest.approx(0.20, abs=0.02)
    assert c["payload_inertia_ratio"] == pytest.approx(0.20, abs=0.02)
    for share in c["friction_share_by_controller"].values():
        assert 0.10 <= share <= 0.15
