"""Sweep specifications (TOML): a base scenario, axes over its fields by dotted path, and
the controllers and plants to run on every point.

    name = "speed_payload"
    scenario = "scara"                # a shipped scenario (scara, panda, ur5) or a TOML path
    controllers = ["pid", "model_based", "adaptive"]
    plants = ["pinocchio"]            # default: the scenario's plant
    samples = 500                     # random draws (needed when an axis is random)
    seed = 7                          # seeds every random axis (each its own stream)

    [set]                             # fixed overrides of the base, by dotted path
    "timing.duration" = 1.1

    [[axes]]
    name = "speed"                    # the results column (default: the path)
    path = "reference.amplitude"      # or a list of paths moved together
    scale = true                      # the value multiplies the base value (every element)
    values = [0.5, 1.0, 1.5]          # a grid; or grid = {start, stop, num, spacing}
    # or a random draw: distribution = "uniform" | "log-uniform" | "normal" | "integers",
    #                   low/high (uniform, log-uniform, integers) or mean/std (normal)

A path walks the scenario's tables: `payload.mass`, `controllers.adaptive.gamma_m`. Through
the `friction` list it applies to every joint (`friction.Fc`), or to one
(`friction.joint2.Fc`). Grid axes combine as a Cartesian product; random axes add
`samples` draws to each grid point. Every run has a stable id: a hash of the base scenario
(after `set`), the axis values, the controller and the plant.

Bad specs raise a one-line apfc.errors.SweepSpecError (a ValueError) naming the file, the
axis (or the key) and what is wrong. A spec may make at most MAX_RUNS runs; a grid's `num`
and `samples` are bounded by it too, and the error states the count it would make.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from apfc.errors import SweepSpecError

# The most runs one sweep may make (docs/reliability.md, "Limits"): a million runs of the
# shipped scenarios are days of CPU; beyond that a spec is a typo (num = 2**63 - 1).
MAX_RUNS = 1_000_000
MAX_SEED = 2**64 - 1
MAX_WHOLE = 2**53  # an integers distribution's low and high: exact in a float

DISTRIBUTIONS = ("uniform", "log-uniform", "normal", "integers")
SPACINGS = ("linear", "log")
SPEC_KEYS = {"name", "description", "scenario", "controllers", "plants", "samples", "seed",
             "batch_size", "set", "axes"}
AXIS_KEYS = {"name", "path", "scale", "values", "grid", "distribution", "low", "high", "mean",
             "std"}


@dataclass(frozen=True)
class Axis:
    """One swept quantity: a grid of values, or a random draw."""

    name: str
    paths: tuple[str, ...]
    scale: bool = False
    values: tuple | None = None  # a grid
    distribution: str | None = None  # a random draw
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    std: float | None = None

    @property
    def is_random(self) -> bool:
        return self.distribution is not None

    def draw(self, samples: int, seed: int, index: int) -> list:
        """`samples` draws, from a stream of its own (seed, axis index)."""
        rng = np.random.default_rng([seed, index])
        if self.distribution == "uniform":
            values = rng.uniform(self.low, self.high, samples)
        elif self.distribution == "log-uniform":
            values = np.exp(rng.uniform(math.log(self.low), math.log(self.high), samples))
        elif self.distribution == "normal":
            values = rng.normal(self.mean, self.std, samples)
        else:  # integers, both ends included
            return [int(v) for v in rng.integers(int(self.low), int(self.high) + 1, samples)]
        return [float(v) for v in values]


@dataclass(frozen=True)
class Run:
    """One simulation of a sweep: a point (axis name -> value), a controller, a plant."""

    run_id: str
    point: tuple[tuple[str, Any], ...]
    controller: str
    plant: str
    # The run_id of an identical run (the same controller and plant at a point that differs
    # only on axes this controller does not read: see `affects`); its row is copied, not rerun.
    same_as: str = ""

    @property
    def values(self) -> dict:
        return dict(self.point)


@dataclass
class SweepSpec:
    name: str
    base: dict  # the base scenario document, with `set` applied
    source: Path | None  # the base scenario's file (relative paths in it resolve from there)
    axes: tuple[Axis, ...]
    controllers: tuple[str, ...]
    plants: tuple[str, ...]
    samples: int = 0
    seed: int = 0
    batch_size: int | None = None
    description: str = ""
    spec_path: Path | None = None
    _runs: list = field(default=None, repr=False)
    # The base's validated Scenario, made at the first point (`scenario`); False if the
    # base does not validate alone.
    _base_scenario: Any = field(default=None, init=False, repr=False, compare=False)

    def __getstate__(self) -> dict:
        """What pickle (a batch's task on a worker) carries: the spec without its caches,
        which a worker rebuilds if it needs them. The runs were 96 % of the pickle (66 of
        69 kB for 1000 runs, 6.8 ms to unpickle), and every batch's task carries the spec."""
        return {**self.__dict__, "_runs": None, "_base_scenario": None}

    # -- reading -----------------------------------------------------------------------
    @classmethod
    def from_toml(cls, path) -> "SweepSpec":
        from apfc.scenario import MAX_FILE_BYTES, file_problem

        path = Path(path)
        problem = file_problem(path, MAX_FILE_BYTES)
        if problem:
            raise SweepSpecError(f"sweep spec '{path}' {problem}")
        try:
            document = tomllib.loads(path.read_text())
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
            raise SweepSpecError(f"sweep spec '{path}' is not valid TOML: "
                                 f"{' '.join(str(error).split())}") from None
        except OSError as error:
            raise SweepSpecError(f"sweep spec '{path}' cannot be read: "
                                 f"{error.strerror or error}") from None
        return cls.from_dict(document, base_dir=path.parent, spec_path=path)

    @classmethod
    def from_dict(cls, document: dict, base_dir: Path | None = None,
                  spec_path: Path | None = None) -> "SweepSpec":
        """The spec of a TOML document (a dict). SweepSpecError, one line naming the file
        (spec_path) and the key or axis, for anything wrong."""
        where = f"sweep spec '{spec_path}'" if spec_path else "sweep spec"
        try:
            if not isinstance(document, dict):
                raise ValueError(f"must be a table of keys, got {type(document).__name__}")
            return cls._from_dict(document, base_dir, spec_path)
        except SweepSpecError:
            raise
        except ValueError as error:
            message = _one_line(error).removeprefix("sweep spec: ")
            raise SweepSpecError(f"{where}: {message}") from None

    @classmethod
    def _from_dict(cls, document: dict, base_dir: Path | None,
                   spec_path: Path | None) -> "SweepSpec":
        from apfc.simulation import CONTROLLERS, PLANTS

        unknown = sorted(set(document) - SPEC_KEYS)
        if unknown:
            raise ValueError(f"sweep spec: unknown key(s) {', '.join(unknown)}; "
                             f"known: {', '.join(sorted(SPEC_KEYS))}")
        if "scenario" not in document:
            raise ValueError("sweep spec: 'scenario' (a shipped scenario name or a TOML path) "
                             "is required")
        base, source = _load_base(document["scenario"], base_dir)
        name = document.get("name", Path(spec_path).stem if spec_path else "sweep")
        if not isinstance(name, str) or not name:
            raise ValueError("sweep spec: 'name' must be a non-empty string")

        from apfc.controllers.registry import DEFAULT

        controllers = _names(document.get("controllers", [DEFAULT]), CONTROLLERS, "controllers")
        plants = _names(document.get("plants", [base.get("plant", "pinocchio")]), PLANTS,
                        "plants")
        samples = _count(document.get("samples", 0), "samples", minimum=0, maximum=MAX_RUNS)
        seed = _count(document.get("seed", 0), "seed", minimum=0, maximum=MAX_SEED)
        batch_size = document.get("batch_size")
        if batch_size is not None:
            batch_size = _count(batch_size, "batch_size", minimum=1, maximum=MAX_RUNS)

        fixed = document.get("set", {})
        if not isinstance(fixed, dict):
            raise ValueError("sweep spec: 'set' must be a table of dotted paths and values")
        for path, value in fixed.items():
            try:
                apply(base, path, value, scale=False)
            except ValueError as error:
                raise ValueError(f"sweep spec: set '{path}': {error}") from None
        _validate(base, source, "sweep spec: the base scenario (after 'set')")

        raw_axes = document.get("axes", [])
        if not isinstance(raw_axes, list) or not all(isinstance(a, dict) for a in raw_axes):
            raise ValueError("sweep spec: 'axes' must be an array of tables ([[axes]])")
        axes = tuple(_axis(raw, i) for i, raw in enumerate(raw_axes))
        names = [a.name for a in axes]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ValueError(f"sweep spec: axis name(s) {', '.join(duplicates)} given twice")
        reserved = sorted(set(names) & set(_RESERVED_COLUMNS))
        if reserved:
            raise ValueError(f"axis '{reserved[0]}': the name is a results column; rename it")
        if any(a.is_random for a in axes) and samples < 1:
            raise ValueError("sweep spec: random axes need 'samples' >= 1 (the number of draws)")
        if samples and not any(a.is_random for a in axes):
            raise ValueError("sweep spec: 'samples' is given but no axis is random")
        total = len(controllers) * len(plants) * max(1, samples)
        for axis in axes:
            total *= 1 if axis.is_random else len(axis.values)
        if total > MAX_RUNS:
            raise ValueError(f"sweep spec: the axes, samples, controllers and plants make "
                             f"{total:.3g} runs, over the limit of {MAX_RUNS:.0e} (MAX_RUNS)")

        spec = cls(name=name, base=base, source=source, axes=axes, controllers=controllers,
                   plants=plants, samples=samples, seed=seed, batch_size=batch_size,
                   description=str(document.get("description", "")), spec_path=spec_path)
        spec._check_axis_values()
        return spec

    # -- the runs ----------------------------------------------------------------------
    def points(self) -> list[dict]:
        """Every point: the grid axes' product, times the random draws."""
        grid = [a for a in self.axes if not a.is_random]
        random_axes = [(i, a) for i, a in enumerate(self.axes) if a.is_random]
        draws = {a.name: a.draw(self.samples, self.seed, i) for i, a in random_axes}
        grid_points = itertools.product(*(a.values for a in grid))
        points = []
        for combination in grid_points:
            base_point = dict(zip((a.name for a in grid), combination))
            if not random_axes:
                points.append(base_point)
                continue
            for k in range(self.samples):
                points.append({**base_point, **{a.name: draws[a.name][k] for _, a in random_axes}})
        # Keep the spec's axis order in every point.
        return [{a.name: p[a.name] for a in self.axes} for p in points]

    def runs(self) -> list[Run]:
        """Every (point, controller, plant). A controller that reads none of an axis's
        paths (the PID and controllers.adaptive.*) runs once per distinct value of the other
        axes: its other runs carry `same_as`, the run whose row they copy."""
        if self._runs is None:
            fingerprint = self.fingerprint()
            runs, first = [], {}
            for point in self.points():
                for controller in self.controllers:
                    read = tuple((a.name, point[a.name]) for a in self.axes
                                 if any(affects(path, controller) for path in a.paths))
                    for plant in self.plants:
                        key = (controller, plant, json.dumps(read, default=str))
                        this = run_id(fingerprint, point, controller, plant)
                        runs.append(Run(this, tuple(point.items()), controller, plant,
                                        same_as=first.get(key, "")))
                        first.setdefault(key, this)
            self._runs = runs
        return self._runs

    def fingerprint(self) -> str:
        """A hash of the base scenario (after `set`) and the axes' paths and modes."""
        text = json.dumps({"base": self.base,
                           "axes": [[a.name, a.paths, a.scale] for a in self.axes]},
                          sort_keys=True, default=str)
        return hashlib.sha1(text.encode()).hexdigest()

    def document(self, point: dict) -> dict:
        """The scenario document of one point: the base with the axes applied. Only the
        tables along the axes' paths are copied (the rest is shared with the base, which
        nothing writes to): a deep copy of the whole base was a tenth of a run's Python."""
        document = dict(self.base)
        copied: set[int] = set()
        for axis in self.axes:
            for path in axis.paths:
                _copy_along(document, path.split("."), copied)
                apply(document, path, point[axis.name], axis.scale)
        _keep_the_rated_payload(document, self.base)
        return document

    def scenario(self, point: dict):
        """The validated apfc.Scenario of one point: what Scenario.from_dict of the point's
        document gives, or raises. The base is validated once (per copy of the spec), and a
        point validates only the top-level tables its axes changed, on a copy of the
        base's Scenario (pydantic's validate_assignment runs the same field validators as
        a whole validation); a table it rejects goes through the whole validation, so that
        the error is the one from_dict gives. Validating the whole document was a third of
        a point's scenario."""
        from pydantic import ValidationError

        from apfc.scenario import Scenario

        document = self.document(point)
        base = self._validated_base()
        if base:
            changed = {key: table for key, table in document.items()
                       if key not in self.base or table is not self.base[key]}
            try:
                return base.with_tables(changed)
            except ValidationError:
                pass  # from_dict below raises it, worded as for any scenario
        return Scenario.from_dict(document, source=self.source)

    def _validated_base(self):
        if self._base_scenario is None:
            from apfc.scenario import Scenario

            try:  # as from_dict does, without building it (each point builds its own)
                self._base_scenario = Scenario.model_validate(
                    {**self.base, "source": str(self.source) if self.source else None})
            except ValueError:  # pydantic's ValidationError is one
                self._base_scenario = False
        return self._base_scenario

    # -- checks -------------------------------------------------------------------------
    def _check_axis_values(self) -> None:
        """Each axis's extreme values (every grid value for a short grid), applied alone to
        the base, must give a scenario that validates: the error names the axis."""
        for i, axis in enumerate(self.axes):
            values = (list(axis.values) if not axis.is_random
                      else axis.draw(self.samples, self.seed, i))
            numeric = all(isinstance(v, (int, float)) for v in values)
            if len(values) > 8 and numeric:
                values = [min(values), max(values)]
            for path in axis.paths:
                try:
                    new_fields = [key for node, key in _targets(self.base, path.split("."), [],
                                                                path) if key not in node]
                except ValueError as error:
                    raise ValueError(f"axis '{axis.name}': {error}") from None
                if new_fields:  # a field the base does not give: the schema must know it
                    document = copy.deepcopy(self.base)
                    apply(document, path, values[0], scale=False)
                    try:
                        _validate(document, self.source, "")
                    except ValueError as error:
                        if "Extra inputs are not permitted" in str(error):
                            raise ValueError(f"axis '{axis.name}': unknown path '{path}': the "
                                             "scenario has no such field") from None
            for value in [v for k, v in enumerate(values) if v not in values[:k]]:
                document = copy.deepcopy(self.base)
                try:
                    for path in axis.paths:
                        apply(document, path, value, axis.scale)
                except ValueError as error:
                    raise ValueError(f"axis '{axis.name}': {error}") from None
                _validate(document, self.source, f"axis '{axis.name}' = {value!r}")


_RESERVED_COLUMNS = ("run_id", "controller", "plant", "status", "message", "E_A",
                     "E_A_per_joint", "rms_error", "max_error", "friction_share", "m_hat",
                     "I_hat", "friction_tracking", "plant_tolerance_missed", "theta_FS_hat",
                     "theta_FD_hat", "wall_time_s", "worker")


def affects(path: str, controller: str) -> bool:
    """Whether the scenario field at `path` can change a run of `controller`: the PID reads
    controllers.pid only of the gains; the model-based law Lambda and K_S; the friction
    feedforward those and controllers.friction_feedforward; the adaptive laws Lambda, K_S
    and controllers.adaptive. Everything else (robot, payload, friction,
    reference, timing, sensing, actuation, events) reaches every controller."""
    parts = path.split(".")
    if parts[0] != "controllers" or len(parts) < 2:
        return True
    table = parts[1]
    if table == "pid":
        return controller == "pid"
    if table == "adaptive":
        return controller not in ("pid", "model_based", "friction_feedforward")
    if table == "friction_feedforward":
        return controller == "friction_feedforward"
    if table in ("Lambda", "K_S"):
        return controller != "pid"
    return True


def _keep_the_rated_payload(document: dict, base: dict) -> None:
    """An axis on payload.mass or payload.inertia moves the true payload, not the one the
    controllers are designed for (apfc.scenario.PayloadSpec.rated): the base's stays
    rated, so the default law's box and the status rule's bounds do not follow the draw.
    (document["payload"] is the point's own copy whenever an axis changed it.)"""
    payload, nominal = document.get("payload"), base.get("payload")
    if payload is None or payload is nominal:
        return
    payload.setdefault("rated_mass", nominal.get("rated_mass", nominal["mass"]))
    payload.setdefault("rated_inertia", nominal.get("rated_inertia", nominal["inertia"]))


def run_id(fingerprint: str, point: dict, controller: str, plant: str) -> str:
    text = json.dumps({"base": fingerprint, "point": {k: repr(v) for k, v in point.items()},
                       "controller": controller, "plant": plant}, sort_keys=True)
    return hashlib.sha1(text.encode()).hexdigest()[:20]


# -- dotted paths ------------------------------------------------------------------------
def apply(document: dict, path: str, value, scale: bool) -> None:
    """Set (or, with scale, multiply) the field at a dotted path of a scenario document, in
    place. Through the `friction` list: every joint, or `friction.<joint>.<field>`."""
    if not isinstance(path, str) or not path or any(not part for part in path.split(".")):
        raise ValueError(f"bad path {path!r} (dotted field names, e.g. payload.mass)")
    for node, key in _targets(document, path.split("."), [], path):
        if scale:
            if key not in node:
                raise ValueError(f"cannot scale '{path}': the base scenario does not give it")
            node[key] = _scaled(node[key], value, path)
        else:
            node[key] = copy.deepcopy(value)


def _copy_along(node: dict, parts: list[str], copied: set[int]) -> None:
    """Replace, in place, the tables and lists of tables along a dotted path below `node`
    (itself already a copy) by shallow copies, so that `apply` writes to copies only.
    `copied` holds the ids of the copies made (each is made once)."""
    if len(parts) < 2 or not isinstance(node, dict) or parts[0] not in node:
        return  # the leaf, or a path `apply` rejects with its own message
    child = node[parts[0]]
    if isinstance(child, dict):
        if id(child) not in copied:
            child = node[parts[0]] = dict(child)
            copied.add(id(child))
        _copy_along(child, parts[1:], copied)
    elif isinstance(child, list) and all(isinstance(c, dict) for c in child):
        if id(child) not in copied:
            child = node[parts[0]] = [dict(c) for c in child]
            copied.update(id(c) for c in [child, *child])
        for member in child:  # friction.<field> or friction.<joint>.<field>
            _copy_along(member, parts[1:], copied)
            _copy_along(member, parts[2:], copied)


def _targets(node, parts: list[str], walked: list[str], path: str) -> list[tuple[dict, str]]:
    """The (table, key) pairs a path names: one, or one per member of a list of tables."""
    if not isinstance(node, dict):
        raise ValueError(f"unknown path '{path}': '{'.'.join(walked)}' is a value, not a table")
    key = parts[0]
    if len(parts) == 1:
        return [(node, key)]
    if key not in node:
        raise ValueError(f"unknown path '{path}': the scenario has no "
                         f"'{'.'.join(walked + [key])}'")
    child = node[key]
    if isinstance(child, list) and all(isinstance(c, dict) for c in child):
        if not child:
            raise ValueError(f"unknown path '{path}': '{'.'.join(walked + [key])}' is empty")
        named = [c for c in child if c.get("joint") == parts[1]]
        if named and len(parts) > 2:  # friction.<joint>.<field>
            members, rest = named, parts[2:]
        else:  # friction.<field>: every joint
            members, rest = child, parts[1:]
        return [target for member in members
                for target in _targets(member, rest, walked + [key], path)]
    return _targets(child, parts[1:], walked + [key], path)


def _scaled(base, factor, path):
    if isinstance(factor, bool) or not isinstance(factor, (int, float)):
        raise ValueError(f"a scale factor for '{path}' must be a number, got {factor!r}")
    if isinstance(base, bool):
        raise ValueError(f"cannot scale '{path}': it is a boolean")
    if isinstance(base, (int, float)):
        return base * factor
    if isinstance(base, list):
        return [_scaled(b, factor, path) for b in base]
    raise ValueError(f"cannot scale '{path}': it is {type(base).__name__}, not a number")


# -- helpers -----------------------------------------------------------------------------
def _load_base(scenario, base_dir: Path | None) -> tuple[dict, Path]:
    from apfc.scenario.shipped import SCENARIOS

    if not isinstance(scenario, str) or not scenario:
        raise ValueError("sweep spec: 'scenario' must be a shipped scenario name or a path")
    if scenario in SCENARIOS:
        path = SCENARIOS[scenario]
    else:
        path = (Path(base_dir) if base_dir else Path.cwd()) / scenario
    if not path.is_file():
        raise ValueError(f"sweep spec: scenario '{scenario}' is neither a shipped scenario "
                         f"({', '.join(SCENARIOS)}) nor a file")
    try:
        return tomllib.loads(path.read_text()), path.resolve()
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise ValueError(f"sweep spec: scenario '{path}' is not valid TOML: {error}") from None


def _validate(document: dict, source: Path | None, what: str) -> None:
    from apfc.scenario import Scenario

    try:
        Scenario.from_dict(copy.deepcopy(document), source=source)
    except ValueError as error:
        raise ValueError(f"{what}: the scenario rejects it: {_one_line(error)}") from None


def _one_line(error: Exception) -> str:
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    if len(lines) == 1 and " is invalid: " in lines[0] and lines[0].startswith("scenario "):
        lines = [lines[0].split(" is invalid: ", 1)[1]]  # the field; the spec names the file
    if len(lines) > 1 and lines[0].endswith("is invalid:"):
        lines = lines[1:]
    if len(lines) > 2:  # pydantic lists each alternative of a union: keep the first two
        lines = lines[:2] + [f"(and {len(lines) - 2} more)"]
    return "; ".join(lines)


def _names(value, known, key) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value:
        raise ValueError(f"sweep spec: '{key}' must be a non-empty list of names")
    unknown = [v for v in value if v not in known]
    if unknown:
        raise ValueError(f"sweep spec: unknown {key} {unknown[0]!r}; known: {', '.join(known)}")
    return tuple(dict.fromkeys(value))


def _count(value, key, minimum, maximum) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ValueError(f"sweep spec: '{key}' must be an integer >= {minimum}, got {value!r}")
    if value > maximum:
        raise ValueError(f"sweep spec: '{key}' = {value} is over the limit of {maximum:.3g}")
    return value


def _number(raw, key, where) -> float:
    value = raw.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{where}: '{key}' must be a finite number, got {value!r}")
    return float(value)


def _axis(raw: dict, index: int) -> Axis:
    paths = raw.get("path")
    label = raw.get("name") or (paths if isinstance(paths, str) else f"#{index + 1}")
    where = f"axis '{label}'"
    unknown = sorted(set(raw) - AXIS_KEYS)
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {', '.join(unknown)}; "
                         f"known: {', '.join(sorted(AXIS_KEYS))}")
    if isinstance(paths, str):
        paths = [paths]
    if not isinstance(paths, list) or not paths or not all(isinstance(p, str) for p in paths):
        raise ValueError(f"{where}: 'path' must be a dotted path or a list of them")
    if not isinstance(label, str) or not label:
        raise ValueError(f"{where}: 'name' must be a non-empty string")
    scale = raw.get("scale", False)
    if not isinstance(scale, bool):
        raise ValueError(f"{where}: 'scale' must be true or false")
    kinds = [k for k in ("values", "grid", "distribution") if k in raw]
    if len(kinds) != 1:
        raise ValueError(f"{where}: give exactly one of 'values', 'grid' or 'distribution'")
    common = {"name": label, "paths": tuple(paths), "scale": scale}
    if kinds[0] == "values":
        return Axis(**common, values=_listed_values(raw["values"], where))
    if kinds[0] == "grid":
        return Axis(**common, values=_grid_values(raw["grid"], where))
    return Axis(**common, **_distribution(raw, where))


