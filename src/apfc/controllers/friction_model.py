"""The fixed friction model of the friction-feedforward baseline (docs/method.md §7.1):
`[controllers.friction_feedforward] model`, "true" (the scenario's own [[friction]]
tables) or the path of a file that `apfc identify` wrote (identified.toml, or its --json
output), relative to the scenario file. Both hold one [[friction]] table per joint in the
scenario's format (docs/method.md §2, §11); only the static curve (7) of each is used."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

from apfc.errors import ScenarioError

TRUE = "true"  # the scenario's own friction: constant on the shipped scenarios
FIELD = "controllers.friction_feedforward.model"


def read_identified(path, joints) -> list:
    """One apfc.friction.LuGre per joint of `joints` (in that order) from the [[friction]]
    tables of `apfc identify`'s TOML or JSON at `path`. ScenarioError (one line, naming the
    file and what is wrong) for a file that is missing, not TOML/JSON, without [[friction]]
    tables, with an invalid table, or with a joint missing, unknown or given twice."""
    from apfc.scenario import MAX_FILE_BYTES, FrictionSpec, file_problem, lugre_models

    path = Path(path)
    where = f"{FIELD} '{path}'"
    problem = file_problem(path, MAX_FILE_BYTES)
    if problem:
        raise ScenarioError(f"{where} {problem} (give \"true\" or the output of apfc identify)")
    try:
        text = path.read_text()
        document = json.loads(text) if path.suffix.lower() == ".json" else tomllib.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError, UnicodeDecodeError) as error:
        kind = "JSON" if path.suffix.lower() == ".json" else "TOML"
        raise ScenarioError(f"{where}: not valid {kind}: {' '.join(str(error).split())}") from None
    tables = document.get("friction") if isinstance(document, dict) else None
    if not isinstance(tables, list) or not tables:
        raise ScenarioError(f"{where}: no [[friction]] tables (write it with apfc identify)")
    specs = []
    for index, table in enumerate(tables):
        try:
            specs.append(FrictionSpec.model_validate(table))
        except Exception as error:  # pydantic's ValidationError: name the table and field
            name = table.get("joint", f"#{index + 1}") if isinstance(table, dict) else f"#{index + 1}"
            raise ScenarioError(f"{where}: [[friction]] table {name} is invalid: "
                                f"{' '.join(str(error).split())}") from None
    seen = [spec.joint for spec in specs]
    twice = sorted({joint for joint in seen if seen.count(joint) > 1})
    if twice:
        raise ScenarioError(f"{where}: joint(s) {', '.join(twice)} given twice")
    try:
        return lugre_models(specs, list(joints))
    except ValueError as error:
        raise ScenarioError(f"{where}: {error}") from None


def friction_model(experiment) -> list:
    """The model the feedforward uses on `experiment` (an apfc.scenario.Experiment): its
    true friction for model = "true" ([] for a frictionless plant), else the file's."""
    model = experiment.scenario.controllers.friction_feedforward.model
    if model == TRUE:
        return list(experiment.friction)
    return read_identified(experiment.scenario._relative(model), experiment.robot.joint_names)
