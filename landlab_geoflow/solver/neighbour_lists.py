"""Neighbour (pair) lists of a step and the smoothing-length bounds they assume.

Each evaluation of the forces needs four pair lists: solid-solid, water-water,
water particles near each solid (``sw``) and its transpose (``ws``). The build
lists a pair ``(i, j)`` of the first three where ``r_ij < 2 max(l_i, l_j) + d_i +
d_j``, for the upper bound ``l_hi`` of each particle's next smoothing length, so
the height iteration may move ``l`` within ``[l_lo, l_hi]`` without a rebuild:

* ``l_hi = min(l_prev * skin, l_cap)`` with ``skin = _ELL_SKIN`` (1.1), or
  ``_ELL_SKIN_MAX`` (1.2) for particles whose length reached the bound recently;
* ``l_lo = max(l_prev / _ELL_SKIN_MAX, l_floor)``.

``d`` are displacement allowances: zero for velocity Verlet (fresh lists at every
evaluation), ``_MOVE_SAFETY |v| dt_bound + _MOVE_FLOOR l_0`` for the Runge-Kutta
schemes, whose stages reuse the step's lists. Once a stage's lengths are known,
:meth:`NeighbourLists.compact` keeps the pairs within ``2 max(l_i, l_j)`` (the
supports; about four in five of those built) and transposes ``sw`` into ``ws``:
every later pass of the stage runs over these. The search itself is the cell-list
kernel :func:`landlab_geoflow.kernels.neighbours.build_pairs`.

Examples
--------
>>> import numpy as np
>>> from landlab import RasterModelGrid
>>> from landlab_geoflow.particles import ParticleSet
>>> from landlab_geoflow.solver.domain import Domain
>>> from landlab_geoflow.solver.parameters import FlowParameters
>>> from landlab_geoflow.solver.state import TwoPhaseState
>>> from landlab_geoflow.solver.timings import Timings
>>> grid = RasterModelGrid((5, 5))
>>> _ = grid.add_zeros("topographic__elevation", at="node")
>>> params = FlowParameters(particle_spacing=1.0)
>>> x = np.array([1.0, 2.0, 3.5])
>>> z, one = np.zeros(3), np.ones(3)
>>> kw = dict(y=z + 2.0, vx=z, vy=z, volume=one, height=one, smoothing_length=one)
>>> st = TwoPhaseState(ParticleSet("solid", x=x, **kw), ParticleSet("water", x=x, **kw))
>>> nl = NeighbourLists(params, Domain(grid, params), st, Timings())
>>> start, index = nl.pairs(x, z + 2.0, one, x, z + 2.0, one, 2.0)
>>> start.tolist(), index.tolist()
([0, 2, 5, 7], [0, 1, 0, 1, 2, 1, 2])
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..kernels.neighbours import build_pairs, compact_pairs, transpose_pairs

__all__ = ["NeighbourLists", "StepLists"]


@dataclass
class StepLists:
    """The pair lists of a step and what they were built for.

    ``ss``, ``ww``, ``sw``: ``(start, index)`` pair lists, solid-solid, water-water and
    water near each solid (None for an empty phase); ``los``/``his``, ``low``/``hiw``:
    smoothing-length bounds of the solids and the water; ``ds``, ``dw``: displacement
    allowances; ``xs``, ``ys``, ``xw``, ``yw``: positions at the build; ``ell0``:
    lengths at the build; ``skins``: growth factors.
    """

    ss: tuple | None
    ww: tuple | None
    sw: tuple | None
    los: np.ndarray
    his: np.ndarray
    low: np.ndarray
    hiw: np.ndarray
    ds: np.ndarray
    dw: np.ndarray
    xs: np.ndarray
    ys: np.ndarray
    xw: np.ndarray
    yw: np.ndarray
    ell0: tuple
    skins: tuple


class NeighbourLists:
    """Builds and checks the pair lists of the solver (see the module docstring)."""

    _ELL_SKIN = 1.1  # growth of a smoothing length the lists of a step allow
    _ELL_SKIN_MAX = 1.2  # the bound after a length reached _ELL_SKIN (and the shrink bound)
    _MOVE_SAFETY = 1.25  # displacement allowance over |v| times the step's upper bound
    _MOVE_FLOOR = 0.05  # least displacement allowance, in initial smoothing lengths
    _ELL_CAP = 1e3  # largest smoothing length, in initial smoothing lengths
    _ELL_FLOOR = 0.25  # smallest smoothing length, in initial smoothing lengths

    def __init__(self, params, domain, state, timings):
        self.params = params
        self.domain = domain
        self.state = state
        self.timings = timings
        self.ell0 = params.smoothing_length0
        self.ell_cap = self._ELL_CAP * self.ell0
        self.ell_floor = self._ELL_FLOOR * self.ell0

    def pairs(self, tx, ty, tell, sx, sy, sell, rscale, tdel=None, sdel=None):
        """Pair list (targets -> sources) with cells sized for the typical smoothing length.

        Pairs within ``rscale * max(l_i, l_j) + d_i + d_j`` (``d``: displacement
        allowances, default none).
        """
        dom = self.domain
        kper = dom.kernel_periods
        tdel = np.zeros(tx.size) if tdel is None else tdel
        sdel = np.zeros(sx.size) if sdel is None else sdel
        ells = sell if sell.size else tell
        dels = sdel if sell.size else tdel

        def typical(a):  # the largest value unless a few particles are far above the rest
            return min(float(a.max()), 2.0 * float(a.mean())) if a.size else 0.0

        # cells of the largest reach unless a few particles (thin fronts) have much
        # longer smoothing lengths: those then scan more rings of cells
        rad = 0.5 * max(rscale * typical(ells) + 2.0 * typical(dels), 1e-12)  # half-reach cells
        # never more than a few cells per particle (bounding boxes can be large)
        if not (dom.perx and kper[1] > 0.0):
            allx = (tx.min(), tx.max(), sx.min(), sx.max()) if sx.size and tx.size else (0, 0)
            ally = (ty.min(), ty.max(), sy.min(), sy.max()) if sy.size and ty.size else (0, 0)
            span = max(max(allx) - min(allx), 1e-12) * max(max(ally) - min(ally), 1e-12)
            ncell_max = 4.0 * (tx.size + sx.size) + 1024.0
            if span / (rad * rad) > ncell_max:
                rad = math.sqrt(span / ncell_max)
        if dom.perx:
            ncx = max(1, int(dom.period_x // rad))
            cellx = dom.period_x / ncx
            xmin = dom.xmin
        else:
            lo = min(tx.min() if tx.size else 0.0, sx.min() if sx.size else 0.0)
            hi = max(tx.max() if tx.size else 0.0, sx.max() if sx.size else 0.0)
            xmin = lo - 1e-9 * rad
            ncx = int((hi - xmin) // rad) + 1
            cellx = rad
        if kper[1] > 0.0:
            ncy = max(1, int(kper[1] // rad))
            celly = kper[1] / ncy
            ymin = dom.ymin
        else:
            lo = min(ty.min() if ty.size else 0.0, sy.min() if sy.size else 0.0)
            hi = max(ty.max() if ty.size else 0.0, sy.max() if sy.size else 0.0)
            ymin = lo - 1e-9 * rad
            ncy = int((hi - ymin) // rad) + 1
            celly = rad
        with self.timings.tick("neighbours"):
            return build_pairs(
                tx, ty, tell, sx, sy, sell, xmin, ymin, cellx, celly, ncx, ncy,
                kper[0], kper[1], rscale, tdel, sdel,
            )  # fmt: skip

    def length_bounds(self, ell_prev, skin):
        """Bounds of the next smoothing length (the pair lists are built for the upper one)."""
        lo = np.maximum(ell_prev / self._ELL_SKIN_MAX, self.ell_floor)
        hi = np.maximum(np.minimum(ell_prev * skin, self.ell_cap), lo)
        return lo, hi

    def grown_past(self, ell, hi):
        """Particles whose smoothing length stopped at a list bound below the cap."""
        return (ell >= hi * (1.0 - 1e-12)) & (hi < self.ell_cap)

    def step_bound(self, states):
        """An upper estimate of the next step from the phases' own heights (s): the
        time-step criterion without the compression term."""
        p = self.params
        dt = p.max_time_step
        for ell, vx, vy, h in states:
            if ell.size:
                wave = np.sqrt(p.gravity * np.maximum(h, 0.0))
                sp = np.hypot(vx, vy)
                dt_i = np.minimum(ell / (wave + 1e-12), self.domain.grid.dx / (sp + 1e-12))
                dt = min(dt, float(p.cfl * np.min(dt_i)))
        return dt

    def build(self, xs, kys, ells0, xw, kyw, ellw0, vel, heights, skins=None) -> StepLists:
        """Pair lists for a whole step, with the smoothing-length bounds they assume.

        ``vel`` = (vsx, vsy, vwx, vwy) and ``heights`` = (hs, hw) size the
        displacement allowances; ``skins`` (per particle, default ``_ELL_SKIN``)
        the growth of the smoothing lengths.
        """
        st = self.state
        s, w = st.s, st.w
        if skins is None:
            mx, sk = self._ELL_SKIN_MAX, self._ELL_SKIN
            skins = (
                np.where(st.wide_s[st.sid], mx, sk) if s.size else np.zeros(0),
                np.where(st.wide_w[st.wid], mx, sk) if w.size else np.zeros(0),
            )
        los, his = self.length_bounds(ells0, skins[0])
        low, hiw = self.length_bounds(ellw0, skins[1])
        dt = self.step_bound(
            ((ells0, vel[0], vel[1], heights[0]), (ellw0, vel[2], vel[3], heights[1]))
        )
        if self.params.time_scheme == "verlet":  # lists of one evaluation: no allowance
            ds, dw = np.zeros(s.size), np.zeros(w.size)
        else:
            floor = self._MOVE_FLOOR * self.ell0
            ds = self._MOVE_SAFETY * dt * np.hypot(vel[0], vel[1]) + floor
            dw = self._MOVE_SAFETY * dt * np.hypot(vel[2], vel[3]) + floor
        ss = self.pairs(xs, kys, his, xs, kys, his, 2.0, ds, ds) if s.size else None
        ww = self.pairs(xw, kyw, hiw, xw, kyw, hiw, 2.0, dw, dw) if w.size else None
        sw = self.pairs(xs, kys, his, xw, kyw, hiw, 2.0, ds, dw) if s.size and w.size else None
        return StepLists(ss=ss, ww=ww, sw=sw, los=los, his=his, low=low, hiw=hiw,
                         ds=ds, dw=dw, xs=xs.copy(), ys=kys.copy(), xw=xw.copy(),
                         yw=kyw.copy(), ell0=(ells0, ellw0), skins=skins)  # fmt: skip

    def compact(self, lists: StepLists, xs, kys, ells, xw, kyw, ellw):
        """``(ss, ww, sw, ws)``: the pairs of ``lists`` within ``2 max(l_i, l_j)`` at the
        stage's positions and lengths, and ``ws`` the transpose of ``sw``.

        The lists are built for the lengths' upper bounds (and, for the Runge-Kutta
        schemes, with displacement allowances); the kernel sums of a stage need only
        the pairs within its supports, about four in five of the built ones.
        """
        per = self.domain.kernel_periods
        out = []
        with self.timings.tick("neighbours"):
            for pl, t, s in ((lists.ss, (xs, kys, ells), (xs, kys, ells)),
                             (lists.ww, (xw, kyw, ellw), (xw, kyw, ellw)),
                             (lists.sw, (xs, kys, ells), (xw, kyw, ellw))):  # fmt: skip
                out.append(None if pl is None else compact_pairs(*pl, *t, *s, 2.0, *per[:2]))
            sw = out[2]
            ws = None if sw is None else transpose_pairs(sw[0], sw[1], xw.size)
        return out[0], out[1], sw, ws

    def valid(self, lists: StepLists, xs, kys, xw, kyw) -> bool:
        """Every particle within its displacement allowance of where the lists were built."""
        for x, y, x0, y0, d0 in ((xs, kys, lists.xs, lists.ys, lists.ds),
                                 (xw, kyw, lists.xw, lists.yw, lists.dw)):  # fmt: skip
            if x.size and x.shape == x0.shape:
                if np.any(np.hypot(x - x0, y - y0) > d0):
                    return False
            elif x.size != x0.size:
                return False
        return True
