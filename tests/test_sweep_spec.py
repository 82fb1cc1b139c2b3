"""Sweep specs: dotted paths, grids and seeded draws, stable run ids, and bad specs."""

import tomllib

import numpy as np
import pytest
from scipy import stats

from apfc.scenario.shipped import PAPER_SCARA
from apfc.sweep.spec import SweepSpec, apply


def base_document():
    return tomllib.loads(PAPER_SCARA.read_text())


def spec(axes, **extra):
    return SweepSpec.from_dict({"scenario": "scara", "axes": axes, **extra})


def test_scaled_friction_path_multiplies_every_joint_and_a_named_joint_only_its_own():
    document, expected = base_document(), base_document()
    apply(document, "friction.Fc", 2.0, scale=True)
    for joint, original in zip(document["friction"], expected["friction"]):
        assert joint["Fc"] == [2.0 * v for v in original["Fc"]]
        assert joint["Fs"] == original["Fs"]
    document = base_document()
    apply(document, "friction.joint2.Fv", 0.5, scale=True)
    for joint, original in zip(document["friction"], expected["friction"]):
        factor = 0.5 if joint["joint"] == "joint2" else 1.0
        assert joint["Fv"] == [factor * v for v in original["Fv"]]


def test_point_documents_apply_every_axis_and_set():
    s = spec([{"name": "payload", "path": ["payload.mass", "payload.inertia"], "scale": True,
               "values": [0.5, 2.0]},
              {"path": "controllers.adaptive.gamma_m", "values": [10.0, 50.0, 100.0]}],
             set={"timing.duration": 0.5}, controllers=["pid", "adaptive"])
    base = base_document()
    points = s.points()
    assert len(points) == 6 and len(s.runs()) == 12
    for point in points:
        document = s.document(point)
        assert document["payload"]["mass"] == pytest.approx(base["payload"]["mass"] * point["payload"])
        assert document["payload"]["inertia"] == pytest.approx(
            base["payload"]["inertia"] * point["payload"])
        assert document["controllers"]["adaptive"]["gamma_m"] == point["controllers.adaptive.gamma_m"]
        assert document["timing"]["duration"] == 0.5
        assert document["reference"] == base["reference"]  # untouched
    assert s.scenario(points[0]).timing.duration == 0.5


def test_random_draws_are_seeded_in_bounds_and_distributed_as_asked():
    axes = [{"name": "u", "path": "payload.mass", "distribution": "uniform", "low": 1.0, "high": 3.0},
            {"name": "g", "path": "controllers.adaptive.gamma_m", "distribution": "log-uniform",
             "low": 1.0, "high": 1000.0},
            {"name": "n", "path": "controllers.adaptive.gamma_I", "distribution": "normal",
             "mean": 5.0, "std": 0.5}]
    first = spec(axes, samples=400, seed=3)
    again = spec(axes, samples=400, seed=3)
    other = spec(axes, samples=400, seed=4)
    points = first.points()
    assert points == again.points()
    assert [r.run_id for r in first.runs()] == [r.run_id for r in again.runs()]
    assert points != other.points()
    u = np.array([p["u"] for p in points])
    g = np.array([p["g"] for p in points])
    n = np.array([p["n"] for p in points])
    assert u.min() >= 1.0 and u.max() <= 3.0 and g.min() >= 1.0 and g.max() <= 1000.0
    # Kolmogorov-Smirnov against the asked distributions (fixed seed: deterministic).
    assert stats.kstest(u, stats.uniform(1.0, 2.0).cdf).pvalue > 0.01
    assert stats.kstest(np.log10(g), stats.uniform(0.0, 3.0).cdf).pvalue > 0.01
    assert stats.kstest(n, stats.norm(5.0, 0.5).cdf).pvalue > 0.01
    # Each axis has its own stream: adding an axis does not change the others' draws.
    fewer = spec(axes[:1], samples=400, seed=3)
    assert [p["u"] for p in fewer.points()] == list(u)


