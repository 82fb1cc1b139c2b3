"""Fuzzing apfc's inputs (issue 18): mutated scenario files through `apfc simulate`, and
mutated sweep specs through the spec parser, with every outcome counted.

A scenario is a shipped one with some of its fields redrawn from the pydantic models' own
field types (apfc.scenario: the annotations and their bounds), then mutated: numbers
scaled by up to 1e±300, replaced by edge values (0, -0.0, 5e-324, 1e308, nan, inf, 2**64),
by a value of the wrong type, keys deleted or added, the reference pointed at a device, a
directory or a malformed CSV. Each is written as TOML and run by the command line in this
process (`apfc simulate FILE --json FILE`), its duration capped here (not by the parser)
so that a run stays short. A spec is built the same way from the spec's keys and a
scenario's dotted paths, and parsed (SweepSpec.from_toml, its runs listed).

The allowed outcomes: an apfc.errors error printed as one line (exit 2), a completed run
whose JSON holds only finite numbers (exit 0), SimulationDiverged printed as one line
(exit 3). Anything else (another exception type, an internal error, more than one line,
a traceback, a non-finite number after exit 0) is counted as a failure and kept:

    python -m apfc.cli.fuzz_inputs --scenarios 10000 --specs 2000 --json out/fuzz.json
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import io
import json
import math
import tempfile
import time
import tomllib
import types
import typing
from collections import Counter
from pathlib import Path

import annotated_types
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import seed as hypothesis_seed
from hypothesis import strategies as st
from pydantic import BaseModel

from apfc import cli
from apfc.errors import ApfcInputError, SweepSpecError
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA, PICK_AND_PLACE
from apfc.simulation import CONTROLLERS, SimulationDiverged
from apfc.robot.units import fmt

# The harness keeps each run short: at most this many control periods and plant steps.
CAP_CONTROL_PERIODS = 100
CAP_PLANT_STEPS = 5_000
# Values that broke parsers before (issue 18) or sit on a type's edge.
EDGE_NUMBERS = (0, 0.0, -0.0, -1, 1, 5e-324, 1e-300, 1e-12, 1e12, 1e300, 1e308, -1e308,
                math.nan, math.inf, -math.inf, 2**31, 2**40, 2**63 - 1, 2**64, -(2**63),
                1_000_000_000, 0.5)
WRONG_TYPES = ("", "x", "1.0", True, False, [], [1.0, 2.0, 3.0], {}, {"a": 1}, [[1.0]])
BASES = (PAPER_SCARA, PICK_AND_PLACE)


# -- strategies from the models' field types ------------------------------------------------

def _unwrap(annotation, metadata=()):
    """(the bare type, its constraints) of an annotation (Annotated[...] peeled off)."""
    metadata = list(metadata)
    while typing.get_origin(annotation) is typing.Annotated:
        args = typing.get_args(annotation)
        annotation, metadata = args[0], metadata + [getattr(m, "metadata", [m]) for m in args[1:]]
    flat = []
    for item in metadata:
        flat += item if isinstance(item, list) else [item]
    return annotation, flat


_BOUND_ATTRIBUTE = {annotated_types.Ge: "ge", annotated_types.Gt: "gt",
                    annotated_types.Le: "le", annotated_types.Lt: "lt",
                    annotated_types.MinLen: "min_length", annotated_types.MaxLen: "max_length"}


def _bound(metadata, kind, default=None):
    """The value of the first constraint of `kind` (annotated_types.Ge, ...) or default."""
    for item in metadata:
        if isinstance(item, kind):
            return getattr(item, _BOUND_ATTRIBUTE[kind])
    return default


def field_strategy(annotation, metadata=(), depth: int = 0) -> st.SearchStrategy:
    """Values of a field's own type, within its declared bounds (lists up to 8 long)."""
    annotation, metadata = _unwrap(annotation, metadata)
    origin = typing.get_origin(annotation)
    if annotation is type(None):
        return st.none()
    if origin is typing.Literal:
        return st.sampled_from(typing.get_args(annotation))
    if origin in (typing.Union, types.UnionType):
        return st.one_of([field_strategy(a, metadata, depth) for a in typing.get_args(annotation)])
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return model_strategy(annotation, depth + 1)
    if annotation is bool:
        return st.booleans()
    if annotation is int:
        low = _bound(metadata, annotated_types.Ge)
        high = _bound(metadata, annotated_types.Le)
        return st.integers(min_value=low, max_value=high if high is not None else 2**64)
    if annotation is float:
        low = _bound(metadata, annotated_types.Ge, _bound(metadata, annotated_types.Gt))
        high = _bound(metadata, annotated_types.Le, _bound(metadata, annotated_types.Lt))
        return st.floats(min_value=low, max_value=high, allow_nan=False, allow_infinity=False,
                         exclude_min=_bound(metadata, annotated_types.Gt) is not None,
                         exclude_max=_bound(metadata, annotated_types.Lt) is not None)
    if annotation is str:
        return st.text(max_size=12)
    if origin is list:
        (item,) = typing.get_args(annotation)
        low = _bound(metadata, annotated_types.MinLen, 0) or 0
        high = _bound(metadata, annotated_types.MaxLen, None)
        high = min(high if high is not None else 8, 8 if depth < 2 else 3)
        return st.lists(field_strategy(item, (), depth + 1), min_size=low, max_size=max(low, high))
    if origin is dict:
        key, value = typing.get_args(annotation)
        return st.dictionaries(field_strategy(key), field_strategy(value, (), depth + 1),
                               max_size=3)
    return st.nothing()


