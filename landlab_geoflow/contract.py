"""Landlab's component contract, applied to this package's components.

Landlab has no plugin registry for external components, so its own suite
(``tests/components/test_components.py``) never sees ours. This module
re-implements the same checks so that :data:`landlab_geoflow.COMPONENTS` is held
to them in our tests, plus the doc-string rule for field names shared with
Landlab's components.

Examples
--------
>>> from landlab.components import LinearDiffuser
>>> check_component(LinearDiffuser)
[]
"""

from __future__ import annotations

import inspect

import numpy as np
from landlab import RasterModelGrid

__all__ = ["check_component", "check_shared_docs", "REQUIRED_INFO_KEYS", "VALID_MAPPINGS"]

REQUIRED_INFO_KEYS = frozenset({"doc", "mapping", "dtype", "intent", "optional", "units"})
VALID_MAPPINGS = frozenset({"grid", "node", "link", "patch", "corner", "face", "cell"})
VALID_INTENTS = frozenset({"in", "out", "inout"})


def _add_inputs(cls, grid):
    for name, meta in cls._info.items():
        if meta["intent"].startswith("in"):
            at = meta["mapping"]
            if at == "grid":
                grid.at_grid[name] = np.array(0, dtype=meta["dtype"])
            else:
                grid.add_zeros(name, at=at, dtype=meta["dtype"])
    return grid


def check_component(cls, construct: bool = True) -> list[str]:
    """Return the list of contract violations of a component class (empty if none).

    Checks: ``_name`` equals the class name; ``_unit_agnostic`` is exactly True or
    False; ``_cite_as`` is a string; each ``_info`` entry has exactly the six
    keys, a valid numpy dtype, a valid mapping and intent, a boolean
    ``optional`` and a non-empty doc string; and (with ``construct``) the class
    builds from a 10 x 10 ``RasterModelGrid`` holding zero-valued inputs only and
    then provides every required output with its dtype.
    """
    problems = []
    name = getattr(cls, "__name__", repr(cls))
    if getattr(cls, "_name", None) != name:
        problems.append(f"{name}: _name is {getattr(cls, '_name', None)!r}, not the class name")
    ua = getattr(cls, "_unit_agnostic", None)
    if ua is not True and ua is not False:
        problems.append(f"{name}: _unit_agnostic must be True or False, got {ua!r}")
    if not isinstance(getattr(cls, "_cite_as", None), str):
        problems.append(f"{name}: _cite_as must be a (BibTeX) string")
    info = getattr(cls, "_info", None)
    if not isinstance(info, dict):
        return problems + [f"{name}: _info must be a dict"]
    for field, meta in info.items():
        keys = set(meta)
        if keys != REQUIRED_INFO_KEYS:
            missing = sorted(REQUIRED_INFO_KEYS - keys)
            extra = sorted(keys - REQUIRED_INFO_KEYS)
            problems.append(f"{name}.{field}: missing keys {missing}, unknown keys {extra}")
            continue
        try:
            np.dtype(meta["dtype"])
        except TypeError:
            problems.append(f"{name}.{field}: bad dtype {meta['dtype']!r}")
        if meta["mapping"] not in VALID_MAPPINGS:
            problems.append(f"{name}.{field}: invalid mapping {meta['mapping']!r}")
        if meta["intent"] not in VALID_INTENTS:
            problems.append(f"{name}.{field}: invalid intent {meta['intent']!r}")
        if not isinstance(meta["optional"], bool):
            problems.append(f"{name}.{field}: optional must be a bool")
        if not isinstance(meta["doc"], str) or not meta["doc"].strip():
            problems.append(f"{name}.{field}: empty doc")
        if "__" not in field and meta["mapping"] != "grid":
            problems.append(f"{name}.{field}: field names follow object__quantity")
    if construct and not problems:
        grid = _add_inputs(cls, RasterModelGrid((10, 10)))
        try:
            cls(grid, **_coupling_arguments(cls, grid))
        except Exception as exc:  # noqa: BLE001 - report any failure as a violation
            return problems + [f"{name}: cannot be built from zero inputs: {exc!r}"]
        for field, meta in info.items():
            if meta["intent"].endswith("out") and not meta["optional"]:
                at = meta["mapping"]
                if field not in grid[at]:
                    problems.append(f"{name}: missing output {field} at {at}")
                elif grid[at][field].dtype != np.dtype(meta["dtype"]):
                    problems.append(
                        f"{name}: output {field} has dtype {grid[at][field].dtype},"
                        f" expected {meta['dtype']}"
                    )
    return problems


def _coupling_arguments(cls, grid) -> dict:
    """Process components act on a flow (and a screen on a pore column): build those.

    A component whose constructor takes ``flow`` gets an empty SPHTwoPhaseFlow on
    the same grid (zero inputs: no release); ``pore`` is given as None.
    """
    params = inspect.signature(cls.__init__).parameters
    kw = {}
    if "flow" in params:
        from .flow import SPHTwoPhaseFlow

        if "topographic__elevation" not in grid.at_node:
            grid.add_zeros("topographic__elevation", at="node")
        kw["flow"] = SPHTwoPhaseFlow(grid)
    if "pore" in params:
        kw["pore"] = None
    return kw


def check_shared_docs(components, reference_components) -> list[str]:
    """Fields that appear in both sets of components must carry identical docs."""
    docs: dict[str, tuple[str, str]] = {}
    for comp in reference_components:
        for field, meta in comp._info.items():
            docs.setdefault(field, (comp.__name__, meta["doc"]))
    problems = []
    for comp in components:
        for field, meta in comp._info.items():
            if field in docs and docs[field][1] != meta["doc"]:
                problems.append(
                    f"{comp.__name__}.{field}: doc {meta['doc']!r} differs from"
                    f" {docs[field][0]}'s {docs[field][1]!r}"
                )
            docs.setdefault(field, (comp.__name__, meta["doc"]))
    return problems
