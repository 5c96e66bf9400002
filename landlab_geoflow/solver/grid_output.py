"""Particles to node fields: the flow's depths, velocities, pressures and running maxima.

Per phase, one cloud-in-cell pass gives the node totals of volume ``V``, momentum
``V v`` and ``V p_b`` (basal pore pressure); the node fields are then::

    h_s = V_s / A,  h_w = V_w / A               (A = dx dy)
    n, alpha, h = closure(h_s, h_w)             (the flow's closure mode)
    v = (V_s v_s) / V_s where solid, else (V_w v_w) / V_w
    p_b = (V_s p_s) / V_s ...,  p = rho_w g_n alpha h (+ excess basal pore pressure)
    impact pressure = rho_bar |v|^2

over the *active nodes*: the nodes of the cells that hold a particle, united with
those of the previous update, so nodes the flow has left are reset; every other node
holds no flow. Running maxima and the arrival time (first time ``h >= arrival_depth``)
are updated at the same nodes. The cost is that of the particles, not of the area they
span. :attr:`GridOutput.active_nodes` are the nodes of every update since
:meth:`GridOutput.begin` (the flow's step) and of those between :meth:`GridOutput.end` of the
step before and it; the *active window* is the node block
around the particles' bounding box (with a margin of ``_WINDOW_MARGIN`` nodes) united
with the previous one.

Examples
--------
>>> from landlab import RasterModelGrid
>>> from landlab_geoflow import SPHTwoPhaseFlow
>>> grid = RasterModelGrid((20, 20))
>>> _ = grid.add_zeros("topographic__elevation", at="node")
>>> hs = grid.add_zeros("debris_flow__release_solid_thickness", at="node")
>>> x, y = grid.x_of_node, grid.y_of_node
>>> hs[(x > 8) & (x < 12) & (y > 8) & (y < 12)] = 1.0  # 9 particles of 1 m3
>>> flow = SPHTwoPhaseFlow(grid)
>>> _ = flow.run_one_step(0.1)
>>> rows, cols = flow.active_window  # the nodes around the spreading block, 3 more
>>> (rows.start, rows.stop, cols.start, cols.stop)
(5, 16, 5, 16)
>>> flow.active_nodes.size  # the first step holds the initial update's nodes: all
400
>>> _ = flow.run_one_step(0.1)
>>> nodes = flow.active_nodes  # the corners of the cells with a particle, now and before
>>> nodes.size, float(flow.node_totals("solid", 1.0).sum())
(25, 9.0)
>>> float(flow.window_totals("solid", 1.0).sum())
9.0
"""

from __future__ import annotations

import math

import numpy as np

from ..grid_transfer import TransferError
from ..kernels.closure import closure, densities
from ..kernels.sph_sums import point_interpolate
from ..kernels.transfer import gather_to_nodes, scatter_columns_to_slots

__all__ = ["OUTPUT_FIELDS", "GridOutput", "sample_points"]


def _out(units, doc):
    return dict(dtype=float, intent="out", optional=False, units=units, mapping="node", doc=doc)


# the node fields this room writes (the flow's ``_info`` outputs)
OUTPUT_FIELDS = {
    "debris_flow__depth": _out("m", "Total vertical flow depth (solid, water and air)"),
    "debris_flow__solid_depth": _out("m", "Vertical partial depth of the solid phase"),
    "debris_flow__water_depth": _out("m", "Vertical partial depth of the water phase"),
    "debris_flow__x_velocity": _out("m/s", "Flow velocity in x (solid where present)"),
    "debris_flow__y_velocity": _out("m/s", "Flow velocity in y (solid where present)"),
    "debris_flow__speed": _out("m/s", "Horizontal flow speed (solid where present)"),
    "debris_flow__porosity": _out("-", "Depth-averaged porosity of the flowing mixture"),
    "debris_flow__basal_pore_pressure": _out("Pa", "Total pore pressure at the flow base"),
    "debris_flow__maximum_depth": _out("m", "Running maximum of debris_flow__depth"),
    "debris_flow__maximum_speed": _out("m/s", "Running maximum of debris_flow__speed"),
    "debris_flow__maximum_impact_pressure": _out(
        "Pa", "Running maximum of bulk density times speed squared"
    ),
    "debris_flow__arrival_time": _out(
        "s", "First time the depth exceeded the arrival threshold (NaN: never)"
    ),
}


