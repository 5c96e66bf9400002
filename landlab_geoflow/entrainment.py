"""Entrainment: the flow erodes an erodible bed layer, grows, and lowers the topography.

Erosion follows Hungr's growth-rate law (Hungr 1995; McDougall & Hungr 2005, as used
in the depth-integrated SPH models of Pastor et al. 2009): the bulk bed volume
eroded per unit bed area and time is

    e = E_s h |V|

with ``E_s`` the growth rate (1/m), ``h`` the flow's total height and ``|V|`` the
speed of the solid along the bed. A solid particle of solid volume ``V_s`` and
partial height ``h_s`` covers ``V_s / h_s`` of ground, so it asks for the bulk
volume ``r = E_s |V| V_s h / h_s dt`` per step. The requests are limited by what
the bed holds: scattered to the nodes with the bilinear (cloud-in-cell) weights,
each node grants at most its erodible depth ``d`` times the node's area, scaling
all requests at that node alike, and each particle receives the granted share of
its own request. The eroded bulk volume ``E`` of a node brings its solid
``(1 - n_b) E`` to the solid particles that eroded it and its pore water
``n_b S_b E`` (porosity ``n_b``, saturation ``S_b``; the air leaves) to the water
particles over that node, in proportion to their volume and weight there, or to a
new water particle at the node where none is. Entrained material joins at rest:
every particle keeps its momentum. ``topographic__elevation`` and the erodible
depth fall by ``E`` over the node's area, and the flow re-reads the bed around
the eroded nodes.

Every volume is tallied, so released + entrained = in the flow + outflow (+ drained)
+ deposited holds to round-off; :meth:`Entrainment.deposit` turns what the flow
holds at the end of an event into bed (the deposit raises the topography and the
erodible depth). Theory page: ``docs/entrainment.md``.

Examples
--------
>>> import numpy as np
>>> from landlab import RasterModelGrid
>>> from landlab_geoflow import SPHTwoPhaseFlow
>>> grid = RasterModelGrid((8, 12))
>>> z = grid.add_field("topographic__elevation", -0.3 * grid.x_of_node, at="node")
>>> soil = grid.add_full("soil__depth", 0.5, at="node")
>>> hs = grid.add_zeros("debris_flow__release_solid_thickness", at="node")
>>> hw = grid.add_zeros("debris_flow__release_water_thickness", at="node")
>>> block = (grid.x_of_node > 1) & (grid.x_of_node < 4) & (grid.y_of_node > 2) & (
...     grid.y_of_node < 5)
>>> hs[block], hw[block] = 0.6, 0.4
>>> flow = SPHTwoPhaseFlow(grid, basal_friction_angle=10.0)
>>> ent = Entrainment(grid, flow=flow, growth_rate=0.05, bed_porosity=0.4)
>>> for _ in range(5):
...     _ = flow.run_one_step(0.2), ent.run_one_step(0.2)
>>> b = ent.budget
>>> round(b["entrained_solid"], 4), round(b["entrained_water"], 4)
(0.1635, 0.109)
>>> round(b["solid_balance"], 12), round(b["water_balance"], 12)
(0.0, 0.0)
>>> eroded = float(np.sum(grid.at_node["debris_flow__erosion_depth"]))
>>> round(eroded, 4), round(b["entrained_bulk"], 4)  # node area 1 m2
(0.2725, 0.2725)
"""

from __future__ import annotations

import numpy as np
from landlab import Component, NodeStatus

from .bed_surface import looped_axes
from .citation import CITATION
from .flow import SPHTwoPhaseFlow
from .kernels.node_sampling import bilinear_at_points, scatter_bilinear
from .node_parameters import NodeMap, checked_parameter

__all__ = ["Entrainment"]

ERODIBLE_DEPTH = "soil__depth"