def _listed_values(values, where: str) -> tuple:
    """An axis's 'values': a non-empty list (of at most MAX_RUNS), no non-finite float."""
    if not isinstance(values, list):
        raise ValueError(f"{where}: 'values' must be a list")
    if not values:
        raise ValueError(f"{where}: the grid is empty ('values' = [])")
    if len(values) > MAX_RUNS:
        raise ValueError(f"{where}: {len(values)} values, over the limit of "
                         f"{MAX_RUNS:.0e} runs (MAX_RUNS)")
    for v in values:
        if isinstance(v, float) and not math.isfinite(v):
            raise ValueError(f"{where}: grid value {v!r} is not finite")
    return tuple(values)


def _grid_values(grid, where: str) -> tuple[float, ...]:
    """The points of an axis's 'grid' {start, stop, num, spacing}: linear or log spaced."""
    if not isinstance(grid, dict) or set(grid) - {"start", "stop", "num", "spacing"}:
        raise ValueError(f"{where}: 'grid' must be {{start, stop, num, spacing}}")
    start, stop = _number(grid, "start", where), _number(grid, "stop", where)
    num = grid.get("num")
    if isinstance(num, bool) or not isinstance(num, int) or num < 1:
        raise ValueError(f"{where}: the grid is empty (grid.num must be an integer >= 1, "
                         f"got {num!r})")
    if num > MAX_RUNS:
        raise ValueError(f"{where}: grid.num = {num} would make {num:.3g} points, over "
                         f"the limit of {MAX_RUNS:.0e} runs (MAX_RUNS)")
    spacing = grid.get("spacing", "linear")
    if spacing not in SPACINGS:
        raise ValueError(f"{where}: grid.spacing must be one of {', '.join(SPACINGS)}, "
                         f"got {spacing!r}")
    if spacing == "log":
        if start <= 0 or stop <= 0:
            raise ValueError(f"{where}: a log grid needs start and stop > 0")
        values = np.geomspace(start, stop, num)
    else:
        with np.errstate(over="ignore", invalid="ignore"):
            values = np.linspace(start, stop, num)
    if not np.all(np.isfinite(values)):
        raise ValueError(f"{where}: the grid from {start} to {stop} is not finite "
                         "(the span overflows)")
    return tuple(float(v) for v in values)