def sample_points(p, x, y, domain, lists):
    """SPH height and Shepard-mean velocity of particle set ``p`` at points ``(x, y)``
    (m; zero where no particle reaches): ``(height, vx, vy)``."""
    x = np.ascontiguousarray(np.atleast_1d(x), dtype=np.float64)
    y = np.ascontiguousarray(np.atleast_1d(y), dtype=np.float64)
    if x.shape != y.shape or x.ndim != 1:
        raise ValueError("x and y must be 1-D and of the same shape")
    if p.size == 0 or x.size == 0:
        z = np.zeros(x.size)
        return z, z.copy(), z.copy()
    ky, kpy = domain.ky(y), domain.ky(p.y)
    st, ix = lists.pairs(x, ky, np.zeros(x.size), p.x, kpy, p.smoothing_length, 2.0)
    vals = np.ascontiguousarray(np.column_stack((p.vx, p.vy)))
    h, mean = point_interpolate(
        st, ix, x, ky, p.x, kpy, domain.sph_mass(p), p.height, p.smoothing_length, vals,
        *domain.kernel_periods,
    )  # fmt: skip
    return h, mean[:, 0].copy(), mean[:, 1].copy()


def _frozen(a):
    """``a`` made read-only (None stays None)."""
    if a is not None:
        a.flags.writeable = False
    return a


