"""The theta_FD face study (apfc.studies.soak_theta_fd_face, docs/soak.md "theta_FD's face")
at a reduced size: the SCARA only, coarse sensing, a few cycles instead of 3 minutes, two
faces. Its cells are checked against the same soak scenarios run through apfc.simulate
(every sample logged): E_A as numpy's mean |e|, the torque variation as the summed
|diff| of the applied torque."""

import numpy as np
import pytest

from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA
from apfc.simulation import simulate
from apfc.studies import soak, soak_theta_fd_face

SENSING = "coarse"
HOURS = 6.0 / 3600.0  # three 2.2 s cycles, under one E_A window
FACES = (1.0, 0.0)


@pytest.fixture(scope="module")
def scenario():
    return Scenario.from_toml(PAPER_SCARA)


@pytest.fixture(scope="module")
def tau_max(scenario):
    return soak.torque_limits(scenario)


def variation(tau: np.ndarray) -> float:
    return float(np.abs(np.diff(tau, axis=0)).sum())


def test_each_face_cell_is_the_mean_error_and_the_torque_variation_over_the_pids(
        scenario, tau_max):
    cells = soak_theta_fd_face.face_cells(scenario, SENSING, FACES, HOURS, tau_max)
    assert len(cells) == len(FACES)
    pid = simulate(soak.soak_scenario(scenario, "pid", SENSING, HOURS, tau_max), "pid")
    for face, (E_A, ratio) in zip(FACES, cells):
        run_scenario = soak.soak_scenario(scenario, "recommended", SENSING, HOURS, tau_max, face)
        upper = run_scenario.controllers.adaptive.theta_FD_bounds[1]
        np.testing.assert_allclose(upper, face * np.asarray(scenario.controllers.adaptive.D_FM))
        run = simulate(run_scenario, "adaptive_paper")
        assert E_A == pytest.approx(np.abs(run.e).mean(), rel=1e-12)
        assert ratio == pytest.approx(variation(run.tau_applied) / variation(pid.tau_applied),
                                      rel=1e-12)


def test_the_printed_table_has_a_row_per_scenario_and_sensing_and_a_cell_per_face(capsys):
    assert soak_theta_fd_face.main(["--minutes", "0.05", "--faces", "1", "--scenarios",
                                    "paper_scara", "--sensing", "coarse", "good"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "| soak | c = 1: E_A, TV/PID |"
    assert [line.split(" | ")[0] for line in lines[2:]] == ["| paper_scara, coarse",
                                                            "| paper_scara, good"]
    for line in lines[2:]:
        E_A, ratio = (float(x) for x in line.split(" | ")[1].rstrip(" |").split(", "))
        assert 0 < E_A < 1 and ratio > 0
