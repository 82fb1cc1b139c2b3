"""The friction-feedforward baseline (docs/method.md §7.1): tau = Y_R - K_S S + tau_FS(q_d')
of a fixed friction model, against a numpy reimplementation (Y_R from robot.terms, the
static curve (7) from tests/friction_reference.py) to 1e-10."""

import numpy as np
import pytest

import apfc
from apfc import _core
from apfc.friction import LuGre
from controller_reference import model_based_tau
from friction_reference import LuGreParams, static_torque
from test_controllers import assert_close, random_sample

OK = _core.StepStatus.ok


def random_friction(rng, n):
    """One asymmetric LuGre per joint: Fs > Fc, every directional value different."""
    models = []
    for _ in range(n):
        Fc = rng.uniform(0.2, 2.0, 2)
        models.append(LuGreParams.make(
            sigma0=rng.uniform(1e3, 1e5), sigma1=rng.uniform(1.0, 100.0),
            Fv=tuple(rng.uniform(0.05, 1.0, 2)), Fc=tuple(Fc),
            Fs=tuple(Fc * rng.uniform(1.1, 2.0, 2)), vs=tuple(rng.uniform(0.005, 0.1, 2))))
    return models


def feedforward_tau(robot, Lambda, K_S, friction, q, v, q_d, v_d, a_d):
    """docs/method.md (7.1), in numpy: the model-based torque plus (7) at q_d'."""
    tau, tr = model_based_tau(robot, Lambda, K_S, q, v, q_d, v_d, a_d)
    ff = np.array([static_torque(p, v_d[i]) for i, p in enumerate(friction)])
    return tau + ff, tr, ff


def core_controller(robot, Lambda, K_S, friction):
    gains = _core.SlidingGains()
    gains.Lambda, gains.K_S = Lambda, K_S
    return _core.FrictionFeedforwardController(
        robot.core, gains, [LuGre(**p.kwargs()).core for p in friction])


def test_core_equals_the_numpy_reference(robot, rng):
    n = robot.nv
    Lambda, K_S = rng.uniform(1.0, 10.0, n), rng.uniform(1.0, 10.0, n)
    friction = random_friction(rng, n)
    controller = core_controller(robot, Lambda, K_S, friction)
    v_sw = np.array([[p.vs[0], p.vs[1]] for p in friction])
    for k in range(8):  # v_d visits both directions, below and above vs (random_sample)
        q, v, q_d, v_d, a_d = random_sample(robot, rng, v_sw, k)
        expected, tr, ff = feedforward_tau(robot, Lambda, K_S, friction, q, v, q_d, v_d, a_d)
        tau, status = controller.step(0.0, q, v, q_d, v_d, a_d)
        assert status == OK
        scale = max(np.max(np.abs(expected)), np.max(np.abs(K_S * tr.S)), np.max(np.abs(ff)))
        assert_close(tau, expected, scale, f"tau at step {k}")
        assert_close(controller.S, tr.S, np.max(np.abs(tr.S)), "S")


def test_feedforward_at_rest_is_the_model_based_law(robot, rng):
    """tau_FS(0) = 0: at q_d' = 0 the law is the model-based one, bit for bit, whatever the
    measured velocity (the curve is evaluated at the reference, not the measurement)."""
    n = robot.nv
    Lambda, K_S = rng.uniform(1.0, 10.0, n), rng.uniform(1.0, 10.0, n)
    ff = core_controller(robot, Lambda, K_S, random_friction(rng, n))
    gains = _core.SlidingGains()
    gains.Lambda, gains.K_S = Lambda, K_S
    mb = _core.ModelBasedController(robot.core, gains)
    q, v, q_d, _, a_d = random_sample(robot, rng, np.full((n, 2), 0.05), 0)
    v_d = np.zeros(n)
    assert np.array_equal(ff.step(0.0, q, v, q_d, v_d, a_d)[0], mb.step(0.0, q, v, q_d, v_d, a_d)[0])


