"""Per-process caches of scenario building: the robot per [robot] table (keyed by the URDF's
content too) and the reference per [reference] table and timing. Scenarios that differ only
elsewhere share them; a different table or an edited URDF gets a fresh one; a run on cached
parts is bit-for-bit the run on freshly built ones."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from apfc.robot import builtin as robots
from apfc import scenario as scenario_module
from apfc.simulation import simulate

from scenario_helpers import doc, load  # noqa: F401 (doc is a fixture)


def test_scenarios_with_the_same_robot_table_share_one_robot(tmp_path, doc):
    first = load(tmp_path, doc)
    doc["payload"]["mass"] *= 1.01  # a sweep point: only the payload differs
    second = load(tmp_path, doc)
    assert second.robot_model() is first.robot_model()
    doc["robot"]["payload_offset"] = [0.0, 0.0, 0.01]
    third = load(tmp_path, doc)
    assert third.robot_model() is not first.robot_model()
    assert np.allclose(third.robot_model().payload_offset, [0.0, 0.0, 0.01])


def test_a_run_on_the_cached_robot_equals_one_on_a_fresh_parse(tmp_path, doc):
    cached = simulate(load(tmp_path, doc), "adaptive_paper")
    scenario_module._ROBOT_CACHE.clear()
    fresh = simulate(load(tmp_path, doc), "adaptive_paper")
    assert np.array_equal(cached.q, fresh.q) and np.array_equal(cached.tau, fresh.tau)
    assert cached.metrics["E_A"] == fresh.metrics["E_A"]


def test_an_edited_urdf_file_is_not_served_from_the_cache(tmp_path, doc):
    urdf = tmp_path / "arm.urdf"
    shutil.copy(robots.SCARA_URDF, urdf)
    doc["robot"] = {"urdf": "arm.urdf", "payload_frame": "tool_flange"}
    before = load(tmp_path, doc).robot_model()
    text = urdf.read_text()
    assert '"tool_flange"' in text
    urdf.write_text(text.replace('"tool_flange"', '"flange"'))  # the link renamed
    with pytest.raises(ValueError, match="tool_flange"):  # the stale robot would load
        load(tmp_path, doc)
    doc["robot"]["payload_frame"] = "flange"
    after = load(tmp_path, doc).robot_model()
    assert after is not before and after.payload_frame == "flange"


def test_scenarios_with_the_same_reference_and_timing_share_one_reference(tmp_path, doc):
    first = load(tmp_path, doc)
    doc["payload"]["mass"] *= 1.01
    second = load(tmp_path, doc)
    assert second.reference_samples() is first.reference_samples()
    assert not first.reference_samples().q.flags.writeable  # so sharing it is safe
    doc["reference"]["amplitude"] = [2 * a for a in doc["reference"]["amplitude"]]
    third = load(tmp_path, doc)
    assert third.reference_samples() is not first.reference_samples()
    assert np.allclose(third.reference_samples().q - third.reference_samples().q[0],
                       2 * (first.reference_samples().q - first.reference_samples().q[0]))


def test_the_gains_check_is_skipped_only_for_gains_robot_and_period_already_checked(
        tmp_path, doc, monkeypatch):
    """Scenario.build() builds every controller once to check the gains; a scenario whose
    robot, gains and control period were checked before skips that (a sweep's payload
    points), any other change is checked again, and bad gains still fail."""
    from apfc.errors import GainsError
    from apfc.scenario import Experiment

    built = []
    original = Experiment.controller
    monkeypatch.setattr(Experiment, "controller",
                        lambda self, name: built.append(name) or original(self, name))
    from apfc.controllers import registry
    every = len(registry.names())  # each registered controller once
    scenario_module._GAINS_CHECKED.clear()
    load(tmp_path, doc)
    assert len(built) == every
    doc["payload"]["mass"] *= 1.01
    load(tmp_path, doc)
    assert len(built) == every  # same robot, gains and period: not checked again
    doc["controllers"]["adaptive"]["gamma_m"] = 2 * doc["controllers"]["adaptive"]["gamma_m"]
    load(tmp_path, doc)
    assert len(built) == 2 * every
    doc["controllers"]["K_S"] = [1.0] * 5  # one too many: only the C++ build sees it
    with pytest.raises(GainsError):
        load(tmp_path, doc)
    with pytest.raises(GainsError):  # a failure is never remembered as a pass
        load(tmp_path, doc)