def test_grid_times_draws_and_run_ids_stable_unique_and_tied_to_the_base():
    axes = [{"path": "payload.mass", "grid": {"start": 1.0, "stop": 3.0, "num": 3}},
            {"name": "vsw", "path": "controllers.adaptive.v_sw", "distribution": "log-uniform",
             "low": 0.01, "high": 0.2}]
    s = spec(axes, samples=4, controllers=["pid", "adaptive"])
    assert len(s.points()) == 12
    assert sorted({p["payload.mass"] for p in s.points()}) == [1.0, 2.0, 3.0]
    ids = [r.run_id for r in s.runs()]
    assert len(set(ids)) == len(ids) == 24
    changed = spec(axes, samples=4, controllers=["pid", "adaptive"],
                   set={"timing.duration": 1.1})
    assert not set(ids) & {r.run_id for r in changed.runs()}


def test_a_log_grid_is_geometric():
    s = spec([{"path": "controllers.adaptive.gamma_m",
               "grid": {"start": 1.0, "stop": 100.0, "num": 3, "spacing": "log"}}])
    assert [p["controllers.adaptive.gamma_m"] for p in s.points()] == pytest.approx([1, 10, 100])


BAD_SPECS = [
    ([{"path": "payload.mas", "values": [1.0]}], "axis 'payload.mas': unknown path"),
    ([{"path": "controlers.adaptive.gamma_m", "values": [1.0]}],
     "axis 'controlers.adaptive.gamma_m': unknown path"),
    ([{"path": "payload.mass.value", "values": [1.0]}], "axis 'payload.mass.value': unknown path"),
    ([{"name": "m", "path": "payload.mass", "values": []}], "axis 'm': the grid is empty"),
    ([{"name": "m", "path": "payload.mass", "grid": {"start": 0, "stop": 1, "num": 0}}],
     "axis 'm': the grid is empty"),
    ([{"name": "m", "path": "payload.mass", "distribution": "gaussian", "mean": 1, "std": 1}],
     "axis 'm': unknown distribution 'gaussian'"),
    ([{"name": "m", "path": "payload.mass", "distribution": "uniform", "low": 2, "high": 1}],
     "axis 'm': a uniform distribution needs low < high"),
    ([{"name": "m", "path": "payload.mass", "distribution": "log-uniform", "low": 0, "high": 1}],
     "axis 'm': a log-uniform distribution needs low > 0"),
    ([{"name": "m", "path": "payload.mass", "distribution": "normal", "mean": 1, "std": 0}],
     "axis 'm': a normal distribution needs std > 0"),
    ([{"name": "m", "path": "payload.mass", "distribution": "normal", "low": 1, "std": 1}],
     "axis 'm': a normal distribution takes mean and std"),
    ([{"name": "m", "path": "payload.mass", "values": [1.0, -1.0]}],
     "axis 'm' = -1.0: the scenario rejects it: payload.mass"),
    ([{"name": "vs", "path": "friction.vs", "scale": True, "values": [1.0, 0.0]}],
     "axis 'vs' = 0.0: the scenario rejects it"),
    ([{"name": "m", "path": "payload.mass", "distribution": "normal", "mean": 0.1, "std": 1.0}],
     "axis 'm' = -"),  # a draw below zero: the scenario rejects the extreme draw
    ([{"name": "r", "path": "robot.name", "scale": True, "values": [2.0]}],
     "axis 'r': cannot scale 'robot.name'"),
    ([{"name": "m", "path": "payload.mass"}],
     "axis 'm': give exactly one of 'values', 'grid' or 'distribution'"),
    ([{"name": "m", "path": "payload.mass", "values": [1.0], "step": 1}],
     "axis 'm': unknown key(s) step"),
    ([{"name": "m", "path": "payload.mass", "values": [1.0]},
      {"name": "m", "path": "payload.inertia", "values": [1.0]}], "axis name(s) m given twice"),
    ([{"name": "status", "path": "payload.mass", "values": [1.0]}], "axis 'status'"),
]


@pytest.mark.parametrize("axes, message", BAD_SPECS, ids=[m for _, m in BAD_SPECS])
def test_bad_axes_get_one_line_errors_naming_the_axis(axes, message):
    samples = 50 if any("distribution" in a for a in axes) else 0
    with pytest.raises(ValueError) as error:
        spec(axes, samples=samples)
    assert message in str(error.value)
    assert "\n" not in str(error.value)