def model_strategy(model: type[BaseModel], depth: int = 0) -> st.SearchStrategy:
    """Tables of a model: its required fields always, the others sometimes."""
    required, optional = {}, {}
    for name, info in model.model_fields.items():
        strategy = field_strategy(info.annotation, info.metadata, depth)
        (required if info.is_required() else optional)[name] = strategy
    return st.fixed_dictionaries(required, optional=optional)


def _model_of(annotation):
    annotation, _ = _unwrap(annotation)
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        models = [a for a in typing.get_args(annotation)
                  if isinstance(a, type) and issubclass(a, BaseModel)]
        return models[0] if len(models) == 1 else None
    return annotation if isinstance(annotation, type) and issubclass(annotation, BaseModel) \
        else None


def field_paths(model: type[BaseModel], document: dict, prefix=()) -> list[tuple]:
    """Every field's path below `model` ((table, ..., key), list members by index, as
    many as `document` has), with its annotation and bounds."""
    paths = []
    for name, info in model.model_fields.items():
        if name == "source":
            continue
        path = (*prefix, name)
        sub = _model_of(info.annotation)
        inner, _ = _unwrap(info.annotation)
        members = typing.get_args(inner) if typing.get_origin(inner) is list else ()
        member_model = _model_of(members[0]) if members else None
        value = document.get(name) if isinstance(document, dict) else None
        if sub is not None:
            paths += field_paths(sub, value if isinstance(value, dict) else {}, path)
        elif member_model is not None and isinstance(value, list):
            for k, member in enumerate(value):
                paths += field_paths(member_model, member if isinstance(member, dict) else {},
                                     (*path, k))
        paths.append((path, info.annotation, info.metadata))
    return paths


# -- mutations ------------------------------------------------------------------------------

def _get_parent(document, path, create=True):
    node = document
    for part in path[:-1]:
        if isinstance(node, list):
            if not isinstance(part, int) or part >= len(node):
                return None
            node = node[part]
        elif isinstance(node, dict):
            if part not in node or not isinstance(node[part], (dict, list)):
                if not create:
                    return None
                node[part] = {}
            node = node[part]
        else:
            return None
    return node if isinstance(node, (dict, list)) else None


def _set(document, path, value):
    parent = _get_parent(document, path)
    if isinstance(parent, dict):
        parent[path[-1]] = value
    elif isinstance(parent, list) and isinstance(path[-1], int) and path[-1] < len(parent):
        parent[path[-1]] = value