def test_frictionless_model_is_the_model_based_law(rng):
    robot = apfc.robots.load("scara")
    n = robot.nv
    gains = _core.SlidingGains()
    gains.Lambda, gains.K_S = np.full(n, 5.0), np.full(n, 3.0)
    ff = _core.FrictionFeedforwardController(robot.core, gains, [])
    mb = _core.ModelBasedController(robot.core, gains)
    sample = random_sample(robot, rng, np.full((n, 2), 0.05), 1)
    assert np.array_equal(ff.step(0.0, *sample)[0], mb.step(0.0, *sample)[0])


def test_core_rejects_a_model_per_joint_of_the_wrong_count(rng):
    robot = apfc.robots.load("scara")
    friction = random_friction(rng, robot.nv - 1)
    with pytest.raises(apfc.errors.CoreInputError,
                       match=r"^friction_model has 3 LuGre models, expected one per joint \(4\)"):
        core_controller(robot, np.ones(robot.nv), np.ones(robot.nv), friction)


# ---------------------------------------------------------------- the factory, the scenario

import json  # noqa: E402
import tomllib  # noqa: E402

from apfc import controllers  # noqa: E402
from apfc.cli import main  # noqa: E402
from apfc.controllers import registry  # noqa: E402
from apfc.errors import CoreInputError, FrictionError, GainsError, ScenarioError  # noqa: E402
from apfc.scenario import Scenario  # noqa: E402
from apfc.scenario.shipped import PAPER_SCARA  # noqa: E402

PAPER = tomllib.loads(PAPER_SCARA.read_text())


def scenario_with(model=None, tmp_path=None, **document):
    """The paper's scenario, written to tmp_path when given (a model path is relative to
    the scenario file), with [controllers.friction_feedforward] model = `model`."""
    doc = {**PAPER, **document}
    if model is not None:
        doc["controllers"] = {**PAPER["controllers"], "friction_feedforward": {"model": model}}
    return Scenario.from_dict(doc, source=(tmp_path / "s.toml") if tmp_path else PAPER_SCARA)


def params_of(table) -> LuGreParams:
    return LuGreParams.make(table["sigma0"], table["sigma1"], table["Fv"], table["Fc"],
                            table["Fs"], table["vs"])


def check_against_reference(controller, robot, c, friction, rng, steps=8):
    v_sw = np.array([[p.vs[0], p.vs[1]] for p in friction])
    for k in range(steps):
        q, v, q_d, v_d, a_d = random_sample(robot, rng, v_sw, k)
        expected, tr, ff = feedforward_tau(robot, c.Lambda, c.K_S, friction, q, v, q_d, v_d, a_d)
        tau, status = controller.step(0.0, q, v, q_d, v_d, a_d)
        assert status == OK
        scale = max(np.max(np.abs(expected)), np.max(np.abs(np.asarray(c.K_S) * tr.S)),
                    np.max(np.abs(ff)))
        assert_close(tau, expected, scale, f"tau at step {k}")


def test_the_registered_controller_with_the_true_friction_equals_the_reference(rng):
    """The issue's test: friction_feedforward with the true constant friction (the
    default model "true") equals Y_R - K_S S + tau_FS(q_d') in numpy to 1e-10."""
    scenario = scenario_with()
    assert scenario.controllers.friction_feedforward.model == "true"
    experiment = scenario.build()
    controller = experiment.controller("friction_feedforward")
    friction = [params_of(table) for table in PAPER["friction"]]
    names = [table["joint"] for table in PAPER["friction"]]
    assert names == list(experiment.robot.joint_names)
    check_against_reference(controller, experiment.robot, scenario.controllers, friction, rng)
    entry = registry.get("friction_feedforward")
    assert entry.label == "friction feedforward (fixed model)" and not entry.adaptive


