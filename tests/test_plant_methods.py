"""The plant step's methods as the Python API names them (apfc.simulation.PLANT_METHODS,
plant_method_order): the scenario's schema, the core and the studies agree on one list."""

import typing

import pytest

from apfc import _core, simulation
from apfc.scenario import TimingSpec


def test_the_core_knows_every_method_the_schema_accepts():
    accepted = typing.get_args(TimingSpec.model_fields["plant_method"].annotation)
    assert set(simulation.PLANT_METHODS) == {"semi_implicit_euler", "rosenbrock2"}
    for method in accepted:  # _core.plant_method_order raises on a name it has no step for
        assert _core.plant_method_order(method) in (1, 2)


def test_each_method_has_the_order_docs_method_md_gives_it():
    # §2: semi-implicit Euler is first order; §2.1: the Rosenbrock-W step is second order
    # (tests/test_plant_step.py measures the observed orders).
    assert simulation.plant_method_order("semi_implicit_euler") == 1
    assert simulation.plant_method_order("rosenbrock2") == 2


def test_an_unknown_method_is_named_in_one_line():
    with pytest.raises(ValueError, match=r"unknown plant method 'rk4'; known: semi_implicit_euler"):
        simulation.plant_method_order("rk4")
