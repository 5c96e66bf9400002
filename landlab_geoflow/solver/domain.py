"""The solver's domain: periodic axes, walls (CLOSED nodes) and the bed under the particles.

:class:`Domain` turns a Landlab raster grid into what the kernels need: the
periodic lengths (LOOPED edges), the origin and the cell-centred bounding box,
the wall mask and each node's distance to the nearest wall, the bed surface
(gradient, curvature, bed-normal gravity) at particle positions, and the wall
and periodic treatment of new positions. It is refreshed in place when the grid's
node status changes.

Examples
--------
>>> from landlab import RasterModelGrid
>>> from landlab_geoflow.solver.parameters import FlowParameters
>>> grid = RasterModelGrid((4, 6), xy_spacing=2.0)
>>> _ = grid.add_zeros("topographic__elevation", at="node")
>>> grid.set_looped_boundaries(False, True)  # left and right edges looped
>>> d = Domain(grid, FlowParameters(particle_spacing=2.0))
>>> d.period_x, d.period_y, d.kernel_periods
(12.0, 0.0, (12.0, 0.0, 2))
"""

from __future__ import annotations

import math

import numpy as np
from landlab import NodeStatus
from scipy.ndimage import distance_transform_edt

from ..bed_surface import BedSurface, looped_axes
from ..kernels.boundaries import enforce_walls, wrap
from .parameters import FlowParameters

__all__ = ["Domain"]


class Domain:
    """Geometry of the grid as the solver's kernels see it."""

    def __init__(self, grid, params: FlowParameters):
        self.grid = grid
        self.params = params
        self.dim = params.dimension
        self.update()

    def update(self):
        """(Re)read periodic axes, walls and bed from the grid."""
        g, p = self.grid, self.params
        nrows, ncols = g.shape
        self.perx, self.pery = looped_axes(g)
        self.x0 = float(g.x_of_node[0])
        self.y0 = float(g.y_of_node[0])
        self.period_x = ncols * g.dx if self.perx else 0.0
        self.period_y = nrows * g.dy if self.pery else 0.0
        self.xmin = self.x0 - 0.5 * g.dx
        self.ymin = self.y0 - 0.5 * g.dy
        self.closed = np.ascontiguousarray((g.status_at_node == NodeStatus.CLOSED).reshape(g.shape))
        if self.closed.any():  # distance of every node to the nearest wall node (m)
            self.wall_dist = np.ascontiguousarray(
                distance_transform_edt(~self.closed, sampling=(g.dy, g.dx))
            )
        else:
            self.wall_dist = np.full(g.shape, np.inf)
        self.bed = BedSurface(g) if p.slope is None else None
        self.bc_code = g.bc_set_code
        if self.dim == 1:
            if not self.pery:
                raise ValueError("dimension=1 needs LOOPED top and bottom grid edges (a strip)")
            rows = max(1, int(round(self.period_y / p.particle_spacing)))
            self.kappa_eff = p.smoothing_ratio * rows  # l = kappa * dp with rows merged
            self.kernel_periods = (self.period_x, 0.0, 1)
        else:
            self.kappa_eff = p.smoothing_ratio
            self.kernel_periods = (self.period_x, self.period_y, 2)

    @property
    def changed(self) -> bool:
        """The grid's node status changed since the last :meth:`update`."""
        return self.grid.bc_set_code != self.bc_code

    def short_periods(self, ell_max):
        """``(axis, period)`` of the looped axes shorter than four smoothing lengths
        ``ell_max``: kernel supports reach past half the period there, and the
        nearest-image sums miss neighbours."""
        per = self.kernel_periods
        return [(a, p) for a, p in (("x", per[0]), ("y", per[1])) if 0.0 < p < 4.0 * ell_max]

    def ky(self, y):
        """y coordinates as the kernels see them (all zero in 1-D mode)."""
        return np.zeros_like(y) if self.dim == 1 else y

    def sph_mass(self, p):
        """SPH masses: volumes (m3) in 2-D, volumes per strip width (m2) in 1-D."""
        return p.volume / self.period_y if self.dim == 1 else p.volume

    def wrapped(self, x, y):
        """Copies of ``x``, ``y`` wrapped into the periodic domain."""
        if self.perx:
            x = x.copy()
            wrap(x, self.xmin, self.period_x)
        if self.pery:
            y = y.copy()
            wrap(y, self.ymin, self.period_y)
        return x, y

    def bed_at(self, x, y, vx, vy):
        """Bed gradient, curvature, normal gravity ``g_n`` and slope factor ``sf`` at
        particle positions (velocities enter the curvature term of ``g_n``)."""
        p = self.params
        n = x.size
        if self.bed is None:
            z = np.zeros(n)
            gn = np.full(n, p.gravity * math.cos(p.slope))
            return dict(bx=z, by=z, bxx=z, bxy=z, byy=z, g_n=gn, sf=np.ones(n))
        xw, yw = self.wrapped(x, y)
        s = self.bed.sample(xw, yw, vx, vy, gravity=p.gravity)
        bx, by = s.gradient_x, s.gradient_y
        return dict(
            bx=bx,
            by=by,
            bxx=s.hessian_xx,
            bxy=s.hessian_xy,
            byy=s.hessian_yy,
            g_n=np.full(n, p.gravity) if p.vertical_gravity else s.gravity_factor * p.gravity,
            sf=np.sqrt(1.0 + bx * bx + by * by),
        )

    def walls(self, xo, yo, xn, yn, vx, vy):
        """Walls (in place) and periodic wrapping of new positions; location codes."""
        g = self.grid
        code = enforce_walls(
            xo, yo, xn, yn, vx, vy, self.x0, self.y0, g.dx, g.dy,
            self.closed, self.perx, self.pery,
        )  # fmt: skip
        wrap(xn, self.xmin, self.period_x)
        wrap(yn, self.ymin, self.period_y)
        return code
