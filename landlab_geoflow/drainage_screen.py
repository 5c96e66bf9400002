"""DrainageScreen: permeable bottom screens that drain the flowing mass through the bed.

Over a screen (node field ``drainage_screen__mask``, 1 = screen) the base of
the flow is drained (docs/drainage_screen.md, Drained base): the total basal
pore pressure is zero, so the basal excess pore pressure is minus the
hydrostatic one, ``dp_b = -rho_w g_n alpha h``, and friction acts on the full
total normal stress ``g_n h rho_bar``. Water leaves the flow through the screen
(docs/drainage_screen.md, Water outflow); every cubic metre removed from the
water particles is accounted for in :attr:`DrainageScreen.drained_water_volume` and, per node, in
``drainage_screen__drained_water_depth``.

Drainage law (documented choice; the paper gives none)
------------------------------------------------------
The outflow per unit bed area is the smaller of what the soil delivers to the
base and what the screen passes::

    q = min(q_soil, q_screen),   q_screen = open_area_ratio * screen_permeability

* ``q_soil`` under solid: Darcy's law at the base of the consolidation column,
  ``q_soil = (k / (rho_w g)) d(dp)/dx3 |_base = c_v / E_m * d(dp)/dx3 |_base``
  (k the soil's hydraulic conductivity, consistent with the column's c_v);
  without a PoreConsolidation column the steady drained column is assumed:
  ``d(dp)/dx3 = rho_w g_n``, i.e. ``q_soil = k g_n / g`` with k from the flow's
  terminal velocity by the drag-Darcy identity (docs/flow.md, Drag).
* ``q_screen`` is the screen's capacity under a unit hydraulic gradient
  (gravity drainage through the openings): its hydraulic conductivity
  ``screen_permeability`` (m/s) times its open-area ratio.
* Free water (no solid over the node) drains at ``q_screen``, or, if
  ``free_water_drain_time`` is given, at ``h_w / tau`` (``tau = 0``: at once).

A water particle over the screen loses ``dt q A_k`` with its bed area
``A_k = V_k / h_w,k``, never more than it holds.
"""

from __future__ import annotations

import math

import numpy as np
from landlab import Component

from .citation import CITATION
from .grid_transfer import nearest_nodes, particle_totals_at_nodes, volume_weighted_mean_at_nodes
from .node_parameters import NodeMap, checked_parameter

__all__ = ["DrainageScreen"]

MASK = "drainage_screen__mask"
DRAINED = "drainage_screen__drained_water_depth"


def _head_ratio(st):
    """``h / h_k`` per solid particle: the flow's height over the skeleton's (1 without
    free water; docs/free_water.md)."""
    hk = st["skeleton_height"]
    return np.divide(st["h"], hk, out=np.ones_like(hk), where=hk > 0.0)


