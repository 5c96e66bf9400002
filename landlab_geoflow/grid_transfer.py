"""Particle-to-node transfer onto a Landlab raster grid, conserving totals exactly.

Node values are node totals divided by the node's tributary area ``dx * dy``
(perimeter nodes included, although Landlab gives them no cell), so that
``sum(depth * dx * dy)`` equals the particle volume sum to round-off.

Examples
--------
>>> import numpy as np
>>> from landlab import RasterModelGrid
>>> grid = RasterModelGrid((4, 4), xy_spacing=1.0)
>>> depth = particle_depth_at_nodes(grid, np.array([1.25]), np.array([1.5]), np.array([3.0]))
>>> float(depth.sum() * grid.dx * grid.dy)
3.0
>>> mean = volume_weighted_mean_at_nodes(
...     grid, np.array([1.0, 2.0]), np.array([1.0, 1.0]), np.array([1.0, 3.0]),
...     np.array([2.0, 4.0]))
>>> mean[grid.shape[1] + 1], mean[grid.shape[1] + 2], mean[0]
(2.0, 4.0, 0.0)
"""

from __future__ import annotations

import numpy as np
from landlab import NodeStatus, RasterModelGrid

from .kernels.transfer import scatter_to_nodes

__all__ = [
    "nearest_nodes",
    "particle_totals_at_nodes",
    "particle_depth_at_nodes",
    "volume_weighted_mean_at_nodes",
]


class TransferError(RuntimeError):
    """Particles that cannot be placed on the grid (outside it, or walled in)."""


def _prep(grid, x, y, q):
    if not isinstance(grid, RasterModelGrid):
        raise ValueError("grid must be a RasterModelGrid")
    x = np.ascontiguousarray(x, dtype=np.float64)
    y = np.ascontiguousarray(y, dtype=np.float64)
    q = np.ascontiguousarray(q, dtype=np.float64)
    if not (x.shape == y.shape == q.shape) or x.ndim != 1:
        raise ValueError("x, y and the quantity must be 1-D arrays of equal length")
    closed = np.ascontiguousarray((grid.status_at_node == NodeStatus.CLOSED).reshape(grid.shape))
    return x, y, q, closed


def particle_totals_at_nodes(grid, x, y, q, strict: bool = True) -> np.ndarray:
    """Sum an extensive particle quantity onto nodes (flat node array, same units).

    Raises :class:`TransferError` if a particle cannot be placed and ``strict``.
    """
    x, y, q, closed = _prep(grid, x, y, q)
    out = np.zeros(grid.shape)
    lost = scatter_to_nodes(
        x, y, q, float(grid.x_of_node[0]), float(grid.y_of_node[0]), grid.dx, grid.dy,
        closed, out,
    )  # fmt: skip
    if lost and strict:
        raise TransferError(f"{lost} particle(s) lie outside the grid or among closed nodes")
    return out.reshape(-1)


def particle_depth_at_nodes(grid, x, y, volume, strict: bool = True) -> np.ndarray:
    """Depth (m) at nodes from particle volumes (m3): node total over ``dx * dy``."""
    return particle_totals_at_nodes(grid, x, y, volume, strict) / (grid.dx * grid.dy)


def volume_weighted_mean_at_nodes(grid, x, y, volume, values, strict: bool = True):
    """Volume-weighted mean of a particle property at nodes (0 where no volume)."""
    values = np.ascontiguousarray(values, dtype=np.float64)
    num = particle_totals_at_nodes(grid, x, y, np.asarray(volume) * values, strict)
    den = particle_totals_at_nodes(grid, x, y, volume, strict)
    out = np.zeros_like(den)
    np.divide(num, den, out=out, where=den > 0.0)
    return out


def nearest_nodes(grid, x, y) -> np.ndarray:
    """Index of the node nearest each point (points outside the grid: the nearest edge
    node).

    >>> from landlab import RasterModelGrid
    >>> nearest_nodes(RasterModelGrid((3, 4)), np.array([0.4, 2.6, 9.0]),
    ...               np.array([0.2, 1.5, 1.0])).tolist()
    [0, 11, 7]
    """
    nr, nc = grid.shape
    col = np.clip(np.rint((np.asarray(x) - grid.x_of_node[0]) / grid.dx), 0, nc - 1)
    row = np.clip(np.rint((np.asarray(y) - grid.y_of_node[0]) / grid.dy), 0, nr - 1)
    return row.astype(np.int64) * nc + col.astype(np.int64)