@pytest.mark.parametrize("document, message", [
    ({"axes": []}, "'scenario'"),
    ({"scenario": "nonesuch.toml"}, "scenario 'nonesuch.toml' is neither"),
    ({"scenario": "scara", "controllers": ["lqr"]}, "unknown controllers 'lqr'"),
    ({"scenario": "scara", "plants": ["gazebo"]}, "unknown plants 'gazebo'"),
    ({"scenario": "scara", "samples": 10}, "'samples' is given but no axis is random"),
    ({"scenario": "scara", "axes": [{"path": "payload.mass", "distribution": "uniform",
                                      "low": 1, "high": 2}]}, "random axes need 'samples'"),
    ({"scenario": "scara", "set": {"timing.duration": -1.0}}, "timing.duration"),
    ({"scenario": "scara", "set": {"payload.nope": 1.0}}, "payload.nope"),
    ({"scenario": "scara", "seeds": 1}, "unknown key(s) seeds"),
    ({"scenario": "scara", "batch_size": 0}, "'batch_size' must be an integer >= 1"),
])
def test_bad_spec_fields_get_one_line_errors(document, message):
    with pytest.raises(ValueError) as error:
        SweepSpec.from_dict(document)
    assert message in str(error.value)
    assert "\n" not in str(error.value)


def test_spec_files_resolve_the_scenario_beside_them(tmp_path):
    scenario = tmp_path / "my.toml"
    scenario.write_text(PAPER_SCARA.read_text().replace('name = "paper_scara"', 'name = "mine"'))
    path = tmp_path / "spec.toml"
    path.write_text('scenario = "my.toml"\n[[axes]]\npath = "payload.mass"\nvalues = [1.0]\n')
    s = SweepSpec.from_toml(path)
    assert s.name == "spec" and s.scenario(s.points()[0]).name == "mine"
    path.write_text("scenario = [")
    with pytest.raises(ValueError, match="not valid TOML"):
        SweepSpec.from_toml(path)


def test_point_documents_equal_deep_copies_with_the_axes_applied_and_leave_the_base_alone():
    """document() copies only the tables along the axes' paths: each point's document
    equals the deep copy of the base with apply() run on it, and the base never changes."""
    import copy

    s = spec([{"path": "friction.Fc", "scale": True, "values": [0.5, 0.9]},
              {"path": "friction.joint2.Fv", "scale": True, "values": [0.1, 3.0]},
              {"name": "payload", "path": ["payload.mass", "payload.inertia"], "scale": True,
               "values": [0.5, 1.5]},
              {"path": "reference.amplitude", "scale": True, "values": [0.8]},
              {"path": "controllers.adaptive.gamma_m", "values": [10.0, 50.0]}])
    base_before = copy.deepcopy(s.base)
    for point in s.points():
        expected = copy.deepcopy(s.base)
        for axis in s.axes:
            for path in axis.paths:
                apply(expected, path, point[axis.name], axis.scale)
        # the payload axis moves the true payload; the base's stays the rated one
        expected["payload"].update(rated_mass=s.base["payload"]["mass"],
                                   rated_inertia=s.base["payload"]["inertia"])
        assert s.document(point) == expected
    assert s.base == base_before
    document = s.document(s.points()[0])
    assert document["friction"] is not s.base["friction"]
    assert document["timing"] is s.base["timing"]  # untouched tables are shared