def _distribution(raw: dict, where: str) -> dict:
    """The Axis fields of a random axis: its 'distribution' and its parameters (mean and
    std of a normal one; low and high of the others), checked."""
    distribution = raw["distribution"]
    if distribution not in DISTRIBUTIONS:
        raise ValueError(f"{where}: unknown distribution {distribution!r}; known: "
                         f"{', '.join(DISTRIBUTIONS)}")
    if distribution == "normal":
        extra = sorted({"low", "high"} & set(raw))
        if extra:
            raise ValueError(f"{where}: a normal distribution takes mean and std, not {extra[0]}")
        mean, std = _number(raw, "mean", where), _number(raw, "std", where)
        if std <= 0:
            raise ValueError(f"{where}: a normal distribution needs std > 0, got {std}")
        return {"distribution": distribution, "mean": mean, "std": std}
    extra = sorted({"mean", "std"} & set(raw))
    if extra:
        raise ValueError(f"{where}: a {distribution} distribution takes low and high, "
                         f"not {extra[0]}")
    low, high = _number(raw, "low", where), _number(raw, "high", where)
    if not low < high and not (distribution == "integers" and low == high):
        raise ValueError(f"{where}: a {distribution} distribution needs low < high, "
                         f"got {low} and {high}")
    if distribution == "log-uniform" and low <= 0:
        raise ValueError(f"{where}: a log-uniform distribution needs low > 0, got {low}")
    if distribution == "integers" and (low != int(low) or high != int(high)):
        raise ValueError(f"{where}: an integers distribution needs whole low and high")
    if distribution == "integers" and max(abs(low), abs(high)) > MAX_WHOLE:
        raise ValueError(f"{where}: an integers distribution needs |low|, |high| <= 2**53")
    if not math.isfinite(high - low):
        raise ValueError(f"{where}: high - low overflows ({low} to {high})")
    return {"distribution": distribution, "low": low, "high": high}
