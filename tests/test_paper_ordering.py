"""paper_ordering_scara.toml gives the paper's full ordering, PID > model-based > adaptive
(docs/sweeps.md, study 1), with its PID's integral time the best of the same grid as
paper_scara.toml's; paper_scara.toml does not (test_closed_loop's expected failure)."""

import tomllib

import pytest

from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_ORDERING_SCARA, PAPER_SCARA
from apfc.simulation import simulate


def E_A(scenario, controller):
    return simulate(scenario, controller).metrics["E_A"]


def test_the_ordering_scenario_gives_the_papers_full_ordering():
    scenario = Scenario.from_toml(PAPER_ORDERING_SCARA)
    pid, model_based, adaptive = (E_A(scenario, c) for c in ("pid", "model_based", "adaptive_paper"))
    assert pid > model_based > adaptive


def test_its_pid_is_the_best_of_the_integral_time_grid():
    # the ordering is not bought with a detuned PID: no integral time of the grid beats it
    document = tomllib.loads(PAPER_ORDERING_SCARA.read_text())
    shipped = E_A(Scenario.from_dict(document), "pid")
    Kp = document["controllers"]["pid"]["Kp"]
    for T_i in (0.02, 0.05, 0.2, 0.5, float("inf")):
        document["controllers"]["pid"]["Ki"] = [k / T_i for k in Kp]
        assert E_A(Scenario.from_dict(document), "pid") > shipped, T_i


def test_it_differs_from_paper_scara_only_where_its_header_says():
    ordering = tomllib.loads(PAPER_ORDERING_SCARA.read_text())
    paper = tomllib.loads(PAPER_SCARA.read_text())
    assert ordering["robot"] == paper["robot"] and ordering["payload"] == paper["payload"]
    assert ordering["timing"] == paper["timing"]
    assert ordering["reference"]["amplitude"] == pytest.approx(
        [1.75 * a for a in paper["reference"]["amplitude"]])
    for mine, theirs in zip(ordering["friction"], paper["friction"]):
        for level in ("Fc", "Fs", "Fv"):
            assert mine[level] == pytest.approx([0.75 * x for x in theirs[level]], rel=1e-12)
        assert mine["sigma0"] == theirs["sigma0"] and mine["vs"] == theirs["vs"]
    for gain in ("Lambda", "K_S"):
        assert ordering["controllers"][gain] == paper["controllers"][gain]