def _leaves(node, prefix=()):
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _leaves(value, (*prefix, key))
    elif isinstance(node, list) and node and all(isinstance(v, dict) for v in node):
        for k, value in enumerate(node):
            yield from _leaves(value, (*prefix, k))
    else:
        yield prefix, node


def _wrong_type() -> st.SearchStrategy:
    """A value of a wrong type: a fresh copy each time (a later mutation may write into a
    drawn table, and must not change the next draw)."""
    return st.sampled_from(WRONG_TYPES).map(copy.deepcopy)


def _mutate_number(draw, value):
    choice = draw(st.integers(0, 3))
    if choice == 0:
        return draw(st.sampled_from(EDGE_NUMBERS))
    if choice == 1 and isinstance(value, (int, float)) and not isinstance(value, bool):
        with contextlib.suppress(OverflowError):
            return float(value) * 10.0 ** draw(st.integers(-300, 300))
        return math.inf
    if choice == 2:
        return -value if isinstance(value, (int, float)) and not isinstance(value, bool) else 0
    return draw(_wrong_type())


@st.composite
def mutation(draw, document: dict):
    """Change one thing in a document (in place); a short word for what was done."""
    leaves = list(_leaves(document))
    kind = draw(st.sampled_from(("number", "number", "number", "delete", "add", "element",
                                 "csv", "wrong_type")))
    if kind in ("number", "wrong_type", "delete", "element") and leaves:
        path, value = draw(st.sampled_from(leaves))
        if kind == "delete":
            parent = _get_parent(document, path, create=False)
            if isinstance(parent, dict):
                parent.pop(path[-1], None)
        elif kind == "element" and isinstance(value, list) and value:
            k = draw(st.integers(0, len(value) - 1))
            value = list(value)
            value[k] = _mutate_number(draw, value[k])
            if draw(st.booleans()):
                value = value[:-1] if draw(st.booleans()) else value + [value[0]]
            _set(document, path, value)
        elif kind == "wrong_type":
            _set(document, path, draw(_wrong_type()))
        else:
            _set(document, path, _mutate_number(draw, value))
        return f"{kind} {'.'.join(map(str, path))}"
    if kind == "add":
        table = draw(st.sampled_from(["", "timing", "payload", "robot", "reference",
                                      "controllers.pid", "controllers.adaptive", "sensing"]))
        path = tuple(p for p in table.split(".") if p) + ("unknown_key",)
        _set(document, path, 1.0)
        return f"add {table}.unknown_key"
    if kind == "csv":
        # relative to the scenario file, in the harness's directory ("." is that directory)
        target = draw(st.sampled_from(("/dev/zero", "/dev/null", ".", "missing.csv",
                                       "bad.csv", "good.csv")))
        document["reference"] = {"kind": "csv", "path": target}
        return f"csv {target}"
    return "none"


@st.composite
def scenario_documents(draw):
    """(a scenario document, what was done to it): a shipped scenario, some fields redrawn
    from their own types, then mutated."""
    base = draw(st.sampled_from(BASES))
    document = tomllib.loads(base.read_text())
    done = [base.stem]
    paths = field_paths(Scenario, document)
    for _ in range(draw(st.integers(0, 3))):
        path, annotation, metadata = draw(st.sampled_from(paths))
        _set(document, path, draw(field_strategy(annotation, metadata)))
        done.append(f"redraw {'.'.join(map(str, path))}")
    for _ in range(draw(st.integers(0 if len(done) > 1 else 1, 3))):
        done.append(draw(mutation(document)))
    return document, "; ".join(done)


GOOD_SPEC_PATHS = ("payload.mass", "payload.inertia", "controllers.adaptive.gamma_m",
                   "friction.Fc", "friction.joint2.Fs", "controllers.Lambda", "timing.duration")
SPEC_PATHS = GOOD_SPEC_PATHS + (
    "timing.control_period", "reference.amplitude", "friction.vs", "sensing.seed",
    "sensing.delay", "robot.name", "payload.mas", "payload.mass.value", "", "friction")


def _chance(draw, percent: int) -> bool:
    """True about `percent` % of the time (hypothesis favours small integers: 0 is True)."""
    return draw(st.integers(0, 99)) < percent