def test_a_points_scenario_is_the_one_from_dict_gives_and_its_errors_read_the_same():
    """scenario() validates only the tables a point's axes changed, on a copy of the base's
    Scenario: each point's Scenario equals Scenario.from_dict of its document (fields,
    the fields given, the built experiment's arrays), a field the base lacks included; a
    point the schema or the build rejects raises from_dict's error, word for word."""
    from apfc.scenario import Scenario

    s = spec([{"path": "friction.joint2.Fv", "scale": True, "values": [0.5, 2.0]},
              {"name": "payload", "path": ["payload.mass", "payload.inertia"], "scale": True,
               "values": [0.5, 1.5]},
              {"path": "controllers.adaptive.v_sw", "values": [0.02, 0.1]},
              {"path": "controllers.adaptive.composite_time_constant", "values": [0.2]}])
    assert "composite_time_constant" not in s.base["controllers"]["adaptive"]
    for point in s.points():
        got, expected = s.scenario(point), Scenario.from_dict(s.document(point),
                                                              source=s.source)
        # (== would compare the private built experiments, equal only to themselves)
        assert got.__dict__ == expected.__dict__
        assert got.model_fields_set == expected.model_fields_set
        assert got is not s.scenario(point)  # a copy per point: nothing is shared mutably
        built, reference = got.build(), expected.build()
        for name in ("true_theta_FS", "v_sw"):
            np.testing.assert_array_equal(getattr(built, name), getattr(reference, name))
        assert [f.Fv for f in built.friction] == [f.Fv for f in reference.friction]
        assert built.scenario.controllers.adaptive.composite_time_constant == 0.2
    # each axis alone is valid, the two together are not: on a base with a plant step of
    # 0.5 ms, plant_step 1/3 ms does not divide a control period of 5.5 ms (the schema), a
    # period of 2.2 s does not divide a duration of 3.3 s (the build)
    half_ms = {"duration": 2.2, "control_period": 1e-3, "plant_step": 5e-4,
               "plant_method": "rosenbrock2"}
    bad = spec([{"path": "timing.control_period", "values": [5.5e-3]},
                {"path": "timing.plant_step", "values": [1e-3 / 3]}], set={"timing": half_ms})
    bad_build = spec([{"path": "timing.duration", "values": [3.3]},
                      {"path": "reference.period", "values": [2.2]}])
    for case in (bad, bad_build):
        point = case.points()[0]
        with pytest.raises(ValueError) as expected:
            Scenario.from_dict(case.document(point), source=case.source)
        with pytest.raises(type(expected.value)) as got:
            case.scenario(point)
        assert str(got.value) == str(expected.value)


def test_a_specs_pickle_leaves_its_caches_behind():
    """A batch's task carries the spec: without its runs and base scenario (rebuilt where
    needed), and equal to it."""
    import pickle

    s = spec([{"name": "payload", "path": ["payload.mass", "payload.inertia"], "scale": True,
               "distribution": "uniform", "low": 0.9, "high": 1.1}], samples=200)
    runs = s.runs()
    s.scenario(s.points()[0])
    copy = pickle.loads(pickle.dumps(s))
    assert copy._runs is None and copy._base_scenario is None
    assert copy.runs() == runs and copy == s
    assert len(pickle.dumps(s)) < 10_000  # the 200 runs would take over 10 kB


def test_a_payload_axis_moves_the_true_payload_and_keeps_the_rated_one():
    """The controllers are designed for the base's payload: a draw of the true payload must
    not shrink the default law's box with it (it would tell the law the truth), nor the
    status rule's bounds (a near-zero draw made every estimate a 'runaway')."""
    from apfc.controllers.variants import RATED_LOAD_FACTOR, default_modifications

    s = spec([{"name": "payload", "path": ["payload.mass", "payload.inertia"], "scale": True,
               "values": [0.02, 1.0, 2.0]}], controllers=["adaptive"])
    base = base_document()["payload"]
    for point in s.points():
        scenario = s.scenario(point)
        assert scenario.payload.mass == pytest.approx(base["mass"] * point["payload"])
        assert scenario.payload.rated == (base["mass"], base["inertia"])
        box = default_modifications(scenario)
        assert box["m_bounds"] == [0.0, RATED_LOAD_FACTOR * base["mass"]]
        assert box["I_bounds"] == [0.0, RATED_LOAD_FACTOR * base["inertia"]]
    # an axis elsewhere leaves the payload table as the base has it (no rated fields)
    other = spec([{"path": "controllers.adaptive.gamma_m", "values": [10.0]}])
    assert "rated_mass" not in other.document(other.points()[0])["payload"]
    # an axis on the rated payload itself is honoured
    rated = spec([{"path": "payload.rated_mass", "values": [7.0]}])
    assert rated.scenario(rated.points()[0]).payload.rated[0] == 7.0
