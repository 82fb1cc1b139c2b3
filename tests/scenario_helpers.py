"""Shared by the tests/test_scenario_*.py files: a small TOML writer, the paper's scenario
as a dict to change one thing in, and helpers that write, load and run it.

Each case starts from the shipped file (read with tomllib), changes one thing, writes it to
tmp_path with the small TOML writer below and loads it with `Scenario.from_toml`. Runs are
short (0.2 s) and, unless the case says otherwise, use small amplitudes, so that the
reference stays gentle at that duration.
"""

from __future__ import annotations

import json
import math
import re
import tomllib

import pytest

from apfc import trajectory
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA
from apfc.simulation import simulate

JOINTS = ["joint1", "joint2", "joint3", "joint4"]
SHORT = 0.2  # s: the duration of every run here (200 control periods)
GENTLE_AMPLITUDE = [0.02, -0.02, 0.005, 0.02]


# -- a tiny TOML writer: every top-level key on one line, tables written inline ------------

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _toml_key(key: str) -> str:
    return key if _BARE_KEY.match(key) else json.dumps(key)


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # JSON's escapes are valid in TOML basic strings
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(item) for item in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(v)}"
                               for k, v in value.items()) + "}"
    raise TypeError(f"cannot write {type(value).__name__} as TOML")


def dump_toml(document: dict) -> str:
    return "".join(f"{_toml_key(k)} = {_toml_value(v)}\n" for k, v in document.items())


# -- fixtures and helpers --------------------------------------------------------------------


def paper_document() -> dict:
    with PAPER_SCARA.open("rb") as stream:
        return tomllib.load(stream)


@pytest.fixture
def doc():
    """The shipped scenario as a dict, shortened to SHORT seconds with gentle amplitudes."""
    document = paper_document()
    document["timing"]["duration"] = SHORT
    document["reference"]["amplitude"] = list(GENTLE_AMPLITUDE)
    return document


def write(tmp_path, document, name="scenario.toml"):
    path = tmp_path / name
    path.write_text(dump_toml(document))
    return path


def load(tmp_path, document) -> Scenario:
    return Scenario.from_toml(write(tmp_path, document))


def load_and_run(tmp_path, document, controller):
    """Load, then run: a problem may be caught by either (the test accepts both)."""
    return simulate(load(tmp_path, document), controller)


def gentle_reference(n=4, duration=SHORT, dt=1e-3) -> trajectory.Reference:
    start = [-0.5, 0.6, 0.05, -1.0][:n] + [0.0] * max(0, n - 4)
    return trajectory.back_and_forth(start, GENTLE_AMPLITUDE[:n] + [0.01] * max(0, n - 4),
                                     duration=duration, dt=dt)


def csv_document(doc, path="reference.csv") -> dict:
    doc["reference"] = {"kind": "csv", "path": path}
    return doc


def set_in(document, dotted: str, value):
    *parents, last = dotted.split(".")
    table = document
    for part in parents:
        table = table[int(part)] if isinstance(table, list) else table[part]
    if isinstance(table, list):
        table[int(last)] = value
    else:
        table[last] = value


def delete_in(document, dotted: str):
    *parents, last = dotted.split(".")
    table = document
    for part in parents:
        table = table[int(part)] if isinstance(table, list) else table[part]
    del table[last]


def half_cycle_scara(half: float = 0.5) -> Scenario:
    """The paper's SCARA with its cycle in `half` the time over `half` the amplitude (the
    same speeds), for the studies' reduced tests. scenario_document keeps in
    [controllers.adaptive] only the fields the file sets (the default law refuses a table
    that sets its defining fields to the paper's values)."""
    import numpy as np

    from apfc.controllers.variants import scenario_document

    document = scenario_document(Scenario.from_toml(PAPER_SCARA))
    document["timing"]["duration"] *= half
    document["reference"]["amplitude"] = (half * np.asarray(document["reference"]["amplitude"])
                                          ).tolist()
    return Scenario.from_dict(document, source=PAPER_SCARA)


def comparison_through_an_event(candidate) -> dict:
    """separation.measure of `candidate` at the comparison tests' reduced size: the half
    cycle SCARA, one sensing cycle and 35 s of the soak, whose first payload event is at
    30 s."""
    from apfc.studies import separation

    return separation.measure(half_cycle_scara(0.5), cycles=1, soak_hours=35.0 / 3600,
                              candidate=candidate)


def docs_table_cells(study_main, markers, rows, tmp_path) -> list[list[str]]:
    """A study's docs table written from a JSON of `rows` (`study_main` with --from-json
    into a page of nothing but its markers, what surrounds them kept), as the cells of each
    line between the markers, the header and the rule included."""
    json_path, docs = tmp_path / "study.json", tmp_path / "page.md"
    json_path.write_text(json.dumps({"rows": rows}))
    docs.write_text("before\n" + "\n".join(markers) + "\nafter\n")
    assert study_main(["--from-json", "--json", str(json_path), "--docs", str(docs)]) == 0
    text = docs.read_text()
    assert text.startswith("before\n") and text.endswith("after\n")
    lines = text.split(markers[0])[1].split(markers[1])[0].strip().splitlines()
    return [[c.strip() for c in line.strip("|").split("|")] for line in lines]


def assert_comparison_cells(cells, candidate: dict, default: dict) -> None:
    """One row of a comparison table (apfc.studies.separation.table) against its JSON
    entries: the soak's and the sensing runs' E_A ratios, and the candidate's m^, I^ errors."""
    assert float(cells[1]) == pytest.approx(candidate["soak"]["E_A_mean"]
                                            / default["soak"]["E_A_mean"], rel=5e-3)
    assert float(cells[2]) == pytest.approx(candidate["sensing"]["E_A"]
                                            / default["sensing"]["E_A"], rel=5e-3)
    m, inertia = (float(x.strip(" %")) for x in cells[4].split(","))
    found = candidate["identification"]
    assert m == pytest.approx(100 * found["m_error"], rel=5e-3, abs=1e-3)
    assert inertia == pytest.approx(100 * found["I_error"], rel=5e-3, abs=1e-3)


def assert_another_run_without_events(row: dict, key: str) -> None:
    """A candidate that acts without payload events (its JSON entry `key`) against the
    default law's in the same comparison row: another identification and another sensing
    run's E_A, and both soaks ok."""
    candidate, default = row["variants"][key], row["variants"]["recommended"]
    assert candidate["identification"] != default["identification"]
    assert candidate["sensing"]["E_A"] != default["sensing"]["E_A"]
    assert candidate["soak"]["status"] == default["soak"]["status"] == "ok"
