"""Dewatering: the two-layer (saturated / desaturated) closure of the flowing mass.

Once the porosity of the mixture reaches its floor ``n_min`` the skeleton
cannot compact further and the mass desaturates from the top: a saturated
lower layer of relative height ``alpha`` and an upper layer with water
saturation ``S_r`` (air in the rest). Paper eqs 6-12 and 26-31; docs/dewatering.md.

The closure itself runs inside the flow at every particle and every RK stage
(the momentum terms need it there); this component switches the flow from the
paper's "previous model" (``alpha = 1``, porosity unclamped) to the two-layer
closure and reports the layer structure on the grid.
"""

from __future__ import annotations

import numpy as np
from landlab import Component

from .citation import CITATION
from .kernels.closure import closure

__all__ = ["Dewatering"]


def _field(units, doc, intent="out", optional=False):
    return dict(dtype=float, intent=intent, optional=optional, units=units, mapping="node", doc=doc)


class Dewatering(Component):
    """Two-layer closure: porosity floor, saturated relative height, air layer.

    Per point, with partial heights ``h_s`` and ``h_w``::

        n_raw = h_w / (h_s + h_w)
        n_raw >= n_min:  n = n_raw, alpha = 1, h = h_s + h_w, h_a = 0
        n_raw <  n_min:  n = n_min, h = h_s / (1 - n_min),
                         alpha = ((1 - n_min)/n_min * h_w/h_s - S_r) / (1 - S_r)  in [0, 1],
                         h_a = n_min (1 - S_eff)(1 - alpha) h

    The closure is reversible: when water returns, ``alpha`` rises back to 1
    and ``n`` can exceed ``n_min`` again. The momentum equations use ``alpha``
    and the layer densities (eqs 15-20, 27-30); the basal effective stress is
    ``g_n h (rho_bar - alpha rho_w) - dp_b``; a PoreConsolidation column spans
    the saturated layer ``alpha h`` only.

    Parameters
    ----------
    grid : RasterModelGrid
        The flow's grid.
    flow : SPHTwoPhaseFlow
        The flow whose closure this component sets.
    min_porosity : float
        Porosity floor ``n_min`` in (0, 1).
    upper_layer_saturation : float
        Water saturation ``S_r`` of the upper (desaturated) layer, in [0, 1).

    Examples
    --------
    A saturated column (n0 = 0.42) slumps; the back of it dewaters below n_min = 0.40:

    >>> import numpy as np
    >>> from landlab import RasterModelGrid
    >>> from landlab_geoflow import SPHTwoPhaseFlow
    >>> g = RasterModelGrid((3, 60), xy_spacing=0.5, xy_of_lower_left=(-20.0, 0.0))
    >>> g.set_looped_boundaries(True, False)
    >>> _ = g.add_zeros("topographic__elevation", at="node")
    >>> hs = g.add_zeros("debris_flow__release_solid_thickness", at="node")
    >>> hw = g.add_zeros("debris_flow__release_water_thickness", at="node")
    >>> col = (g.x_of_node > -5.0) & (g.x_of_node < 0.0)
    >>> hs[col], hw[col] = 2.9, 2.1
    >>> flow = SPHTwoPhaseFlow(g, dimension=1, terminal_velocity=5.0)
    >>> dew = Dewatering(g, flow=flow, min_porosity=0.4)
    >>> for _ in range(20):
    ...     dt = flow.calc_time_step()
    ...     _ = flow.run_one_step(dt)
    ...     _ = dew.run_one_step(dt)
    >>> st = flow.solid_state
    >>> round(float(st["n"].min()), 6)  # at or above the floor 0.4
    0.405216
    >>> a = g.at_node["debris_flow__saturated_fraction"]
    >>> round(float(a.min()), 3), round(float(a.max()), 3)
    (0.0, 1.0)
    """

    _name = "Dewatering"
    _unit_agnostic = False
    _cite_as = CITATION
    _info = {
        "debris_flow__solid_depth": _field(
            "m", "Vertical partial depth of the solid phase", intent="in"
        ),
        "debris_flow__water_depth": _field(
            "m", "Vertical partial depth of the water phase", intent="in"
        ),
        "debris_flow__saturated_fraction": _field(
            "-", "Relative height alpha of the saturated lower layer (1: fully saturated)"
        ),
        "debris_flow__air_depth": _field("m", "Vertical thickness of air in the upper layer"),
        "debris_flow__free_water_depth": _field(
            "m", "Vertical depth of water outside the solid skeleton (water-only nodes)"
        ),
    }

    def __init__(self, grid, flow=None, min_porosity=0.4, upper_layer_saturation=0.0):
        if flow is None:
            raise ValueError("flow: Dewatering needs the SPHTwoPhaseFlow it acts on (flow=...)")
        if flow.grid is not grid:
            raise ValueError("flow: the flow runs on another grid")
        n_min = float(min_porosity)
        if not (0.0 < n_min < 1.0):
            raise ValueError(f"min_porosity must be in (0, 1), got {min_porosity}")
        s_r = float(upper_layer_saturation)
        if not (0.0 <= s_r < 1.0):
            raise ValueError(
                f"upper_layer_saturation must be in [0, 1), got {upper_layer_saturation}"
            )
        super().__init__(grid)
        self._flow = flow
        self._n_min = n_min
        self._s_r = s_r
        flow.set_closure(True, n_min, s_r)
        self.initialize_output_fields()
        self._push()

    @property
    def min_porosity(self) -> float:
        """Porosity floor n_min."""
        return self._n_min

    @property
    def upper_layer_saturation(self) -> float:
        """Saturation S_r of the upper layer."""
        return self._s_r

    @property
    def free_water_volume(self) -> float:
        """Water volume at nodes without solid (m3): water that has left the skeleton."""
        at = self._grid.at_node
        return float(at["debris_flow__free_water_depth"].sum() * self._grid.dx * self._grid.dy)

    @property
    def air_volume(self) -> float:
        """Air volume in the upper layers (m3)."""
        return float(self._grid.at_node["debris_flow__air_depth"].sum() * self._grid.dx**2)

    def run_one_step(self, dt):
        """Refresh the node fields for the flow's current state; returns ``dt``.

        The closure itself is applied by the flow at every stage; nothing here
        depends on ``dt`` (it is checked and returned for the usual loop).
        """
        dt = float(dt)
        if not (dt >= 0.0 and np.isfinite(dt)):
            raise ValueError(f"dt must be a finite non-negative number, got {dt}")
        self._push()
        return dt

    def _push(self):
        nodes, at = self._flow.active_nodes, self._grid.at_node
        hs = np.asarray(at["debris_flow__solid_depth"][nodes], dtype=np.float64)
        hw = np.asarray(at["debris_flow__water_depth"][nodes], dtype=np.float64)
        _, alpha, _, ha = closure(hs, hw, True, self._n_min, self._s_r)
        wet = (hs > 0.0) | (hw > 0.0)
        at["debris_flow__saturated_fraction"][nodes] = np.where(wet, alpha, 0.0)
        at["debris_flow__air_depth"][nodes] = np.where(wet, ha, 0.0)
        at["debris_flow__free_water_depth"][nodes] = np.where(hs <= 0.0, hw, 0.0)