class Entrainment(Component):
    """Bed entrainment by Hungr's growth-rate law, with the bed lowered (module docstring).

    Parameters
    ----------
    grid : RasterModelGrid
        The flow's grid; ``topographic__elevation`` is lowered where the flow erodes.
    flow : SPHTwoPhaseFlow
        The flow that erodes and carries the entrained material.
    growth_rate : float, str, array_like or None
        ``E_s`` (1/m, >= 0): number, node field name or node array; None (default):
        no erosion.
    erodible_depth : float, str, array_like or None
        Depth of erodible bed (m, >= 0). A field name (None, the default: the field
        ``soil__depth``) is lowered in place; a number or an array is copied into
        ``soil__depth`` (which must not exist yet).
    bed_porosity : float, str or array_like
        ``n_b`` of the erodible bed, in [0, 1).
    bed_saturation : float, str or array_like
        ``S_b``, the fraction of the bed's pores filled with water, in [0, 1].

    Examples
    --------
    See the module docstring.
    """

    _name = "Entrainment"
    _unit_agnostic = False
    _cite_as = CITATION
    _info = {
        "topographic__elevation": dict(
            dtype=float,
            intent="inout",
            optional=False,
            units="m",
            mapping="node",
            doc="Land surface topographic elevation",
        ),
        ERODIBLE_DEPTH: dict(
            dtype=float,
            intent="inout",
            optional=True,
            units="m",
            mapping="node",
            doc="Depth of soil or weathered bedrock",
        ),
        "debris_flow__erosion_depth": dict(
            dtype=float,
            intent="out",
            optional=False,
            units="m",
            mapping="node",
            doc="Bed depth eroded by the debris flow since the start (bulk, vertical)",
        ),
        "debris_flow_deposit__thickness": dict(
            dtype=float,
            intent="out",
            optional=False,
            units="m",
            mapping="node",
            doc="Thickness of the deposit laid on the bed at the end of the event",
        ),
    }

    def __init__(
        self,
        grid,
        flow=None,
        growth_rate=None,
        erodible_depth=None,
        bed_porosity=0.3,
        bed_saturation=1.0,
    ):
        if flow is None or not isinstance(flow, SPHTwoPhaseFlow):
            raise ValueError("flow: Entrainment needs the SPHTwoPhaseFlow it erodes for")
        if flow.grid is not grid:
            raise ValueError("flow: the flow must run on the same grid")
        if flow.parameters.slope is not None:
            raise ValueError("flow: Entrainment needs a DEM bed (not bed_slope_angle)")
        if erodible_depth is None:
            erodible_depth = ERODIBLE_DEPTH
        if isinstance(erodible_depth, str) and erodible_depth not in grid.at_node:
            raise ValueError(f"erodible_depth: no node field named {erodible_depth!r} on the grid")
        super().__init__(grid)
        self._flow = flow
        growth_rate = 0.0 if growth_rate is None else growth_rate
        ok_es, ok_nb, ok_sb = (lambda v: v >= 0.0, lambda v: (v >= 0) & (v < 1),
                               lambda v: (v >= 0) & (v <= 1))  # fmt: skip
        self._es = checked_parameter(grid, "growth_rate", growth_rate, ok_es, ">= 0 1/m")
        self._nb = checked_parameter(grid, "bed_porosity", bed_porosity, ok_nb, "in [0, 1)")
        self._sb = checked_parameter(grid, "bed_saturation", bed_saturation, ok_sb, "in [0, 1]")
        depth = checked_parameter(grid, "erodible_depth", erodible_depth, lambda v: v >= 0.0,
                                  ">= 0 m")  # fmt: skip
        if not isinstance(depth, NodeMap):
            depth = NodeMap(np.full(grid.number_of_nodes, depth))  # copied into the field
        if depth.field is None:
            if ERODIBLE_DEPTH in grid.at_node:
                raise ValueError(
                    f"erodible_depth: the grid already has {ERODIBLE_DEPTH!r}; pass its name"
                )
            grid.add_field(ERODIBLE_DEPTH, depth.values.copy(), at="node", units="m")
            depth = NodeMap(field=ERODIBLE_DEPTH, grid=grid)
        self._depth_field = depth.field
        self.initialize_output_fields()
        self._released = (flow.solid_volume + flow.outflow_solid_volume,
                          flow.water_volume + flow.outflow_water_volume)  # fmt: skip
        self._entrained = np.zeros(3)  # solid, water, bulk (m3)
        self._deposited = np.zeros(2)  # solid, water (m3)
        self._pending = {}  # node -> entrained water too little for a particle (m3)
        self._new_water = 0

    @property
    def _depth(self):
        """The erodible depth field (looked up by name: a replaced field is followed)."""
        return self._grid.at_node[self._depth_field]

    # ---------------------------------------------------------------- public
    @property
    def flow(self):
        """The coupled :class:`SPHTwoPhaseFlow`."""
        return self._flow

    @property
    def entrained_solid_volume(self) -> float:
        """Solid volume entrained so far (m3)."""
        return float(self._entrained[0])

    @property
    def entrained_water_volume(self) -> float:
        """Water volume entrained so far (m3)."""
        return float(self._entrained[1])

    @property
    def deposited_solid_volume(self) -> float:
        """Solid volume laid on the bed by :meth:`deposit` (m3)."""
        return float(self._deposited[0])

    @property
    def deposited_water_volume(self) -> float:
        """Water volume laid on the bed by :meth:`deposit` (m3)."""
        return float(self._deposited[1])

    @property
    def new_water_particles(self) -> int:
        """Water particles created for pore water entrained where the flow had none."""
        return self._new_water

    @property
    def budget(self) -> dict:
        """Volumes (m3) per phase: ``released_*`` (when this component was built),
        ``entrained_*``, ``in_flow_*``, ``outflow_*``, ``deposited_*``, the
        ``entrained_bulk`` bed volume, ``pending_water`` (eroded pore water at nodes
        without water particles, less than 1 nm there: it joins the flow later), and
        ``*_balance`` = released + entrained - in flow - outflow - deposited (0 to
        round-off without drainage screens)."""
        f = self._flow
        out = {"entrained_bulk": float(self._entrained[2]),
               "pending_water": float(sum(self._pending.values()))}  # fmt: skip
        for k, (phase, vol, outflow) in enumerate((
            ("solid", f.solid_volume, f.outflow_solid_volume),
            ("water", f.water_volume, f.outflow_water_volume),
        )):  # fmt: skip
            r, e, d = self._released[k], float(self._entrained[k]), float(self._deposited[k])
            out.update({f"released_{phase}": r, f"entrained_{phase}": e,
                        f"in_flow_{phase}": vol, f"outflow_{phase}": outflow,
                        f"deposited_{phase}": d,
                        f"{phase}_balance": r + e - vol - outflow - d})  # fmt: skip
        return out

    def _values(self, v, window, shape):
        """Node values of a parameter over the window (2-D, of ``shape``)."""
        if isinstance(v, NodeMap):
            return np.asarray(v.values, dtype=np.float64).reshape(self._grid.shape)[window]
        return np.full(shape, float(v))

    def run_one_step(self, dt):
        """Erode over ``dt`` seconds at the flow's present state; returns ``dt``."""
        dt = float(dt)
        if not (dt >= 0.0 and np.isfinite(dt)):
            raise ValueError(f"dt must be a finite non-negative number, got {dt}")
        f, g = self._flow, self._grid
        s = f.solid_particles
        if dt == 0.0 or s.size == 0:
            return dt
        d = f.current_stage.s
        rows, cols = f.active_window
        perx, pery = looped_axes(g)  # a periodic axis: all of it, so that cells wrap
        rows = slice(0, g.shape[0]) if pery else rows
        cols = slice(0, g.shape[1]) if perx else cols
        win = (rows, cols)
        x0 = float(g.x_of_node[0]) + cols.start * g.dx
        y0 = float(g.y_of_node[0]) + rows.start * g.dy
        closed = np.ascontiguousarray(g.status_at_node.reshape(g.shape)[win] == NodeStatus.CLOSED)
        shape = closed.shape
        sx, sy = np.ascontiguousarray(s.x), np.ascontiguousarray(s.y)
        geo = (x0, y0, g.dx, g.dy, closed, perx, pery)
        if isinstance(self._es, NodeMap):
            es_nodes = np.ascontiguousarray(self._values(self._es, win, shape))
            es = bilinear_at_points(es_nodes, sx, sy, *geo)
        else:
            es = np.full(s.size, self._es)
        # the solid's speed along the bed after the step (the stage's bed, final velocities)
        slope_v = d.bx * s.vx + d.by * s.vy
        speed = np.sqrt(s.vx * s.vx + s.vy * s.vy + slope_v * slope_v)
        with np.errstate(divide="ignore", invalid="ignore"):
            req = np.where(d.hp > 0.0, es * speed * s.volume * d.h / d.hp * dt, 0.0)
        if not np.any(req > 0.0):
            return dt
        area = g.dx * g.dy
        depth = self._depth.reshape(g.shape)[win]
        asked = np.zeros(shape)
        scatter_bilinear(sx, sy, np.ascontiguousarray(req), *geo, asked)
        avail = np.maximum(depth, 0.0) * area
        emptied = asked > avail  # these nodes grant all they hold, the others all asked
        grant = np.where(emptied, avail / np.where(asked > 0.0, asked, 1.0), 1.0)
        bulk = np.where(emptied, avail, asked)  # bulk volume eroded at each node (m3)
        if not np.any(bulk > 0.0):
            return dt
        nb, sb = self._values(self._nb, win, shape), self._values(self._sb, win, shape)
        solid_share = np.ascontiguousarray(grant * (1.0 - nb))
        d_solid = req * bilinear_at_points(solid_share, sx, sy, *geo)
        water_at = nb * sb * bulk  # pore water of the eroded bed, per node (m3)
        d_water, new_water = self._share_water(water_at, geo, rows.start, cols.start)
        # the bed: lower the erodible depth and the topography by the eroded depth
        dz = bulk / area
        depth[:] = np.where(emptied, 0.0, depth - dz)
        g.at_node["topographic__elevation"].reshape(g.shape)[win] -= dz
        g.at_node["debris_flow__erosion_depth"].reshape(g.shape)[win] += dz
        jj, ii = np.nonzero(bulk > 0.0)
        f.update_bed(slice(rows.start + jj.min(), rows.start + jj.max() + 1),
                     slice(cols.start + ii.min(), cols.start + ii.max() + 1))  # fmt: skip
        self._entrained += (d_solid.sum(), d_water.sum() + new_water[2].sum(), bulk.sum())
        self._new_water += new_water[0].size
        f.add_material(solid_volume=d_solid, water_volume=d_water, new_water=new_water)
        return dt

    #: Entrained water (m per node area) below which no new particle is made: it waits
    #: at its node (``pending_water``) until more joins it or a water particle comes.
    MIN_NEW_WATER = 1e-9

    def _share_water(self, water_at, geo, r0, c0):
        """Each node's entrained water (with the water pending there) to the water
        particles over it (by volume and weight), or to a new water particle at the node
        where none is; less than :attr:`MIN_NEW_WATER` there waits (``_pending``)."""
        f, g = self._flow, self._grid
        nc = g.shape[1]
        nr_w, nc_w = water_at.shape
        for node in list(self._pending):  # pending water of the window's nodes joins
            r, c = divmod(node, nc)
            if r0 <= r < r0 + nr_w and c0 <= c < c0 + nc_w:
                water_at[r - r0, c - c0] += self._pending.pop(node)
        w = f.water_particles
        held = np.zeros(water_at.shape)
        wx, wy = np.ascontiguousarray(w.x), np.ascontiguousarray(w.y)
        if w.size:
            scatter_bilinear(wx, wy, np.ascontiguousarray(w.volume), *geo, held)
        per_volume = np.where(held > 0.0, water_at / np.where(held > 0.0, held, 1.0), 0.0)
        d_water = np.zeros(w.size)
        if w.size:
            d_water = w.volume * bilinear_at_points(np.ascontiguousarray(per_volume), wx, wy, *geo)
        alone = (water_at > 0.0) & (held <= 0.0)
        big = alone & (water_at >= self.MIN_NEW_WATER * g.dx * g.dy)
        for jj, ii in zip(*np.nonzero(alone & ~big), strict=True):
            self._pending[int((r0 + jj) * nc + c0 + ii)] = float(water_at[jj, ii])
        jj, ii = np.nonzero(big)
        x0, y0, dx, dy = geo[:4]
        new = (x0 + ii * dx, y0 + jj * dy, water_at[jj, ii])
        return d_water, new

    def deposit(self):
        """End of the event: what the flow holds becomes bed.

        The flow's solid and water depths at the nodes (``debris_flow__solid_depth``
        + ``debris_flow__water_depth``, exact node totals of the particles) raise
        ``topographic__elevation`` and the erodible depth and are written to
        ``debris_flow_deposit__thickness``; the particles leave the flow (tallied as
        deposited) and the flow re-reads the bed. Returns the deposited
        ``(solid, water)`` volumes (m3).
        """
        f, g = self._flow, self._grid
        thick = g.at_node["debris_flow__solid_depth"] + g.at_node["debris_flow__water_depth"]
        thick = np.where(g.status_at_node == NodeStatus.CLOSED, 0.0, thick)
        g.at_node["debris_flow_deposit__thickness"][:] = thick
        g.at_node["topographic__elevation"][:] += thick
        self._depth[:] += thick
        taken = f.take_all_particles()
        self._deposited += taken
        f.update_bed()
        return taken