@st.composite
def _mostly(draw, valid: st.SearchStrategy, adversarial: st.SearchStrategy):
    """About 85 % of the time a value the spec accepts, else an adversarial one."""
    return draw(valid if _chance(draw, 85) else adversarial)


@st.composite
def axis_tables(draw):
    axis: dict = {"path": draw(_mostly(st.sampled_from(GOOD_SPEC_PATHS), st.one_of(
        st.sampled_from(SPEC_PATHS), st.lists(st.sampled_from(SPEC_PATHS), max_size=3))))}
    if draw(st.booleans()):
        axis["name"] = draw(_mostly(st.sampled_from(["m", "speed", "gamma"]),
                                    st.one_of(st.sampled_from(["status", "run_id", ""]),
                                              st.text(max_size=6))))
    if draw(st.booleans()):
        axis["scale"] = draw(_mostly(st.booleans(), _wrong_type()))
    number = _mostly(st.floats(0.1, 3.0), st.one_of(st.sampled_from(EDGE_NUMBERS),
                                                    _wrong_type()))
    kind = draw(st.sampled_from(("values", "grid", "uniform", "log-uniform", "normal",
                                 "integers", "bad")))
    if kind == "values":
        axis["values"] = draw(st.lists(number, min_size=_chance(draw, 90), max_size=5))
    elif kind == "grid":
        axis["grid"] = {"start": draw(number), "stop": draw(number),
                        "num": draw(_mostly(st.integers(1, 5), st.one_of(st.sampled_from(
                            (0, 10**6, 10**6 + 1, 2**63 - 1, -5)), number)))}
        if draw(st.booleans()):
            axis["grid"]["spacing"] = draw(st.sampled_from(("linear", "log", "cubic")))
    elif kind == "bad":
        axis["distribution"] = draw(st.text(max_size=8))
    else:
        axis["distribution"] = kind
        keys = ("mean", "std") if kind == "normal" else ("low", "high")
        for key in keys:
            if draw(st.integers(0, 5)):
                axis[key] = draw(number)
    return axis


@st.composite
def spec_documents(draw):
    """A sweep spec document built from the spec's keys, then mutated."""
    document: dict = {"scenario": draw(_mostly(st.just("scara"), st.one_of(
        st.sampled_from(("nonesuch", "/dev/zero", "", ".")), _wrong_type())))}
    optional = {
        "name": _mostly(st.text(min_size=1, max_size=8), _wrong_type()),
        "controllers": _mostly(st.lists(st.sampled_from(CONTROLLERS), min_size=1, max_size=3),
                               st.one_of(st.just(["lqr"]), st.just([]), _wrong_type())),
        "samples": _mostly(st.integers(1, 5), st.one_of(
            st.sampled_from((0, 10**6, 10**6 + 1, 10**9, 2**63 - 1, -1)),
            st.sampled_from(EDGE_NUMBERS))),
        "seed": _mostly(st.integers(0, 2**64 - 1), st.sampled_from(EDGE_NUMBERS)),
        "batch_size": _mostly(st.integers(1, 8), st.sampled_from(EDGE_NUMBERS)),
        "set": _mostly(st.dictionaries(st.sampled_from(GOOD_SPEC_PATHS[:3]), st.floats(0.1, 3.0),
                                       max_size=2),
                       st.one_of(st.dictionaries(st.sampled_from(SPEC_PATHS),
                                                 st.sampled_from(EDGE_NUMBERS), max_size=2),
                                 _wrong_type())),
        "axes": _mostly(st.lists(axis_tables(), min_size=1, max_size=3), _wrong_type()),
    }
    for key, strategy in optional.items():
        if draw(st.integers(0, 2)) == 0 or (key == "axes" and draw(st.integers(0, 3))):
            document[key] = draw(strategy)
    if not _chance(draw, 95):
        document["unknown_key"] = 1
    axes = document.get("axes")
    random_axis = isinstance(axes, list) and any(isinstance(a, dict) and "distribution" in a
                                                 for a in axes)
    if random_axis and "samples" not in document:
        document["samples"] = 3
    if not random_axis and document.get("samples") and draw(st.booleans()):
        del document["samples"]
    settings_table = document.setdefault("set", {})
    if isinstance(settings_table, dict):
        settings_table.setdefault("timing.duration", 0.01)
    return document


