"""The own-robot ablation (apfc.studies.own_robot_ablation, docs/own-robot.md) at a reduced
size: a shortened SCARA scenario written to a file (the study reads a TOML, as it reads
`apfc init`'s), two payload scales, three of the variants. Its E_A cells (mrad) are parsed
back and checked against the time mean of |e| (trapezoid rule, docs/method.md §8) of runs
whose change is made here by hand."""

import copy

import numpy as np
import pytest

from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA
from apfc.simulation import simulate
from apfc.studies import own_robot_ablation
from scenario_helpers import dump_toml

SCALES = (1.0, 2.0)
VARIANTS = ("as written", "PID K_I = 0", "Gamma_FD x0")
HALF = 0.5  # the cycle in half the time (1.1 s) over half the amplitude: the same speeds


def time_mean_abs(result) -> np.ndarray:
    """Per joint 1/T int |e_i| dt (docs/method.md §8's E_A), by the trapezoid rule."""
    e, t = np.abs(result.e), result.t
    return ((e[1:] + e[:-1]) / 2 * np.diff(t)[:, None]).sum(axis=0) / (t[-1] - t[0])


@pytest.fixture(scope="module")
def document():
    document = Scenario.from_toml(PAPER_SCARA).model_dump(exclude={"source"}, exclude_none=True)
    document["timing"]["duration"] *= HALF
    document["reference"]["amplitude"] = (HALF * np.asarray(document["reference"]["amplitude"])
                                          ).tolist()
    return document


@pytest.fixture(scope="module")
def path(document, tmp_path_factory):
    path = tmp_path_factory.mktemp("ablation") / "short.toml"
    path.write_text(dump_toml(document))
    return path


@pytest.fixture(scope="module")
def table(path):
    return own_robot_ablation.ablate(path, SCALES, VARIANTS)


def rows(table):
    return {tuple(cells[:3]): cells[3:] for cells in
            ([c.strip() for c in line.strip("|").split("|")] for line in table[3:])}


def test_the_table_has_a_row_per_scale_variant_and_controller(table):
    assert table[0].endswith("E_A per joint in mrad (joint1, joint2, joint3, joint4)")
    assert table[1] == "| payload | variant | controller | E_A | per joint | m^ / m | I^ / I |"
    assert list(rows(table)) == [
        (scale, variant, controller) for scale in ("1 x", "2 x")
        for variant, controller in (("as written", "pid"), ("as written", "adaptive_paper"),
                                    ("PID K_I = 0", "pid"), ("Gamma_FD x0", "adaptive_paper"))]
    for cells in rows(table).values():
        assert len(cells[1].split()) == 4  # one E_A per joint


def run(document, scale, controller, change=None):
    changed = copy.deepcopy(document)
    changed["payload"]["mass"] *= scale
    changed["payload"]["inertia"] *= scale
    if change is not None:
        change(changed["controllers"])
    return simulate(Scenario.from_dict(changed, source=PAPER_SCARA), controller)


def zero(table, key):
    def change(controllers):
        controllers[table][key] = (0.0 * np.asarray(controllers[table][key])).tolist()
    return change


@pytest.mark.parametrize("scale, variant, controller, change", [
    (1.0, "as written", "pid", None),
    (2.0, "as written", "adaptive_paper", None),
    (2.0, "PID K_I = 0", "pid", zero("pid", "Ki")),
    (1.0, "Gamma_FD x0", "adaptive_paper", zero("adaptive", "Gamma_FD")),
])
def test_each_cell_is_the_mean_error_of_the_run_changed_by_hand(
        document, table, scale, variant, controller, change):
    cells = rows(table)[(own_robot_ablation.fmt(scale) + " x", variant, controller)]
    per_joint = time_mean_abs(run(document, scale, controller, change))
    assert float(cells[0]) == pytest.approx(1e3 * per_joint.mean(), rel=5e-3)
    np.testing.assert_allclose([float(x) for x in cells[1].split()], 1e3 * per_joint, rtol=5e-3)
    assert (cells[2] == "-") == (controller == "pid")
