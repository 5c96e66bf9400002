"""Bed surface of a Landlab raster grid, sampled at arbitrary points (particles).

:class:`BedSurface` reads ``topographic__elevation`` and the node status of a
:class:`~landlab.RasterModelGrid`, precomputes nodal gradients and Hessians
(fourth-order differences where the stencil is open) and samples points with the
numba kernels of :mod:`landlab_geoflow.kernels.terrain`: elevation and gradient
from a C¹ bicubic Hermite patch per cell (one function and its exact gradient),
the Hessian bilinearly. LOOPED grid edges make the surface periodic.

Examples
--------
>>> import numpy as np
>>> from landlab import RasterModelGrid
>>> grid = RasterModelGrid((5, 6), xy_spacing=2.0)
>>> z = grid.add_field("topographic__elevation", 0.5 * grid.x_of_node, at="node")
>>> bed = BedSurface(grid)
>>> s = bed.sample(np.array([3.3, 50.0]), np.array([4.1, 1.0]))
>>> s.elevation.round(6).tolist(), s.flag.tolist()
([1.65, 5.0], [0, 1])
>>> s.gradient_x.round(12).tolist()
[0.5, 0.5]
>>> float(s.gravity_factor[0])  # cos^2 of the slope angle
0.8
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from landlab import NodeStatus, RasterModelGrid

from .kernels.terrain import (
    FLAG_CLOSED,
    FLAG_OK,
    FLAG_OUTSIDE,
    bed_normal_and_gravity,
    hermite_cells,
    nodal_bed_derivatives,
    sample_bed,
)

__all__ = ["BedSurface", "BedSample", "FLAG_OK", "FLAG_OUTSIDE", "FLAG_CLOSED", "looped_axes"]


def looped_axes(grid: RasterModelGrid) -> tuple[bool, bool]:
    """Whether the grid is periodic in x and in y (both edges of the axis LOOPED).

    Periods are ``ncols * dx`` and ``nrows * dy``: every node is a distinct sample.
    """
    status = grid.status_at_node.reshape(grid.shape)
    looped = NodeStatus.LOOPED
    perx = bool(np.all(status[1:-1, 0] == looped) and np.all(status[1:-1, -1] == looped))
    pery = bool(np.all(status[0, 1:-1] == looped) and np.all(status[-1, 1:-1] == looped))
    return perx, pery


class BedSample(NamedTuple):
    """Bed data at a set of points (one entry per point)."""

    elevation: np.ndarray
    gradient_x: np.ndarray
    gradient_y: np.ndarray
    hessian_xx: np.ndarray
    hessian_xy: np.ndarray
    hessian_yy: np.ndarray
    normal: np.ndarray  # (n, 3) upward unit normal
    gravity_factor: np.ndarray  # g_eff / g
    flag: np.ndarray  # int8: 0 ok, 1 outside the grid, 2 over a closed node


class BedSurface:
    """Nodal bed geometry of a raster grid, sampled at points (C¹ Hermite patches).

    Parameters
    ----------
    grid : RasterModelGrid
        Grid with ``topographic__elevation`` at nodes. CLOSED nodes are walls:
        their elevation is never read.
    elevation : str
        Name of the elevation field.
    """

    def __init__(self, grid: RasterModelGrid, elevation: str = "topographic__elevation"):
        if not isinstance(grid, RasterModelGrid):
            raise ValueError("BedSurface needs a RasterModelGrid")
        if elevation not in grid.at_node:
            raise ValueError(f"grid has no node field {elevation!r}")
        self._grid = grid
        self._name = elevation
        self.refresh()

    def refresh(self) -> None:
        """Recompute the nodal derivatives (after the elevation or node status changed)."""
        g = self._grid
        shape = g.shape
        self.x0 = float(g.x_of_node[0])
        self.y0 = float(g.y_of_node[0])
        self.dx = float(g.dx)
        self.dy = float(g.dy)
        self.closed = np.ascontiguousarray((g.status_at_node == NodeStatus.CLOSED).reshape(shape))
        z = np.array(g.at_node[self._name], dtype=np.float64).reshape(shape)
        z[self.closed] = 0.0
        if not np.all(np.isfinite(z)):
            raise ValueError(
                f"{self._name} has non-finite values at open nodes; close them"
                " (grid.set_nodata_nodes_to_closed) or fill them"
            )
        self.z = np.ascontiguousarray(z)
        self.periodic = looped_axes(g)
        self.zx, self.zy, self.zxx, self.zxy, self.zyy = nodal_bed_derivatives(
            self.z, self.closed, self.dx, self.dy, *self.periodic
        )
        self.hermite_cells = hermite_cells(
            self.z, self.zx, self.zy, self.zxy, self.closed, self.dx, self.dy, *self.periodic
        )
        self._bc_code = g.bc_set_code

    #: Nodes (per axis) over which a change of one node's elevation reaches the nodal
    #: derivatives and the cells' Hermite flags (stencils of seven nodes, the cross
    #: derivative a difference of a difference, the flags a cell's corners); twice it
    #: bounds the nodes those values are computed from.
    WINDOW_REACH = 10

    def refresh_window(self, rows: slice, cols: slice) -> None:
        """Recompute the bed where nodes ``rows`` x ``cols`` changed elevation.

        Gives exactly what :meth:`refresh` gives (the derivatives and cell flags
        near the block, computed from a block padded by twice
        :attr:`WINDOW_REACH`); a full refresh where the node status changed or an
        axis is periodic.
        """
        g = self._grid
        if g.bc_set_code != self._bc_code or any(self.periodic):
            self.refresh()
            return
        nr, nc = g.shape
        r0, r1, _ = rows.indices(nr)
        c0, c1, _ = cols.indices(nc)
        if r0 >= r1 or c0 >= c1:
            return
        reach = self.WINDOW_REACH
        a0, a1 = max(r0 - 2 * reach, 0), min(r1 + 2 * reach, nr)
        b0, b1 = max(c0 - 2 * reach, 0), min(c1 + 2 * reach, nc)
        z = np.array(np.asarray(g.at_node[self._name]).reshape(nr, nc)[a0:a1, b0:b1],
                     dtype=np.float64)  # fmt: skip
        closed = self.closed[a0:a1, b0:b1]
        z[closed] = 0.0
        if not np.all(np.isfinite(z)):
            raise ValueError(f"{self._name} has non-finite values at open nodes")
        z = np.ascontiguousarray(z)
        closed = np.ascontiguousarray(closed)
        d = nodal_bed_derivatives(z, closed, self.dx, self.dy)
        hc = hermite_cells(z, d[0], d[1], d[3], closed, self.dx, self.dy)
        # copy back the nodes within the reach of the block, in the padded block's frame
        p0, p1 = max(r0 - reach, 0), min(r1 + reach, nr)
        q0, q1 = max(c0 - reach, 0), min(c1 + reach, nc)
        inner = (slice(p0 - a0, p1 - a0), slice(q0 - b0, q1 - b0))
        self.z[p0:p1, q0:q1] = z[inner]
        for arr, new in zip((self.zx, self.zy, self.zxx, self.zxy, self.zyy), d, strict=True):
            arr[p0:p1, q0:q1] = new[inner]
        self.hermite_cells[p0:p1, q0:q1] = hc[inner]

    def nodal_gradient(self) -> tuple[np.ndarray, np.ndarray]:
        """Nodal (dz/dx, dz/dy) as flat node arrays."""
        return self.zx.reshape(-1), self.zy.reshape(-1)

    def sample(self, x, y, u=None, v=None, gravity: float = 1.0) -> BedSample:
        """Bed data at points ``(x, y)``.

        Parameters
        ----------
        x, y : array_like
            Point coordinates.
        u, v : array_like, optional
            Horizontal velocity, for the curvature term of the bed-normal
            gravity; default zero.
        gravity : float
            ``g`` used in ``gravity_factor = g_eff / g`` with the curvature term
            (irrelevant without velocities).
        """
        x = np.ascontiguousarray(x, dtype=np.float64)
        y = np.ascontiguousarray(y, dtype=np.float64)
        if x.shape != y.shape or x.ndim != 1:
            raise ValueError("x and y must be 1-D arrays of equal length")
        if self._grid.bc_set_code != self._bc_code:
            self.refresh()
        out, flag = sample_bed(
            x, y, self.x0, self.y0, self.dx, self.dy,
            self.z, self.zx, self.zy, self.zxx, self.zxy, self.zyy, self.closed,
            self.hermite_cells, *self.periodic,
        )  # fmt: skip
        zeros = np.zeros_like(x)
        u = zeros if u is None else np.ascontiguousarray(u, dtype=np.float64)
        v = zeros if v is None else np.ascontiguousarray(v, dtype=np.float64)
        nx, ny, nz, geff = bed_normal_and_gravity(
            out[1], out[2], out[3], out[4], out[5], u, v, float(gravity)
        )
        normal = np.empty((x.size, 3))
        normal[:, 0], normal[:, 1], normal[:, 2] = nx, ny, nz
        return BedSample(
            out[0],
            out[1],
            out[2],
            out[3],
            out[4],
            out[5],
            normal,
            geff / float(gravity),
            flag,
        )

    def flags(self, x, y) -> np.ndarray:
        """Sampling flag only (0 ok, 1 outside, 2 over a closed node)."""
        return self.sample(x, y).flag
