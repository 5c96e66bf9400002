"""Spatial parameters as Landlab takes them: a number, a node field's name or a node array.

:func:`node_parameter` resolves such a value on a grid: a number stays a float, a
field name gives that field itself (read live: a coupled model may change it between
steps), an array must hold one value per node. :class:`NodeMap` carries a resolved
map with the name it came from, and :func:`check_open_nodes` validates a map at the
grid's open nodes (CLOSED nodes may hold nodata; they are never read).

Examples
--------
>>> import numpy as np
>>> from landlab import RasterModelGrid
>>> grid = RasterModelGrid((3, 4))
>>> phi = grid.add_full("debris_flow__basal_friction_angle", 20.0, at="node")
>>> node_parameter(grid, "basal_friction_angle", 25)
25.0
>>> m = node_parameter(grid, "basal_friction_angle", "debris_flow__basal_friction_angle")
>>> m.values is phi, m.source
(True, "field 'debris_flow__basal_friction_angle'")
>>> node_parameter(grid, "manning_n", np.zeros(5))
Traceback (most recent call last):
...
ValueError: manning_n must be a number, a node field name or one value per node (12), got ...
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from landlab import NodeStatus

__all__ = ["NodeMap", "check_open_nodes", "checked_parameter", "node_parameter"]


@dataclass(frozen=True, eq=False)
class NodeMap:
    """A parameter given per node: an ``array`` (one value per node), or the name of a
    node ``field`` of ``grid``, looked up at every use (so a field that a coupled model
    changes in place, or replaces, is followed)."""

    array: np.ndarray | None = None
    field: str | None = None
    grid: object = None

    @property
    def values(self) -> np.ndarray:
        """The node values now: the field itself when named, else the array."""
        return self.grid.at_node[self.field] if self.field else self.array

    @property
    def source(self) -> str:
        """Where the values come from, for messages and run records."""
        return f"field {self.field!r}" if self.field else "node array"

    @property
    def given(self):
        """The value as the caller gave it: the field name, or the array."""
        return self.field if self.field else self.values


def node_parameter(grid, name: str, value):
    """``value`` as a float, or as a :class:`NodeMap` on ``grid``'s nodes.

    A string names a node field (ValueError if the grid has none of that name);
    an array must have shape ``(number_of_nodes,)``; a :class:`NodeMap` is taken
    as it is. Values are not range-checked here (see :func:`check_open_nodes`).
    """
    if isinstance(value, NodeMap):
        return value
    if isinstance(value, str):
        if value not in grid.at_node:
            raise ValueError(f"{name}: no node field named {value!r} on the grid")
        arr = grid.at_node[value]
        if not np.issubdtype(arr.dtype, np.number):
            raise ValueError(f"{name}: node field {value!r} is not numeric ({arr.dtype})")
        return NodeMap(field=value, grid=grid)
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a number, got {value!r}")
    arr = np.asarray(value)
    if arr.ndim == 0:
        try:
            return float(arr)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a number, got {value!r}") from None
    nn = grid.number_of_nodes
    if arr.shape != (nn,) or not np.issubdtype(arr.dtype, np.number):
        raise ValueError(
            f"{name} must be a number, a node field name or one value per node ({nn}), "
            f"got shape {arr.shape}"
        )
    return NodeMap(np.asarray(arr, dtype=np.float64))


def check_open_nodes(grid, name: str, m: NodeMap, ok, allowed: str):
    """Raise ValueError unless ``ok(values)`` holds at every open node of ``grid``.

    ``ok`` maps an array to a boolean array; ``allowed`` says what is allowed
    (e.g. ``"in [0, 90) deg"``). The message names the first offending node.
    """
    open_ = np.flatnonzero(grid.status_at_node != NodeStatus.CLOSED)
    v = np.asarray(m.values, dtype=np.float64)[open_]
    with np.errstate(invalid="ignore"):
        good = np.isfinite(v) & ok(v)
    if not good.all():
        k = int(np.flatnonzero(~good)[0])
        node = int(open_[k])
        bad = int((~good).sum())
        raise ValueError(
            f"{name} ({m.source}) must be {allowed} at every open node: {bad} node(s) are "
            f"not, e.g. node {node} (x {grid.x_of_node[node]:g}, y {grid.y_of_node[node]:g}) "
            f"holds {v[k]:g}"
        )


def checked_parameter(grid, name: str, value, ok, allowed: str):
    """:func:`node_parameter`, validated: a number must satisfy ``ok``, a map at every
    open node (:func:`check_open_nodes`); ValueError ``"NAME must be ALLOWED ..."``.

    >>> from landlab import RasterModelGrid
    >>> checked_parameter(RasterModelGrid((3, 3)), "bed_porosity", 1.2,
    ...                   lambda v: (v >= 0) & (v < 1), "in [0, 1)")
    Traceback (most recent call last):
    ...
    ValueError: bed_porosity must be in [0, 1), got 1.2
    """
    v = node_parameter(grid, name, value)
    if isinstance(v, NodeMap):
        check_open_nodes(grid, name, v, ok, allowed)
    elif not (np.isfinite(v) and bool(ok(np.asarray(v)))):
        raise ValueError(f"{name} must be {allowed}, got {v:g}")
    return v