def test_factory_rejects_what_is_not_a_lugre_and_bad_gains():
    robot = apfc.robots.load("scara")
    lugre = LuGre(**random_friction(np.random.default_rng(0), 1)[0].kwargs())
    with pytest.raises(FrictionError, match=r"^friction_feedforward: friction model 2 is a "
                                            r"str, not an apfc.friction.LuGre$"):
        controllers.friction_feedforward(robot, 1.0, 1.0, [lugre, "x", lugre, lugre])
    with pytest.raises(CoreInputError, match=r"^friction_model has 2 LuGre models"):
        controllers.friction_feedforward(robot, 1.0, 1.0, [lugre, lugre])
    with pytest.raises(ValueError, match=r"^Lambda must be a number or a list of 4 numbers"):
        controllers.friction_feedforward(robot, [1.0, 2.0], 1.0, [lugre] * 4)
    with pytest.raises(CoreInputError, match=r"K_S\[0\] must be positive and finite, got nan"):
        controllers.friction_feedforward(robot, 1.0, float("nan"), [lugre] * 4)


def test_a_scenario_with_nan_gains_names_the_field():
    document = {**PAPER, "controllers": {**PAPER["controllers"], "K_S": float("nan")}}
    with pytest.raises((GainsError, ScenarioError)) as caught:
        Scenario.from_dict(document, source=PAPER_SCARA).build()
    assert "\n" not in str(caught.value) and "K_S" in str(caught.value)


@pytest.fixture(scope="module")
def identified(tmp_path_factory):
    """apfc identify's identified.toml and --json of a noise-free synthetic SCARA log
    (tests/test_identify.py), so the model is what a user would get."""
    from apfc.logs import write_log
    from test_identify import _synthetic_log

    folder = tmp_path_factory.mktemp("identified")
    scara = Scenario.from_toml(PAPER_SCARA)
    log = write_log(folder / "log.csv", _synthetic_log(scara))
    assert main(["identify", str(log), "--scenario", str(PAPER_SCARA),
                 "-o", str(folder / "identified.toml"),
                 "--json", str(folder / "identified.json")]) == 0
    return folder


@pytest.mark.parametrize("name", ["identified.toml", "identified.json"])
def test_a_model_from_apfc_identify_is_the_one_fed_forward(identified, name, rng):
    """model = PATH (relative to the scenario file): the identified tables, in the robot's
    joint order, are the curve (7) the controller adds; they differ from the truth."""
    text = (identified / name).read_text()
    document = json.loads(text) if name.endswith(".json") else tomllib.loads(text)
    scenario = scenario_with(name, identified)
    experiment = scenario.build()
    by_joint = {table["joint"]: table for table in document["friction"]}
    friction = [params_of(by_joint[joint]) for joint in experiment.robot.joint_names]
    assert any(p.Fc != q.Fc for p, q in zip(friction, map(params_of, PAPER["friction"])))
    controller = experiment.controller("friction_feedforward")
    check_against_reference(controller, experiment.robot, scenario.controllers, friction, rng)


def write(path, text):
    path.write_text(text)
    return path.name


FRICTION_TABLE = ('[[friction]]\njoint = "{joint}"\nsigma0 = 1e4\nsigma1 = 10.0\nFc = [1.0, 1.0]\n'
                  'Fs = [1.5, 1.5]\nvs = [0.05, 0.05]\nFv = [0.3, 0.3]\nv_max = [1.0, 1.0]\n')
JOINTS = [table["joint"] for table in PAPER["friction"]]


