"""The resistance and drag parameters at the particles: uniform, or read from node maps.

The basal friction angle, the Voellmy coefficient, Manning's n and the drag's
terminal velocity V_T may each be a number or a node map
(:data:`~landlab_geoflow.solver.parameters.SPATIAL`). :class:`Materials` gives
their values at any set of particle positions: a number everywhere, or the
bilinear interpolation of the map over the particle's cell with closed corners left
out (:func:`~landlab_geoflow.kernels.node_sampling.bilinear_at_points`). The values
are those of the ground where the particle is at each evaluation (a friction or
roughness map; a V_T map describes the flowing material by where it flows), read
from the map at every evaluation, so a model that changes a field between steps is
followed. The interpolated values lie within the range of the open corners, which
the component validated.

Examples
--------
>>> import numpy as np
>>> from landlab import RasterModelGrid
>>> from landlab_geoflow.node_parameters import NodeMap
>>> from landlab_geoflow.solver.domain import Domain
>>> from landlab_geoflow.solver.parameters import FlowParameters
>>> grid = RasterModelGrid((3, 5))
>>> _ = grid.add_zeros("topographic__elevation", at="node")
>>> phi = NodeMap(np.where(grid.x_of_node < 2.0, 10.0, 30.0))
>>> prm = FlowParameters(basal_friction_angle=phi, manning_n=0.05)
>>> m = Materials(prm, Domain(grid, prm)).at(np.array([1.0, 1.5, 3.0]), np.ones(3))
>>> np.degrees(np.arctan(m.tan_phi)).round(6).tolist(), m.manning_n.tolist(), m.xi
([10.0, 20.0, 30.0], [0.05, 0.05, 0.05], None)
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..kernels.node_sampling import bilinear_at_points
from ..node_parameters import NodeMap

__all__ = ["MaterialValues", "Materials"]


class MaterialValues(NamedTuple):
    """Per-particle values: ``tan_phi`` (tan of the basal friction angle), ``xi``
    (Voellmy coefficient, m/s2; None when the turbulent term is off), ``manning_n``
    (s m^-1/3) and ``vt`` (terminal velocity V_T, m/s)."""

    tan_phi: np.ndarray
    xi: np.ndarray | None
    manning_n: np.ndarray
    vt: np.ndarray


class Materials:
    """Samples the spatial parameters of ``params`` at particle positions."""

    def __init__(self, params, domain):
        self.params = params
        self.domain = domain

    def value(self, name: str, x, y) -> np.ndarray:
        """Parameter ``name`` at points ``x``, ``y`` (one value per point)."""
        v = getattr(self.params, name)
        if not isinstance(v, NodeMap):
            return np.full(x.shape[0], float(v))
        dom = self.domain
        g = dom.grid
        vals = np.ascontiguousarray(np.asarray(v.values, dtype=np.float64).reshape(g.shape))
        return bilinear_at_points(
            vals, np.ascontiguousarray(x), np.ascontiguousarray(y), dom.x0, dom.y0, g.dx, g.dy,
            dom.closed, dom.perx, dom.pery,
        )  # fmt: skip

    def at(self, x, y) -> MaterialValues:
        """All four parameters at points ``x``, ``y``."""
        prm = self.params
        xi = None
        if prm.turbulence_coefficient is not None:
            xi = self.value("turbulence_coefficient", x, y)
        return MaterialValues(
            tan_phi=np.tan(np.radians(self.value("basal_friction_angle", x, y))),
            xi=xi,
            manning_n=self.value("manning_n", x, y),
            vt=self.value("terminal_velocity", x, y),
        )