# -- running one case -----------------------------------------------------------------------

def _cap_duration(document: dict) -> None:
    """Shorten a run that the parser would accept to CAP_CONTROL_PERIODS (and at most
    CAP_PLANT_STEPS plant steps); values it would reject are left for it to reject."""
    timing = document.get("timing")
    if not isinstance(timing, dict):
        return
    numbers = [timing.get(key, default) for key, default in
               (("duration", 2.2), ("control_period", 1e-3), ("plant_step", 1e-4))]
    if not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
               and x > 0 for x in numbers):
        return
    duration, period, step = numbers
    ratios = (duration / period, period / step, CAP_PLANT_STEPS * step / period)
    if not all(math.isfinite(r) for r in ratios) or ratios[0] > 1e9 or ratios[1] > 1e6:
        return  # the parser's limits say it
    periods = min(CAP_CONTROL_PERIODS, max(1, int(ratios[2])))
    if duration > periods * period:
        timing["duration"] = periods * period
        reference = document.get("reference")
        if isinstance(reference, dict) and "period" in reference:
            reference["period"] = periods * period


def _without_none(node):
    """TOML has no null: a None in a table is the key left out (as the models read it)."""
    if isinstance(node, dict):
        return {k: _without_none(v) for k, v in node.items() if v is not None}
    if isinstance(node, list):
        return [_without_none(v) for v in node]
    return node


def _write_inputs(directory: Path) -> None:
    (directory / "bad.csv").write_text("t,q1\n0,1,2\n")
    rows = ["t,q1,q2,q3,q4"] + [f"{k * 1e-3:.3f},0,0,0,0" for k in range(101)]
    (directory / "good.csv").write_text("\n".join(rows) + "\n")


def _finite_json(text: str) -> bool:
    def refuse(constant):
        raise ValueError(constant)

    try:
        json.loads(text, parse_constant=refuse)
    except ValueError:
        return False
    return True


def _one_line_cli(argv: list[str]) -> tuple[int, str, str, BaseException | None]:
    """Run the command line in this process: (exit code, stdout, stderr, the exception it
    reported, if any)."""
    reported: list[BaseException] = []
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = cli.main(argv, reported=reported)
        except SystemExit as stop:  # argparse
            code = stop.code if isinstance(stop.code, int) else 2
    return code, out.getvalue(), err.getvalue(), reported[0] if reported else None


def run_scenario_case(document: dict, directory: Path, controller: str) -> str:
    """The outcome of one mutated scenario through `apfc simulate` (see the module's
    docstring): "error", "completed", "diverged", or "FAIL: ..." for anything else."""
    import tomli_w

    _cap_duration(document)
    path = directory / "scenario.toml"
    try:
        path.write_text(tomli_w.dumps(_without_none(document)))
    except (TypeError, ValueError) as error:  # not writable as TOML (e.g. a None)
        return f"unwritable: {type(error).__name__}"
    json_path = directory / "metrics.json"
    json_path.unlink(missing_ok=True)
    code, _, err, error = _one_line_cli(["simulate", str(path), "--controller", controller,
                                         "--out", str(directory / "out"),
                                         "--json", str(json_path)])
    return classify(code, err, error, json_path)


def classify(code: int, err: str, error, json_path: Path | None = None) -> str:
    lines = err.splitlines()
    if "Traceback" in err:
        return "FAIL: traceback"
    if code == 0:
        if json_path is not None and not _finite_json(json_path.read_text()):
            return "FAIL: exit 0 with non-finite output"
        return "completed"
    if len(lines) != 1:
        return f"FAIL: {len(lines)} lines on stderr (exit {code})"
    if code == cli.EXIT_BAD_INPUT and isinstance(error, ApfcInputError):
        return "error"
    if code == cli.EXIT_DIVERGED and isinstance(error, SimulationDiverged):
        return "diverged"
    return f"FAIL: exit {code}, {type(error).__name__ if error else 'no exception'}"