class DrainageScreen(Component):
    """Drained base and water outflow over permeable screens.

    Parameters
    ----------
    grid : RasterModelGrid
        The flow's grid, with ``drainage_screen__mask`` (uint8, 1 = screen).
    flow : SPHTwoPhaseFlow
        The flow to drain.
    pore : PoreConsolidation or None
        The consolidation columns; their base is made drained over the screen.
        Without it the drained basal condition is imposed on the flow directly.
    screen_permeability : float, str or array_like
        Hydraulic conductivity of the screen (m/s, >= 0): its discharge per unit area
        under a unit hydraulic gradient. A number, a node field's name or one value
        per node (screens of several makes, clogged parts); read at the node nearest
        each particle.
    open_area_ratio : float
        Open fraction of the screen, in (0, 1].
    free_water_drain_time : float or None
        Time scale (s) over which free water (no solid) over the screen drains;
        None (default): at the screen's capacity; 0: at once.

    Examples
    --------
    Water held on a flat screen drains at the screen's capacity:

    >>> import numpy as np
    >>> from landlab import RasterModelGrid
    >>> from landlab_geoflow import SPHTwoPhaseFlow
    >>> g = RasterModelGrid((8, 8), xy_spacing=1.0)
    >>> g.set_looped_boundaries(True, True)
    >>> _ = g.add_zeros("topographic__elevation", at="node")
    >>> _ = g.add_full("debris_flow__release_water_thickness", 0.5, at="node")
    >>> _ = g.add_ones("drainage_screen__mask", at="node", dtype=np.uint8)
    >>> flow = SPHTwoPhaseFlow(g)
    >>> screen = DrainageScreen(g, flow=flow, screen_permeability=0.01)
    >>> v0 = flow.water_volume
    >>> for _ in range(10):
    ...     _ = flow.run_one_step(0.1)
    ...     _ = screen.run_one_step(0.1)
    >>> round(screen.drained_water_volume, 3)  # 64 m2 * 0.01 m/s * 1 s
    0.64
    >>> round(flow.water_volume + screen.drained_water_volume, 9), round(v0, 9)  # balance
    (32.0, 32.0)
    """

    _name = "DrainageScreen"
    _unit_agnostic = False
    _cite_as = CITATION
    _info = {
        MASK: dict(
            dtype=np.uint8,
            intent="in",
            optional=False,
            units="-",
            mapping="node",
            doc="Permeable drainage screen in the bed (1) or impermeable bed (0)",
        ),
        DRAINED: dict(
            dtype=float,
            intent="out",
            optional=False,
            units="m",
            mapping="node",
            doc="Cumulative depth of water drained through the screen (volume per area)",
        ),
    }

    def __init__(
        self,
        grid,
        flow=None,
        pore=None,
        screen_permeability=1e-2,
        open_area_ratio=1.0,
        free_water_drain_time=None,
    ):
        if flow is None:
            raise ValueError("flow: DrainageScreen needs the SPHTwoPhaseFlow it drains (flow=...)")
        if flow.grid is not grid:
            raise ValueError("flow: the flow runs on another grid")
        if pore is not None and getattr(pore, "flow", None) is not flow:
            raise ValueError("pore: the PoreConsolidation component belongs to another flow")
        k = checked_parameter(grid, "screen_permeability", screen_permeability,
                              lambda v: v >= 0.0, ">= 0 m/s")  # fmt: skip
        phi = float(open_area_ratio)
        if not (0.0 < phi <= 1.0):
            raise ValueError(f"open_area_ratio must be in (0, 1], got {open_area_ratio}")
        if free_water_drain_time is not None:
            tau = float(free_water_drain_time)
            if not (tau >= 0.0 and math.isfinite(tau)):
                raise ValueError(
                    f"free_water_drain_time must be >= 0 (s) or None, got {free_water_drain_time}"
                )
            free_water_drain_time = tau
        super().__init__(grid)
        if MASK not in grid.at_node:
            raise ValueError(f"{MASK}: the grid has no screen mask field")
        mask = np.asarray(grid.at_node[MASK])
        if not np.all((mask == 0) | (mask == 1)):
            raise ValueError(f"{MASK} must hold 0 or 1 only")
        self._flow = flow
        self._pore = pore
        self._k, self._phi = k, phi
        self._tau = free_water_drain_time
        self._drained = 0.0
        self.initialize_output_fields()
        self._grid.at_node[DRAINED].fill(0.0)
        self._apply_base()

    # ------------------------------------------------------------------ state
    @property
    def drained_water_volume(self) -> float:
        """Water volume drained through the screen since construction (m3)."""
        return self._drained

    @property
    def screen_capacity(self):
        """Discharge per unit area the screen passes (m/s): open ratio x permeability (a
        number, or one value per node where the permeability is a map)."""
        if isinstance(self._k, NodeMap):
            return self._phi * np.asarray(self._k.values, dtype=np.float64)
        return self._phi * self._k

    def _capacity_at(self, node):
        """The screen's capacity (m/s) at nodes ``node``."""
        if isinstance(self._k, NodeMap):
            return self._phi * np.asarray(self._k.values, dtype=np.float64)[node]
        return np.full(np.shape(node), self._phi * self._k)

    def on_screen(self, x, y):
        """Whether points lie over the screen (mask of the node whose cell holds them)."""
        g = self._grid
        nr, nc = g.shape
        c = np.clip(np.rint((np.asarray(x) - g.x_of_node[0]) / g.dx), 0, nc - 1).astype(np.int64)
        r = np.clip(np.rint((np.asarray(y) - g.y_of_node[0]) / g.dy), 0, nr - 1).astype(np.int64)
        return np.asarray(g.at_node[MASK]).reshape(nr, nc)[r, c] == 1

    # --------------------------------------------------------------- stepping
    def run_one_step(self, dt):
        """Drain water through the screen over ``dt`` (s) and update the drained base."""
        dt = float(dt)
        if not (dt >= 0.0 and np.isfinite(dt)):
            raise ValueError(f"dt must be a finite non-negative number, got {dt}")
        if dt > 0.0:
            self._drain(dt)
        self._apply_base()
        return dt

    def _soil_flux(self):
        """Outflow per unit area that the soil delivers at each solid particle (m/s)."""
        f = self._flow
        st = f.solid_state
        if self._pore is not None:
            grad = self._pore.basal_gradient
            cv = self._pore.consolidation_coefficient_at_particles
            q = cv / self._pore.oedometric_modulus * grad
        else:
            # Darcy through the skeleton to a drained base: gradient 1, or h / h_k under
            # ponded free water (its head drives the seepage, docs/free_water.md)
            q = (
                f.drag_permeability(st["skeleton_porosity"], st["terminal_velocity"])
                * st["g_n"]
                / f.gravity
                * _head_ratio(st)
            )
        return np.where(st["alpha"] * st["h"] > 0.0, np.maximum(q, 0.0), 0.0)

    def _drain(self, dt):
        f = self._flow
        g = self._grid
        w = f.water_particles
        if w.size == 0:
            return
        over = self.on_screen(w.x, w.y)
        if not over.any():
            return
        nr, nc = g.shape
        x0, y0 = g.x_of_node[0], g.y_of_node[0]
        xmax, ymax = x0 + (nc - 1) * g.dx, y0 + (nr - 1) * g.dy
        # flux per node: soil-limited under solid, screen-limited everywhere
        s = f.solid_particles
        solid_q = np.zeros(g.number_of_nodes)
        has_solid = np.zeros(g.number_of_nodes, dtype=bool)
        if s.size:
            sx, sy = np.clip(s.x, x0, xmax), np.clip(s.y, y0, ymax)
            vol = np.asarray(s.volume)
            qs = np.minimum(
                self._soil_flux(), self._capacity_at(nearest_nodes(self._grid, s.x, s.y))
            )
            solid_q = volume_weighted_mean_at_nodes(g, sx, sy, vol, qs, strict=False)
            has_solid = particle_totals_at_nodes(g, sx, sy, vol, strict=False) > 0.0
        node = nearest_nodes(g, w.x, w.y)
        area = np.where(w.height > 0.0, w.volume / np.where(w.height > 0, w.height, 1.0), 0.0)
        free = ~has_solid[node]
        q = np.where(free, self._capacity_at(node), solid_q[node])
        dv = dt * q * area
        if self._tau is not None:
            dv_free = w.volume if self._tau == 0.0 else w.volume * (1.0 - math.exp(-dt / self._tau))
            dv = np.where(free, dv_free, dv)
        dv = np.where(over, np.minimum(dv, w.volume), 0.0)
        if not np.any(dv > 0.0):
            return
        xw, yw = np.clip(w.x, x0, xmax), np.clip(w.y, y0, ymax)
        removed = f.remove_water(dv)
        self._drained += float(removed.sum())
        depth = particle_totals_at_nodes(g, xw, yw, removed, strict=False) / (g.dx * g.dy)
        g.at_node[DRAINED][:] += depth

    def _apply_base(self):
        """Drained base over the screen for the columns (or the flow directly)."""
        f = self._flow
        s = f.solid_particles
        if s.size == 0:
            return
        over = self.on_screen(s.x, s.y)
        if self._pore is not None:
            # drained base where the particles are now, imposed at once (the state the
            # flow's next step sees is exactly drained over the screen)
            self._pore.set_drained_base(over)
            self._pore.impose_drained_base()
            return
        st = f.solid_state
        base = np.where(over, -f.water_density * st["g_n"] * st["alpha"] * st["h"], 0.0)
        # the excess falls linearly over the skeleton (free water above it is hydrostatic)
        f.set_pore_pressure(base, np.where(over, 0.5 * base / _head_ratio(st), 0.0))
