"""Landlab's component contract, applied to landlab_geoflow.COMPONENTS."""

import numpy as np
import pytest
from landlab import Component, RasterModelGrid
from landlab.components import COMPONENTS as LANDLAB_COMPONENTS
from landlab.components import LinearDiffuser

import landlab_geoflow
from landlab_geoflow.contract import check_component, check_shared_docs


@pytest.mark.parametrize("comp", landlab_geoflow.COMPONENTS, ids=lambda c: c.__name__)
def test_component_contract(comp):
    assert check_component(comp) == []


def test_components_listed_are_landlab_components():
    assert isinstance(landlab_geoflow.COMPONENTS, list)
    for comp in landlab_geoflow.COMPONENTS:
        assert issubclass(comp, Component)


def test_shared_field_docs_match_landlab():
    assert check_shared_docs(landlab_geoflow.COMPONENTS, LANDLAB_COMPONENTS) == []


class _Good(Component):
    _name = "_Good"
    _unit_agnostic = False
    _cite_as = "@article{x}"
    _info = {
        "topographic__elevation": dict(
            dtype=float, intent="in", optional=False, units="m", mapping="node",
            doc="Land surface topographic elevation",
        ),
        "debris_flow__depth": dict(
            dtype=float, intent="out", optional=False, units="m", mapping="node",
            doc="Depth of the flow",
        ),
    }  # fmt: skip

    def __init__(self, grid):
        super().__init__(grid)
        self.initialize_output_fields()


def _variant(**changes):
    info = {k: dict(v) for k, v in _Good._info.items()}
    attrs = {"_name": None, "_unit_agnostic": False, "_cite_as": "", "_info": info}
    field_changes = changes.pop("field", {})
    for key, val in field_changes.items():
        if val is None:
            info["debris_flow__depth"].pop(key)
        else:
            info["debris_flow__depth"][key] = val
    attrs.update(changes)
    cls = type("_Bad", (_Good,), attrs)
    if cls._name is None:
        cls._name = "_Bad"
    return cls


def test_checker_accepts_good_and_landlab_components():
    assert check_component(_Good) == []
    assert check_component(LinearDiffuser) == []


@pytest.mark.parametrize(
    "changes, fragment",
    [
        ({"_name": "Other"}, "_name"),
        ({"_unit_agnostic": 1}, "_unit_agnostic"),
        ({"_cite_as": None}, "_cite_as"),
        ({"field": {"doc": None}}, "missing keys"),
        ({"field": {"extra": 1}}, "unknown keys"),
        ({"field": {"mapping": "pixel"}}, "mapping"),
        ({"field": {"intent": "sideways"}}, "intent"),
        ({"field": {"dtype": "not-a-dtype"}}, "dtype"),
        ({"field": {"optional": "no"}}, "optional"),
    ],
)
def test_checker_rejects_broken_components(changes, fragment):
    problems = check_component(_variant(**changes))
    assert problems and any(fragment in p for p in problems)


def test_checker_catches_missing_output_and_construction_failure():
    class NoOutput(_Good):
        _name = "NoOutput"

        def __init__(self, grid):
            Component.__init__(self, grid)

    assert any("missing output" in p for p in check_component(NoOutput))

    class Fails(_Good):
        _name = "Fails"

        def __init__(self, grid):
            raise ValueError("needs a release")

    assert any("cannot be built" in p for p in check_component(Fails))


def test_shared_doc_mismatch_detected():
    class BadDoc(_Good):
        _name = "BadDoc"
        _info = {
            "topographic__elevation": dict(
                dtype=float, intent="in", optional=False, units="m", mapping="node",
                doc="elevation",
            )
        }  # fmt: skip

    problems = check_shared_docs([BadDoc], LANDLAB_COMPONENTS)
    assert problems and "topographic__elevation" in problems[0]
    grid = RasterModelGrid((3, 3))
    grid.add_zeros("topographic__elevation", at="node")
    assert np.all(grid.at_node["topographic__elevation"] == 0)
