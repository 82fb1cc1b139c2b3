"""docs/scenario.md is what apfc.studies.scenario_reference generates from the scenario's
pydantic models: a field added, removed or retyped changes the page, so it cannot drift;
and every field the page lists has a meaning and (if it is a number) a unit."""

from __future__ import annotations

import re
import typing

import pytest
from pydantic import BaseModel

from apfc import scenario as schema
from apfc.studies import scenario_reference as reference

DOC = reference.DOC


def test_docs_scenario_md_is_the_generated_page():
    assert DOC.read_text() == reference.render(), (
        f"docs/scenario.md is stale: run `{reference.COMMAND}`")


def _models(model: type[BaseModel]):
    """Every model reachable from `model` through its fields' annotations."""
    seen, stack = [], [model]
    while stack:
        current = stack.pop()
        if current in seen:
            continue
        seen.append(current)
        for info in current.model_fields.values():
            stack += [t for t in _leaves(info.annotation)
                      if isinstance(t, type) and issubclass(t, BaseModel)]
    return seen


def _leaves(annotation):
    args = typing.get_args(annotation)
    return [annotation] if not args else [leaf for a in args for leaf in _leaves(a)]


def test_every_table_of_the_schema_is_documented():
    documented = {model for _, model, _ in reference.TABLES}
    assert set(_models(schema.Scenario)) == documented


def test_the_real_world_tables_are_on_the_page():
    text = DOC.read_text()
    for header, field in (("[sensing]", "encoder_resolution"), ("[actuation]", "torque_limit"),
                          ("[[payload_events]]", "t")):
        section = text.split(f"## `{header}`", 1)[1].split("\n## ", 1)[0]
        assert f"| `{field}` |" in section


@pytest.mark.parametrize("header, model", [(h, m) for h, m, _ in reference.TABLES],
                         ids=[h for h, _, _ in reference.TABLES])
def test_every_field_has_a_meaning_and_every_number_a_unit(header, model):
    rows = reference.rows(model)
    assert rows, header
    for row in rows:
        assert row.meaning, f"{row.key} has no meaning: comment it in scenario.py"
        if re.search(r"\b(float|int)\b", row.type):  # a number (not a name like "joint")
            assert row.unit, f"{row.key} has no unit: add it to scenario_reference.UNITS"


def test_the_rows_read_the_models():
    # Against the models directly: the names, the defaults and the required fields.
    rows = {row.name: row for row in reference.rows(schema.TimingSpec)}
    assert list(rows) == list(schema.TimingSpec.model_fields)
    assert rows["duration"].default == str(schema.TimingSpec().duration)
    assert rows["duration"].type == "finite float > 0"
    payload = {row.name: row for row in reference.rows(schema.PayloadSpec)}
    assert payload["mass"].default == "required" and payload["mass"].type == "finite float >= 0"
    events = {row.name: row for row in reference.rows(schema.PayloadEventSpec)}
    assert events["offset"].type == "list of 3 float"
    assert events["offset"].meaning == "default: robot.payload_offset"


def test_comments_are_read_beside_or_above_a_field():
    class Example(BaseModel):
        # above, first line
        # above, second line
        a: int = 1
        b: float = 2.0  # beside

        c: str = ""

    comments = reference.source_comments(Example)
    assert comments == {"a": "above, first line above, second line", "b": "beside"}