def run_spec_case(document: dict, directory: Path) -> str:
    """The outcome of one mutated sweep spec: parsed and its runs listed ("completed"),
    a one-line SweepSpecError ("error"), or "FAIL: ..."."""
    import tomli_w

    from apfc.sweep.spec import SweepSpec

    path = directory / "spec.toml"
    try:
        path.write_text(tomli_w.dumps(_without_none(document)))
    except (TypeError, ValueError) as error:
        return f"unwritable: {type(error).__name__}"
    try:
        spec = SweepSpec.from_toml(path)
        spec.runs()
    except SweepSpecError as error:
        return "error" if "\n" not in str(error) and str(path) in str(error) \
            else "FAIL: SweepSpecError not one line naming the file"
    except Exception as error:  # noqa: BLE001 - counted: any other type is a failure
        return f"FAIL: {type(error).__name__}: {str(error)[:80]}"
    return "completed"


# -- the measurement ------------------------------------------------------------------------

def measure(n_scenarios: int, n_specs: int, seed: int = 0) -> dict:
    """Run the fuzzers; counts of each outcome and the first cases of each failure."""
    scenario_counts: Counter = Counter()
    spec_counts: Counter = Counter()
    failures: list[dict] = []
    common = dict(database=None, deadline=None, derandomize=False, phases=[Phase.generate],
                  suppress_health_check=list(HealthCheck), print_blob=False)
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as name:
        directory = Path(name)
        _write_inputs(directory)

        @settings(max_examples=max(1, n_scenarios), **common)
        @given(case=scenario_documents(), controller=st.sampled_from(CONTROLLERS))
        def scenarios(case, controller):
            document, description = case
            outcome = run_scenario_case(document, directory, controller)
            scenario_counts[outcome] += 1
            if outcome.startswith("FAIL") and len(failures) < 50:
                failures.append({"kind": "scenario", "outcome": outcome,
                                 "mutation": description, "controller": controller})

        @settings(max_examples=max(1, n_specs), **common)
        @given(document=spec_documents())
        def specs(document):
            outcome = run_spec_case(document, directory)
            spec_counts[outcome] += 1
            if outcome.startswith("FAIL") and len(failures) < 50:
                failures.append({"kind": "spec", "outcome": outcome, "document": repr(document)})

        if n_scenarios:
            hypothesis_seed(seed)(scenarios)()
        scenarios_s = time.perf_counter() - start
        if n_specs:
            hypothesis_seed(seed)(specs)()
    return {"scenarios": dict(scenario_counts), "specs": dict(spec_counts),
            "scenario_cases": sum(scenario_counts.values()),
            "spec_cases": sum(spec_counts.values()),
            "failures": failures, "scenarios_wall_s": scenarios_s,
            "wall_s": time.perf_counter() - start, "seed": seed}


def format_table(report: dict) -> str:
    lines = ["| input | outcome | count |", "|---|---|---:|"]
    for kind in ("scenarios", "specs"):
        for outcome, count in sorted(report[kind].items(), key=lambda kv: -kv[1]):
            lines.append(f"| {kind} | {outcome} | {count} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", type=int, default=1000, help="mutated scenarios")
    parser.add_argument("--specs", type=int, default=200, help="mutated sweep specs")
    parser.add_argument("--seed", type=int, default=0, help="hypothesis's seed")
    parser.add_argument("--json", default=None, help="write the counts as JSON here")
    args = parser.parse_args(argv)
    report = measure(args.scenarios, args.specs, args.seed)
    print(format_table(report))
    print(f"{report['scenario_cases']} scenarios, {report['spec_cases']} specs in "
          f"{fmt(report['wall_s'])} s; failures: {sum(1 for f in report['failures'])} kept")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
    return 1 if any(k.startswith("FAIL") for kind in ("scenarios", "specs")
                    for k in report[kind]) else 0


if __name__ == "__main__":
    raise SystemExit(main())
