"""Stage evaluation: heights, closure and explicit accelerations of both phases at one state.

:meth:`StageEvaluator.evaluate` takes positions, velocities and the previous
heights and smoothing lengths of both phases and returns a :class:`Stage`: per phase
(:class:`PhaseStage`) the SPH partial height ``h_p`` with its smoothing length
``l = kappa (m / h_p)^(1/2)`` and grad-h factor (one Newton iteration per
evaluation), the other phase's height at the particle, the closure (porosity
``n``, saturated fraction ``alpha``, total and saturated heights), the bed data,
and the explicit accelerations: the SPH pressure terms of the momentum equations
(:func:`~landlab_geoflow.kernels.forces.momentum_sum`, with mirror-ghost wall
forces), the bed's constraint and curvature terms, and the solid's Voellmy
turbulent term. Basal Coulomb friction, drag and Manning resistance are not in
these accelerations: the interphase room integrates them exactly.

Examples
--------
>>> import numpy as np
>>> from landlab import RasterModelGrid
>>> from landlab_geoflow import SPHTwoPhaseFlow
>>> grid = RasterModelGrid((8, 8))
>>> _ = grid.add_zeros("topographic__elevation", at="node")
>>> hs = grid.add_zeros("debris_flow__release_solid_thickness", at="node")
>>> hs[(grid.x_of_node > 2) & (grid.x_of_node < 5)] = 1.0
>>> flow = SPHTwoPhaseFlow(grid)
>>> stage = flow.current_stage  # the 1 m block is two particles wide: edges spread
>>> stage.w is None, round(float(stage.s.hp.max()), 3), float(stage.s.n.max())
(True, 0.728, 0.0)
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..kernels.basal import voellmy_acceleration
from ..kernels.boundaries import wall_kernel_fraction
from ..kernels.closure import closure, densities
from ..kernels.coverage import coverage_distance
from ..kernels.forces import momentum_sum, pressure_coefficients, terrain_acceleration
from ..kernels.free_water import pore_drag_heights
from ..kernels.sph_sums import cross_height, height_newton, shepard
from .materials import Materials, MaterialValues
from .neighbour_lists import StepLists

__all__ = ["BED_KEYS", "PhaseStage", "Stage", "StageEvaluator", "closure_report"]

BED_KEYS = ("bx", "by", "bxx", "bxy", "byy", "g_n", "sf")


@dataclass
class PhaseStage:
    """One phase at one stage (arrays of one value per particle).

    ``hp`` partial height (m), ``ell`` smoothing length (m), ``om`` grad-h factor,
    ``hcross`` the other phase's partial height at the particle (m), ``n`` porosity,
    ``alpha`` saturated fraction, ``h`` total height (m), ``ha`` saturated height (m),
    ``ax``, ``ay`` explicit accelerations (m/s2), ``speed3`` speed along the bed (m/s),
    ``umax`` largest normal approach speed of a neighbour (m/s), ``pairs`` the phase's
    own pair list, and the bed: gradient ``bx``, ``by``, curvature ``bxx``, ``bxy``,
    ``byy``, normal gravity ``g_n`` (m/s2) and slope factor ``sf``; ``mat`` the
    resistance and drag parameters at the particles (:class:`MaterialValues`).
    """

    hp: np.ndarray
    ell: np.ndarray
    om: np.ndarray
    hcross: np.ndarray
    n: np.ndarray
    alpha: np.ndarray
    h: np.ndarray
    ha: np.ndarray
    ax: np.ndarray
    ay: np.ndarray
    speed3: np.ndarray
    umax: np.ndarray
    pairs: tuple
    bx: np.ndarray
    by: np.ndarray
    bxx: np.ndarray
    bxy: np.ndarray
    byy: np.ndarray
    g_n: np.ndarray
    sf: np.ndarray
    mat: MaterialValues = None

    def bed(self) -> dict:
        """The bed data as keyword arguments."""
        return {k: getattr(self, k) for k in BED_KEYS}


def closure_report(c, params, s_r) -> dict:
    """Closure and bed data of phase stage ``c`` (copies; empty arrays for None):
    ``n``, ``alpha``, ``h``, ``hs``, ``hw``, ``g_n``, ``slope_factor`` and the densities
    ``rho_1``, ``rho_2``, ``rho_bar``, ``rho_prime``, and the drag's ``terminal_velocity``
    there; and the skeleton's ``skeleton_height``, ``skeleton_porosity``,
    ``skeleton_rho_1`` and ``free_water_height``: ``h``, ``n``, ``rho_1`` and 0, except
    where the water exceeds the pore volume at ``max_porosity`` (free water,
    docs/free_water.md): there ``h_s / (1 - n_max)``, ``n_max``, the saturated density at
    ``n_max`` and the water beyond the pores."""
    keys = ("n", "alpha", "h", "hs", "hw", "g_n", "slope_factor", "rho_1", "rho_2",
            "rho_bar", "rho_prime", "terminal_velocity", "skeleton_height",
            "skeleton_porosity", "skeleton_rho_1", "free_water_height")  # fmt: skip
    if c is None:
        e = np.zeros(0)
        return {k: e.copy() for k in keys}
    rs, rw = params.solid_density, params.water_density
    rho1, rho2, rhob, rhop = densities(c.n, c.alpha, rs, rw, s_r)
    n_max = params.max_porosity
    if n_max < 1.0:
        _, _, hf = pore_drag_heights(c.hp, c.hcross, n_max)
        free = hf > 0.0
        hk = np.where(free, c.hp / (1.0 - n_max), c.h)
        nk = np.where(free, n_max, c.n)
        rho1k = np.where(free, (1.0 - n_max) * rs + n_max * rw, rho1)
    else:  # no free water: the skeleton is the mixture
        hf, hk, nk, rho1k = np.zeros(c.h.shape[0]), c.h.copy(), c.n.copy(), rho1.copy()
    return dict(n=c.n.copy(), alpha=c.alpha.copy(), h=c.h.copy(), hs=c.hp.copy(),
                hw=c.hcross.copy(), g_n=c.g_n.copy(), slope_factor=c.sf.copy(), rho_1=rho1,
                rho_2=rho2, rho_bar=rhob, rho_prime=rhop,
                terminal_velocity=c.mat.vt.copy(), skeleton_height=hk,
                skeleton_porosity=nk, skeleton_rho_1=rho1k,
                free_water_height=hf)  # fmt: skip


@dataclass
class Stage:
    """Both phases at one stage: ``s`` and ``w`` (None for an empty phase), the
    cross-phase pair lists ``sw`` and ``ws``, the step's lists and the wall sums
    ``walls = (gamma_s, wall_s, gamma_w, wall_w)``."""

    s: PhaseStage | None
    w: PhaseStage | None
    sw: tuple | None
    ws: tuple | None
    lists: StepLists
    walls: tuple

    def phase(self, key) -> PhaseStage | None:
        """The phase ``key`` ("s" or "w")."""
        return self.s if key == "s" else self.w

    def accelerations(self, key, n):
        """``(ax, ay)`` of phase ``key`` (zeros of length ``n`` for an empty phase)."""
        d = self.phase(key)
        if d is None:
            return np.zeros(n), np.zeros(n)
        return d.ax, d.ay


class StageEvaluator:
    """Evaluates a :class:`Stage` (see the module docstring)."""

    _NEWTON_TOL = 1e-6  # relative tolerance of the height / smoothing-length iteration
    # Newton iterations per stage for the height / smoothing-length pair; each stage
    # starts from the previous one's values, so one iteration tracks the solution
    _NEWTON_ITERATIONS = 1
    # the "stretched" smoothing-length law (2-D): beyond _STRETCH_ONSET seeding areas a
    # particle's smoothing length grows like its area to the power _STRETCH_EXPONENT (the
    # 1-D law), so that particles stretched in one direction keep their neighbours
    _STRETCH_ONSET = 1.5
    _STRETCH_EXPONENT = 1.0
    # the "covering" law (2-D): a particle's smoothing length is at least this many
    # coverage distances (kernels.coverage), so that its support spans the gap to the
    # nearest neighbours along its most stretched axis
    _COVER_KAPPA = 1.0
    # ... reached gradually: a floor rises by at most this factor per evaluation (below the
    # 1.1 growth bound of velocity Verlet's lists, built at every evaluation, so that there a
    # jump of the coverage distance, e.g. a neighbour crossing from one quadrant to the
    # next, never forces new lists; the Runge-Kutta stages share the step's lists, and a
    # floor still rising at the second stage may reach their bound and force new ones)
    _COVER_GROWTH = 1.05
    # ... among particles of at least this fraction of their set's mass-weighted mean mass
    # (sum m^2 / sum m, which specks barely move); lighter ones, such as the new water
    # particles of entrainment, keep the isotropic law and are not counted as neighbours:
    # a bound spanning the gap to the set's next particles would sum a speck's height and
    # drag over heavy neighbours metres away, and a speck between two columns would
    # shorten their coverage distances
    _COVER_MIN_MASS = 0.01

    def __init__(self, params, domain, state, lists, timings):
        self.params = params
        self.domain = domain
        self.state = state
        self.lists = lists
        self.timings = timings
        self.materials = Materials(params, domain)

    def _law(self):
        """``(a0, s0, gam)`` of the smoothing-length law (``gam = 0``: isotropic)."""
        prm = self.params
        if prm.smoothing_length_law == "stretched" and self.domain.dim == 2:
            return prm.particle_spacing**2, self._STRETCH_ONSET, self._STRETCH_EXPONENT
        return 1.0, 1.0, 0.0

    def _floors(self, lists, xs, kys, ells0, xw, kyw, ellw0):
        """The covering law's lower bounds of the smoothing lengths (None for the other
        laws, for 1-D and for an empty phase): ``_COVER_KAPPA`` coverage distances
        (:func:`~landlab_geoflow.kernels.coverage.coverage_distance`, from the lists'
        pairs), rising by at most a factor ``_COVER_GROWTH`` per evaluation. Particles
        lighter than ``_COVER_MIN_MASS`` times their set's mass-weighted mean mass take no
        part: no bound, and no one's neighbour in the coverage distances."""
        if self.params.smoothing_length_law != "covering" or self.domain.dim != 2:
            return None, None
        dom, st = self.domain, self.state
        per = dom.kernel_periods
        out = []
        with self.timings.tick("summation"):
            for pairs, x, ky, ell0, p in ((lists.ss, xs, kys, ells0, st.s),
                                          (lists.ww, xw, kyw, ellw0, st.w)):  # fmt: skip
                if pairs is None:
                    out.append(None)
                    continue
                m = dom.sph_mass(p)
                counts = m >= self._COVER_MIN_MASS * (m @ m) / m.sum()
                d = coverage_distance(*pairs, x, ky, per[0], per[1], counts)
                out.append(np.minimum(self._COVER_KAPPA * d, self._COVER_GROWTH * ell0))
        return out[0], out[1]

    def _bounds(self, lists, floors):
        """``(los, his, low, hiw)``: the lists' length bounds, the lower ones raised to
        the covering law's ``floors`` (never above the upper bounds)."""
        los, his, low, hiw = lists.los, lists.his, lists.low, lists.hiw
        if floors[0] is not None:
            los = np.maximum(los, np.minimum(floors[0], his))
        if floors[1] is not None:
            low = np.maximum(low, np.minimum(floors[1], hiw))
        return los, his, low, hiw

    def _heights(self, p, x, y, h_prev, lo, hi, pairs, gamma, aghost):
        dom = self.domain
        with self.timings.tick("summation"):
            h, ell, om = height_newton(
                pairs[0], pairs[1], x, y, dom.sph_mass(p), h_prev, dom.kappa_eff, lo, hi,
                dom.kernel_periods[0], dom.kernel_periods[1], self._NEWTON_ITERATIONS,
                self._NEWTON_TOL, dom.kernel_periods[2], gamma, aghost, *self._law(),
            )  # fmt: skip
        return h, ell, om

    def _wall_sums(self, x, y, ky, ell):
        dom, g = self.domain, self.domain.grid
        return wall_kernel_fraction(
            x, y if dom.dim == 1 else ky, ell, dom.x0, dom.y0, g.dx, g.dy, dom.closed,
            dom.wall_dist, dom.dim,
        )  # fmt: skip

    def evaluate(self, xs, ys, vsx, vsy, xw, yw, vwx, vwy, hs0, ells0, hw0, ellw0,
                 lists=None, fixed=None, walls=None, reuse=None,
                 velocity_changed=False) -> Stage:  # fmt: skip
        """All explicit accelerations and per-particle data at one stage.

        ``lists`` are the pair lists of the step's first stage (Verlet lists with a
        skin); they are reused while no particle has moved more than the skin allows,
        else rebuilt. ``fixed`` (the grad-h factors of both phases) keeps the given
        heights and smoothing lengths instead of iterating them (a refresh after a
        change of closure, pore pressure or velocity at fixed positions); ``reuse``
        (a previous :class:`Stage` at the same positions and lengths) supplies the
        cross heights and, unless ``velocity_changed``, the bed data.
        """
        st, dom, prm, nl = self.state, self.domain, self.params, self.lists
        s, w = st.s, st.w
        data = {}
        e = np.zeros(0)
        per = dom.kernel_periods
        kys, kyw = dom.ky(ys), dom.ky(yw)
        vel, hts = (vsx, vsy, vwx, vwy), (hs0, hw0)
        if lists is not None and not nl.valid(lists, xs, kys, xw, kyw):
            lists = None
        if lists is None:
            lists = nl.build(xs, kys, ells0, xw, kyw, ellw0, vel, hts)
        ss, ww = lists.ss, lists.ww
        los, his, low, hiw = lists.los, lists.his, lists.low, lists.hiw
        gam_s, gam_w = np.ones(s.size), np.ones(w.size)
        wall_s = wall_w = None
        if walls is not None:  # a refresh at fixed state: the wall sums of that state
            gam_s, wall_s, gam_w, wall_w = walls
        elif prm.wall_correction and dom.closed.any():
            if s.size:
                gam_s, *wall_s = self._wall_sums(xs, ys, kys, ells0)
            if w.size:
                gam_w, *wall_w = self._wall_sums(xw, yw, kyw, ellw0)
        ag_s = wall_s[2] if wall_s is not None else np.zeros(s.size)
        ag_w = wall_w[2] if wall_w is not None else np.zeros(w.size)
        if fixed is not None:
            hs, ells, oms = (hs0, ells0, fixed[0]) if s.size else (e, e, e)
            hw, ellw, omw = (hw0, ellw0, fixed[1]) if w.size else (e, e, e)
        else:
            floors = self._floors(lists, xs, kys, ells0, xw, kyw, ellw0)
            los, his, low, hiw = self._bounds(lists, floors)
            for attempt in range(2):
                hs, ells, oms = (
                    self._heights(s, xs, kys, hs0, los, his, ss, gam_s, ag_s)
                    if s.size
                    else (e, e, e)
                )
                hw, ellw, omw = (
                    self._heights(w, xw, kyw, hw0, low, hiw, ww, gam_w, ag_w)
                    if w.size
                    else (e, e, e)
                )
                mx = nl._ELL_SKIN_MAX
                grow_s = nl.grown_past(ells, his) & (lists.skins[0] < mx)
                grow_w = nl.grown_past(ellw, hiw) & (lists.skins[1] < mx)
                if attempt or not (grow_s.any() or grow_w.any()):
                    break
                # a length reached the lists' bound: lists for the step's bound, here;
                # these particles keep the wider bound for a while
                st.wide_s[st.sid[grow_s]] = True
                st.wide_w[st.wid[grow_w]] = True
                skins = (np.where(grow_s, mx, lists.skins[0]),
                         np.where(grow_w, mx, lists.skins[1]))  # fmt: skip
                lists = nl.build(xs, kys, lists.ell0[0], xw, kyw, lists.ell0[1], vel, hts, skins)
                ss, ww = lists.ss, lists.ww
                los, his, low, hiw = self._bounds(lists, floors)
        if reuse is not None:  # same positions and lengths: the same pairs and cross heights
            ss, ww, sw, ws = (reuse.s.pairs if s.size else None,
                              reuse.w.pairs if w.size else None, reuse.sw, reuse.ws)  # fmt: skip
            hw_at_s = reuse.s.hcross if s.size else e
            hs_at_w = reuse.w.hcross if w.size else e
        else:  # the pairs within the supports at this stage's lengths
            ss, ww, sw, ws = self.lists.compact(lists, xs, kys, ells, xw, kyw, ellw)
            hw_at_s, hs_at_w = np.zeros(s.size), np.zeros(w.size)
            if s.size and w.size:
                with self.timings.tick("summation"):
                    hw_at_s = cross_height(
                        sw[0], sw[1], xs, kys, ells, xw, kyw, dom.sph_mass(w), ellw, *per
                    )
                    hs_at_w = cross_height(
                        ws[0], ws[1], xw, kyw, ellw, xs, kys, dom.sph_mass(s), ells, *per
                    )
            # kernel truncation at walls: over the open part of the support
            hw_at_s, hs_at_w = hw_at_s / gam_s, hs_at_w / gam_w
        mode = st.closure
        tl, nmin, sr = mode.two_layer, mode.min_porosity, mode.upper_layer_saturation
        for key, p, x, y, ky, vx, vy, hp, ell, om, hc, pairs_cross, wall in (
            ("s", s, xs, ys, kys, vsx, vsy, hs, ells, oms, hw_at_s, sw, wall_s),
            ("w", w, xw, yw, kyw, vwx, vwy, hw, ellw, omw, hs_at_w, ws, wall_w),
        ):
            if p.size == 0:
                data[key] = None
                continue
            if key == "s":
                n, alpha, h, ha = closure(hp, hc, tl, nmin, sr)
                dpm = st.dp_mean
            else:
                n, alpha, h, ha = closure(hc, hp, tl, nmin, sr)
                if s.size and np.any(st.dp_mean != 0.0):
                    vals = np.ascontiguousarray(st.dp_mean[:, None])
                    dpm = shepard(
                        pairs_cross[0], pairs_cross[1], xw, kyw, ellw, xs, kys,
                        dom.sph_mass(s), hs, ells, vals, *per,
                    )[0][:, 0]  # fmt: skip
                else:
                    dpm = np.zeros(p.size)
            if reuse is not None and not velocity_changed:
                bed = reuse.phase(key).bed()
            else:
                bed = dom.bed_at(x, y, vx, vy)
            pc, fc = pressure_coefficients(
                key == "s", n, alpha, h, bed["g_n"], dpm, prm.solid_density, prm.water_density,
                sr,
            )  # fmt: skip
            c = np.sqrt(np.maximum(bed["g_n"] * h, 0.0))
            st_, ix = ss if key == "s" else ww
            t_force = time.perf_counter()
            fx, fy, umax = momentum_sum(
                st_, ix, x, ky, vx, vy, dom.sph_mass(p), hp, ell, om, pc, fc, n,
                -1.0 if key == "s" else 1.0, c, prm.artificial_viscosity, *per,
            )  # fmt: skip
            if wall is not None:  # wall cells as mirror ghosts: their pressure force
                coef = np.where(hp > 0.0, 2.0 * pc / (om * np.where(hp > 0.0, hp, 1.0)), 0.0)
                fx = fx - coef * wall[0]
                fy = fy - coef * wall[1]
            if dom.bed is None:
                ax = fx + prm.gravity * math.sin(prm.slope)
                ay = fy
            else:
                ax, ay = terrain_acceleration(
                    fx, fy, bed["bx"], bed["by"], bed["bxx"], bed["bxy"], bed["byy"], vx, vy,
                    prm.gravity,
                )  # fmt: skip
            self.timings.add("forces", time.perf_counter() - t_force)
            speed3 = np.sqrt(vx * vx + vy * vy + (bed["bx"] * vx + bed["by"] * vy) ** 2)
            mat = self.materials.at(x, y)
            if key == "s" and mat.xi is not None:
                _, _, rhob, _ = densities(n, alpha, prm.solid_density, prm.water_density, sr)
                tx, ty = voellmy_acceleration(
                    vx, vy, speed3, rhob, mat.xi, prm.gravity, bed["sf"], prm.solid_density, hp,
                )  # fmt: skip
                ax = ax + tx
                ay = ay + ty
            data[key] = PhaseStage(hp=hp, ell=ell, om=om, hcross=hc, n=n, alpha=alpha, h=h,
                                   ha=ha, ax=ax, ay=ay, speed3=speed3, umax=umax,
                                   pairs=(st_, ix), mat=mat, **bed)  # fmt: skip
        return Stage(s=data["s"], w=data["w"], sw=sw, ws=ws, lists=lists,
                     walls=(gam_s, wall_s, gam_w, wall_w))  # fmt: skip