@pytest.mark.parametrize("content, message", [
    (None, r"model '.*missing.toml' does not exist \(give \"true\" or the output of apfc identify\)"),
    ("x = [", r"model '.*bad.toml': not valid TOML: "),
    ("[payload]\nmass = 1.0\n", r"model '.*bad.toml': no \[\[friction\]\] tables"),
    ("".join(FRICTION_TABLE.format(joint=j) for j in JOINTS[:3]),
     r"model '.*bad.toml': friction is missing joint\(s\) " + JOINTS[3]),
    ("".join(FRICTION_TABLE.format(joint=j) for j in [*JOINTS, "elbow"]),
     r"model '.*bad.toml': friction names unknown joint\(s\) elbow"),
    ("".join(FRICTION_TABLE.format(joint=j) for j in [*JOINTS, JOINTS[0]]),
     rf"model '.*bad.toml': joint\(s\) {JOINTS[0]} given twice"),
    ("".join(FRICTION_TABLE.format(joint=j) for j in JOINTS).replace("Fc = [1.0, 1.0]",
                                                                    "Fc = [nan, 1.0]", 1),
     rf"model '.*bad.toml': \[\[friction\]\] table {JOINTS[0]} is invalid: .*Fc"),
])
def test_a_bad_model_file_is_one_line_naming_it(tmp_path, content, message):
    name = "missing.toml" if content is None else write(tmp_path / "bad.toml", content)
    with pytest.raises(ScenarioError, match=message) as caught:
        scenario_with(name, tmp_path).build()
    text = str(caught.value)
    assert "\n" not in text and "controllers.friction_feedforward.model" in text


def test_a_bad_json_model_and_an_empty_model_name(tmp_path):
    name = write(tmp_path / "bad.json", "{")
    with pytest.raises(ScenarioError, match=r"not valid JSON") as caught:
        scenario_with(name, tmp_path).build()
    assert "\n" not in str(caught.value)
    with pytest.raises(ScenarioError, match=r"friction_feedforward\.model"):
        scenario_with("", tmp_path)


def test_the_gains_check_is_the_model_based_one_and_says_what_it_does_not_cover():
    from apfc.cli.check_gains import not_covered
    from apfc.gains import check_scenario

    scenario = scenario_with()
    report = check_scenario(scenario, controllers=["model_based", "friction_feedforward"])
    ours = [(lp.joint, lp.gain, lp.margin, lp.radius) for lp in report.loops
            if lp.controller == "friction_feedforward"]
    theirs = [(lp.joint, lp.gain, lp.margin, lp.radius) for lp in report.loops
              if lp.controller == "model_based"]
    assert ours == theirs and len(ours) == len(JOINTS)
    parts = not_covered(scenario, controllers=["friction_feedforward"])
    assert any("controllers.friction_feedforward.model" in part for part in parts)
    assert not any("friction_feedforward" in part
                   for part in not_covered(scenario, controllers=["model_based"]))


def test_a_frictionless_scenario_feeds_nothing_forward(rng):
    scenario = scenario_with(friction=[])
    experiment = scenario.build()
    ff, mb = experiment.controller("friction_feedforward"), experiment.controller("model_based")
    sample = random_sample(experiment.robot, rng, np.full((4, 2), 0.05), 2)
    assert np.array_equal(ff.step(0.0, *sample)[0], mb.step(0.0, *sample)[0])


def test_the_sweeps_know_which_fields_reach_it():
    from apfc.sweep.spec import affects

    assert affects("controllers.friction_feedforward.model", "friction_feedforward")
    assert not affects("controllers.friction_feedforward.model", "model_based")
    assert not affects("controllers.adaptive.gamma_m", "friction_feedforward")
    assert affects("controllers.K_S", "friction_feedforward")


from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(content=st.one_of(st.binary(max_size=200), st.text(max_size=200).map(str.encode),
                         st.sampled_from([b"[[friction]]\njoint = 1\n", b"friction = 3\n",
                                          b"[[friction]]\n", b'{"friction": [{}]}',
                                          b'{"friction": "x"}', b"[]"])),
       suffix=st.sampled_from([".toml", ".json"]))
def test_any_model_file_is_a_model_or_one_line(tmp_path, content, suffix):
    path = tmp_path / f"model{suffix}"
    path.write_bytes(content)
    with pytest.raises(ScenarioError) as caught:
        scenario_with(path.name, tmp_path).build()
    assert "\n" not in str(caught.value) and "friction_feedforward.model" in str(caught.value)
