"""The one parameter schema: every key that reaches a component matches that component.

The config's keys, units, ranges and defaults live in ``landlab_geoflow.parameters.SCHEMA``;
each key's ``target`` names the component argument it becomes. These tests hold the schema and
the components together: a target is a real argument, a default is the component's default and
a set of choices is exactly what the component accepts.
"""

from __future__ import annotations

import inspect

import pytest

from landlab_geoflow import (
    Dewatering,
    DrainageScreen,
    Entrainment,
    PoreConsolidation,
    SPHTwoPhaseFlow,
)
from landlab_geoflow.parameters import (
    CONSOLIDATION_SCHEMES,
    DEFAULT_MIN_POROSITY,
    SCHEMA,
    targets,
)

#: builder part -> the callable that receives its arguments
RECEIVERS = {
    "flow": SPHTwoPhaseFlow.__init__,
    "closure": Dewatering.__init__,
    "consolidation": PoreConsolidation.__init__,
    "screen": DrainageScreen.__init__,
    "entrainment": Entrainment.__init__,
}


def _spec(dotted):
    sec, _, key = dotted.rpartition(".")
    return SCHEMA[sec][key]


def _targets():
    return [(part, arg, dotted) for part, args in targets().items() for arg, dotted in args.items()]


@pytest.mark.parametrize("part, arg, dotted", _targets())
def test_target_is_an_argument_with_the_same_default(part, arg, dotted):
    params = inspect.signature(RECEIVERS[part]).parameters
    assert arg in params, f"{dotted} -> {part}.{arg}: no such argument"
    assert _spec(dotted).default == params[arg].default, dotted


def test_every_part_has_targets():
    assert sorted(targets()) == sorted(RECEIVERS)
    assert len(targets()["flow"]) == 20


def test_closure_targets_also_fit_the_flow_closure():
    params = inspect.signature(SPHTwoPhaseFlow.set_closure).parameters
    assert set(targets()["closure"]) <= set(params)


def test_consolidation_schemes_are_exactly_the_components():
    from landlab_geoflow import pore_consolidation

    assert set(CONSOLIDATION_SCHEMES) == set(pore_consolidation._SCHEMES)
    assert "explicit" not in SCHEMA["numerics"]["consolidation_scheme"].choices


def test_min_porosity_default_builds_dewatering():
    assert 0.0 < DEFAULT_MIN_POROSITY < 1.0
    assert SCHEMA["material"]["min_porosity"].default == DEFAULT_MIN_POROSITY


@pytest.mark.parametrize("key", ["time_scheme", "pressure_gravity", "partner_coupling"])
def test_flow_choices_are_accepted_by_the_flow(key):
    from landlab import RasterModelGrid

    for choice in SCHEMA["numerics"][key].choices:
        g = RasterModelGrid((4, 5), xy_spacing=1.0)
        g.add_zeros("topographic__elevation", at="node")
        SPHTwoPhaseFlow(g, **{key: choice})