class GridOutput:
    """Writes the flow's node fields from its particles (see the module docstring)."""

    _WINDOW_MARGIN = 3  # nodes around the particles' bounding box in the active window

    def __init__(self, grid, params, domain, state):
        self.grid = grid
        self.params = params
        self.domain = domain
        self.state = state
        self._box = None
        self._win = (0, 0, 0, 0)
        self._fp = None  # nodes of the cells with a particle at the last update
        self._since = None  # nodes of the updates since begin(), and of those before it
        self._after = None  # nodes of the updates since end() (between steps)
        self._stepping = False
        self._slot = None  # scratch: node -> column of the totals (-1: none)

    def _bbox(self):
        """Node-index box (r0, r1, c0, c1) around all particles, with a margin."""
        g, dom, st = self.grid, self.domain, self.state
        nr, nc = g.shape
        xs = [p.x for p in (st.s, st.w) if p.size]
        if not xs:
            return None
        ys = [p.y for p in (st.s, st.w) if p.size]
        xmin = min(float(a.min()) for a in xs)
        xmax = max(float(a.max()) for a in xs)
        ymin = min(float(a.min()) for a in ys)
        ymax = max(float(a.max()) for a in ys)
        m = self._WINDOW_MARGIN
        c0 = max(int(math.floor((xmin - dom.x0) / g.dx)) - m, 0)
        c1 = min(int(math.floor((xmax - dom.x0) / g.dx)) + m + 2, nc)
        r0 = max(int(math.floor((ymin - dom.y0) / g.dy)) - m, 0)
        r1 = min(int(math.floor((ymax - dom.y0) / g.dy)) + m + 2, nr)
        if dom.perx:
            c0, c1 = 0, nc
        if dom.pery:
            r0, r1 = 0, nr
        return r0, r1, c0, c1

    def begin(self):
        """Start a step: :attr:`active_nodes` are the nodes of the updates from here on,
        and of those since :meth:`end` (between steps, such as a drainage screen's)."""
        after = self.__dict__.get("_after", getattr(self, "_since", None))  # (older pickles)
        self._since = _frozen(after)
        self._after = None
        self._stepping = True

    def end(self):
        """End a step: updates from here on count for this step and the next."""
        self._stepping = False

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_slot"] = None  # scratch, one entry per node: made again when needed
        return state

    @property
    def active_nodes(self):
        """Flat indices (distinct, read-only) of the nodes whose fields may have
        changed since :meth:`begin`, and in the updates between the step before and it;
        every other node kept its values."""
        since = getattr(self, "_since", None)
        return _frozen(np.zeros(0, dtype=np.int64)) if since is None else since

    def _positions(self, p):
        """Positions of particle set ``p`` for the node transfer: particles in the outer
        half cells (inside the domain, beyond the node span) and across a periodic seam
        go to the edge nodes, so totals stay exact."""
        g, dom = self.grid, self.domain
        nr, nc = g.shape
        x = np.clip(p.x, dom.x0, dom.x0 + (nc - 1) * g.dx)
        y = np.clip(p.y, dom.y0, dom.y0 + (nr - 1) * g.dy)
        return np.ascontiguousarray(x), np.ascontiguousarray(y)

    def _gather(self, cols, initial):
        """Nodes and totals of this update: the per-particle columns ``cols`` (solid,
        water) at the nodes they reach, and at the last update's (totals zero); every
        node with ``initial``. Returns ``(nodes, totals)``, totals ``(2k, m)``."""
        g, dom, st = self.grid, self.domain, self.state
        n_nodes = g.number_of_nodes
        slot = self._scratch()
        prev = getattr(self, "_fp", None)
        if prev is None:  # nodes that may hold flow: the last window (none: none)
            prev = self._window_nodes()
        if initial:
            prev = np.arange(n_nodes)
        pos = [self._positions(p) for p in (st.s, st.w)]
        x = np.concatenate([pos[0][0], pos[1][0]])
        y = np.concatenate([pos[0][1], pos[1][1]])
        q = np.ascontiguousarray(np.concatenate(cols))
        nodes, n_now, tot, lost = gather_to_nodes(x, y, q, st.s.size, dom.x0, dom.y0, g.dx,
                                                  g.dy, dom.closed, prev, slot)  # fmt: skip
        if lost:
            raise TransferError(f"{lost} particle(s) lie outside the grid or among closed nodes")
        nodes = _frozen(nodes)
        self._fp = nodes[:n_now]
        since = getattr(self, "_since", None)
        if since is None:
            self._since = nodes
        elif since.size < n_nodes:  # (all nodes: the first step after the initial update)
            self._since = _frozen(np.union1d(since, nodes))
        if not getattr(self, "_stepping", False):
            after = getattr(self, "_after", None)
            self._after = nodes if after is None else _frozen(np.union1d(after, nodes))
        return nodes, tot

    def _scratch(self):
        """The node -> column map of the totals (allocated once; all -1 between uses)."""
        if getattr(self, "_slot", None) is None:
            self._slot = np.full(self.grid.number_of_nodes, -1, dtype=np.int64)
        return self._slot

    def node_totals(self, phase: str, q):
        """Node totals at :attr:`active_nodes` of a per-particle quantity ``q`` (``(n,)``
        or scalar: shape ``(m,)``; ``(n, k)``: shape ``(k, m)``), as in
        :meth:`window_totals`."""
        return self._totals(phase, q, self.active_nodes)

    def _totals(self, phase, q, nodes):
        dom, g = self.domain, self.grid
        p = self.state.s if phase == "solid" else self.state.w
        q = np.asarray(q, dtype=np.float64)
        k = q.shape[1] if q.ndim == 2 else 1
        out = np.zeros((k, nodes.size))
        if p.size and nodes.size:
            x, y = self._positions(p)
            qc = np.ascontiguousarray(np.broadcast_to(q.reshape(-1, k) if q.ndim else q,
                                                      (p.size, k)))  # fmt: skip
            slot = self._scratch()
            slot[nodes] = np.arange(nodes.size)
            try:
                lost = scatter_columns_to_slots(x, y, qc, dom.x0, dom.y0, g.dx, g.dy,
                                                dom.closed, slot, out)  # fmt: skip
            finally:
                slot[nodes] = -1
            if lost:
                raise TransferError(
                    f"{lost} particle(s) lie outside the grid, among closed nodes or off "
                    "the nodes asked for"
                )
        return out if q.ndim == 2 else out[0]

    @property
    def active_window(self):
        """``(row_slice, col_slice)`` of the node block the last update covered."""
        r0, r1, c0, c1 = self._win
        return slice(r0, r1), slice(c0, c1)

    def window_totals(self, phase: str, q):
        """Node totals (2-D, over :attr:`active_window`) of a per-particle quantity ``q``
        (``(n,)`` or scalar: one 2-D array; ``(n, k)``: shape ``(k, rows, cols)``)."""
        rs, cs = self.active_window
        shape = (rs.stop - rs.start, cs.stop - cs.start)
        out = self._totals(phase, q, self._window_nodes())
        return out.reshape(out.shape[:-1] + shape)

    def _window_nodes(self):
        """Flat indices of the nodes of :attr:`active_window`."""
        rs, cs = self.active_window
        nc = self.grid.shape[1]
        return (np.arange(rs.start, rs.stop)[:, None] * nc + np.arange(cs.start, cs.stop)).ravel()

    def window_view(self, name: str):
        """Writable 2-D view of node field ``name`` over :attr:`active_window`."""
        rs, cs = self.active_window
        return self.grid.at_node[name].reshape(self.grid.shape)[rs, cs]

    def push(self, stage, time, initial=False):
        """Update every node field from the particles and ``stage`` at ``time`` (s)."""
        g, prm, st = self.grid, self.params, self.state
        nr, nc = g.shape
        box = self._bbox()
        prev = self._box
        if box is None and prev is None:
            win = (0, nr, 0, nc) if initial else (0, 0, 0, 0)
        elif box is None:
            win = prev
        elif prev is None:
            win = box if not initial else (0, nr, 0, nc)
        else:  # union with the previous box: nodes the flow has left are reset
            win = (min(box[0], prev[0]), max(box[1], prev[1]),
                   min(box[2], prev[2]), max(box[3], prev[3]))  # fmt: skip
        self._box = box
        self._win = win
        area = g.dx * g.dy
        mode = st.closure
        # per phase, in one pass: volume, momentum (x, y) and basal pore pressure totals
        cols = []
        for key, p in (("s", st.s), ("w", st.w)):
            p_part = 0.0
            if p.size:
                c = stage.phase(key)
                p_part = prm.water_density * c.g_n * c.alpha * c.h
                if key == "s":
                    p_part = p_part + st.dp_b
            v = p.volume
            cols.append(np.column_stack((v, v * p.vx, v * p.vy, v * p_part)) if p.size
                        else np.zeros((0, 4)))  # fmt: skip
        nodes, both = self._gather(cols, initial)
        tot = {"s": both[:4], "w": both[4:]}
        vs, vw = tot["s"][0], tot["w"][0]
        hs, hw = vs / area, vw / area
        n, alpha, h, _ = closure(hs, hw, mode.two_layer, mode.min_porosity,
                                 mode.upper_layer_saturation)  # fmt: skip
        at = g.at_node
        at["debris_flow__solid_depth"][nodes] = hs
        at["debris_flow__water_depth"][nodes] = hw
        at["debris_flow__depth"][nodes] = h
        at["debris_flow__porosity"][nodes] = np.where(h > 0.0, n, 0.0)
        # volume-weighted means of the solid where present, else of the water
        only_w = (vs <= 0) & (vw > 0)
        ux, uy, pb = np.zeros(hs.shape), np.zeros(hs.shape), np.zeros(hs.shape)
        for out, c in ((ux, 1), (uy, 2), (pb, 3)):
            np.divide(tot["s"][c], vs, out=out, where=vs > 0)
            out[only_w] = tot["w"][c][only_w] / vw[only_w]
        at["debris_flow__x_velocity"][nodes] = ux
        at["debris_flow__y_velocity"][nodes] = uy
        speed = np.sqrt(ux * ux + uy * uy)
        at["debris_flow__speed"][nodes] = speed
        at["debris_flow__basal_pore_pressure"][nodes] = pb
        _, _, rhob, _ = densities(n, alpha, prm.solid_density, prm.water_density,
                                  mode.upper_layer_saturation)  # fmt: skip
        rhob = np.where(hs > 0, rhob, prm.water_density)
        for name, val in (("debris_flow__maximum_depth", h),
                          ("debris_flow__maximum_speed", speed),
                          ("debris_flow__maximum_impact_pressure", rhob * speed**2)):  # fmt: skip
            v = at[name]
            v[nodes] = np.maximum(v[nodes], val)
        arr = at["debris_flow__arrival_time"]
        a = arr[nodes]
        new = np.isnan(a) & (h >= prm.arrival_depth)
        a[new] = 0.0 if initial else time
        arr[nodes] = a
