"""PoreConsolidation: the "FD" of SPH-FD, one consolidation column per solid particle.

A 1-D finite-difference column along the bed normal follows every solid
particle of an :class:`~landlab_geoflow.flow.SPHTwoPhaseFlow` and carries the
excess pore pressure of its saturated layer (paper eqs 5, 32, 38; theory:
docs/pore_consolidation.md). After each step the basal value (which weakens
Coulomb friction) and the depth average (which enters the pressure terms) are
handed to the flow. The
numerics are the pure kernels of :mod:`landlab_geoflow.kernels.consolidation`.
"""

from __future__ import annotations

import math

import numpy as np
from landlab import Component

from .citation import CITATION
from .flow import SPHTwoPhaseFlow
from .grid_transfer import nearest_nodes
from .kernels.consolidation import (
    basal_gradient,
    ftcs_step,
    implicit_step,
    initial_profile,
    source_increments,
    trapezoidal_mean,
)
from .node_parameters import NodeMap, checked_parameter

__all__ = ["PoreConsolidation"]

_SCHEMES = {"implicit": 1, "trbdf2": 1, "backward_euler": 0, "ftcs": -1}
_FTCS_R_MAX = 0.45  # explicit sub-steps n_sub = ceil(dt / (0.45 dz^2 / c_v)) (docs: Scheme)
_DRY = 1e-9  # columns with alpha h below this (m) are dry and carry no pressure


def _node(units, doc, intent="out"):
    return dict(dtype=float, intent=intent, optional=False, units=units, mapping="node", doc=doc)


class PoreConsolidation(Component):
    """Excess pore-pressure columns attached to the solid particles of a flow.

    Each solid particle carries ``n_levels`` nodes on ``zeta = x3/(alpha h)`` in
    [0, 1] (bed to water table). Per step ``dt`` the column solves
    (docs/pore_consolidation.md, Equation)::

        dp/dt|_zeta = g_n dh/dt [(1 - alpha) rho_2 + alpha rho'_1 (1 - zeta)]
                      + c_v / (alpha h)^2 d2p/dzeta2 - E_m / (1 - n) dn/dt

    with ``dh/dt`` and ``dn/dt`` from the particle's closure values between
    successive calls (the porosity term is integrated exactly,
    ``E_m ln[(1-n_new)/(1-n_old)]``, and is inactive while the two-layer
    closure holds ``n`` at its floor), ``p = 0`` at the water table,
    ``dp/dzeta = 0`` on an impermeable base and ``p = -rho_w g_n alpha h``
    (zero total pore pressure) on a drained base (:meth:`set_drained_base`).

    Parameters
    ----------
    grid : RasterModelGrid
        The flow's grid.
    flow : SPHTwoPhaseFlow
        The flow whose solid particles carry the columns (required).
    oedometric_modulus : float
        E_m (Pa), positive.
    consolidation_coefficient : float, optional
        c_v (m2/s), >= 0 (0 freezes diffusion; the source terms still act).
    permeability : float, optional
        Hydraulic conductivity k (m/s), positive: ``c_v = k E_m / (rho_w g)``.
        With neither ``consolidation_coefficient`` nor ``permeability``, k comes
        per particle from the flow's terminal velocity by the drag-Darcy
        identity ``k = n^(m+1) rho_w V_T / ((1-n)(rho_s-rho_w))`` (docs/flow.md, Drag).
    n_levels : int
        Nodes per column (>= 3).
    initial_pore_pressure_ratio : float, str or array
        r_u0 in [0, 1]: the initial excess pressure is ``r_u0`` times the
        effective overburden, ``r_u0 g_n h [(1-alpha) rho_2 + alpha rho'_1 (1-zeta)]``
        (0 hydrostatic, 1 fully liquefied; docs/pore_consolidation.md, Initial
        condition). A node field name or an array of node values gives r_u0 at
        the node nearest each particle.
    scheme : {"implicit", "backward_euler", "ftcs"}
        "implicit" (default): TR-BDF2, second order and L-stable, one
        tridiagonal pair of solves per column and call; "backward_euler";
        "ftcs": the paper's explicit scheme, sub-cycled to ``r <= 0.45``.
    porosity_term : bool
        Include the porosity source ``-E_m/(1-n) dn/dt``. Default False: with
        ``E_m = 1e7`` Pa it turns porosity changes of 1e-6 (SPH re-summation
        noise) into 10 Pa, and the explicit flow-column coupling through it is
        unstable at SPH time steps (it acts as a horizontal consolidation with
        diffusivity ~ k E_m / (rho_w g); see the theory page). True switches it
        on (verified alone, case V4 d, docs/pore_consolidation.md).

    Notes
    -----
    Outputs at nodes (solid-volume-weighted means, 0 where there is no solid):
    basal excess pore pressure, the pore-pressure ratio (total basal pore
    pressure over basal total normal stress ``g_n h rho_bar``) and the basal
    Peclet number ``Pe = h V_T / c_v``, the consolidation time ``h^2 / c_v``
    over the phase-separation time ``h / V_T``: ``Pe << 1`` means pore pressure
    dissipates faster than the phases separate (the paper's sentence on its
    Fig. 10b reads the other way round; docs/pore_consolidation.md, Boundary
    conditions). The flow itself writes
    ``debris_flow__basal_pore_pressure`` at every sub-step; this component
    rewrites it where there is solid, with the pressures just computed. Theory,
    choices and verification: ``docs/pore_consolidation.md``.

    Examples
    --------
    A saturated layer at rest, fully liquefied at the start, dissipates:

    >>> import numpy as np
    >>> from landlab import RasterModelGrid
    >>> from landlab_geoflow import SPHTwoPhaseFlow
    >>> grid = RasterModelGrid((6, 6), xy_spacing=1.0)
    >>> grid.set_looped_boundaries(True, True)
    >>> _ = grid.add_zeros("topographic__elevation", at="node")
    >>> _ = grid.add_full("debris_flow__release_solid_thickness", 0.6, at="node")
    >>> _ = grid.add_full("debris_flow__release_water_thickness", 0.4, at="node")
    >>> flow = SPHTwoPhaseFlow(grid, terminal_velocity=1e-6)  # locked phases
    >>> pore = PoreConsolidation(grid, flow=flow, consolidation_coefficient=0.1,
    ...                          initial_pore_pressure_ratio=1.0)
    >>> p0 = pore.basal_excess.copy()
    >>> r_u = grid.at_node["debris_flow__pore_pressure_ratio"]
    >>> round(float(r_u.min()), 6), round(float(r_u.max()), 6)
    (1.0, 1.0)
    >>> for _ in range(20):
    ...     _ = flow.run_one_step(0.05)
    ...     _ = pore.run_one_step(0.05)
    >>> ratio = pore.basal_excess / p0  # T_v = 0.1: analytic 0.64318
    >>> round(float(ratio.min()), 3), round(float(ratio.max()), 3)
    (0.644, 0.644)
    """

    _name = "PoreConsolidation"
    _unit_agnostic = False
    _cite_as = CITATION
    _info = {
        "debris_flow__basal_pore_pressure": _node("Pa", "Total pore pressure at the flow base"),
        "debris_flow__basal_excess_pore_pressure": _node(
            "Pa", "Excess (over hydrostatic) pore pressure at the flow base"
        ),
        "debris_flow__pore_pressure_ratio": _node(
            "-", "Basal pore pressure over basal total normal stress of the flow"
        ),
        "debris_flow__peclet_number": _node(
            "-", "Basal Peclet number h V_T / c_v (consolidation over phase-separation time)"
        ),
    }

    def __init__(
        self,
        grid,
        flow=None,
        oedometric_modulus=1e7,
        consolidation_coefficient=None,
        permeability=None,
        n_levels=21,
        initial_pore_pressure_ratio=0.0,
        scheme="implicit",
        porosity_term=False,
    ):
        if flow is None or not isinstance(flow, SPHTwoPhaseFlow):
            raise ValueError("flow: PoreConsolidation needs the SPHTwoPhaseFlow it couples to")
        if flow.grid is not grid:
            raise ValueError("flow: the flow must run on the same grid")
        super().__init__(grid)
        self._flow = flow
        self._em = _number("oedometric_modulus", oedometric_modulus)
        if not self._em > 0.0:
            raise ValueError(f"oedometric_modulus must be positive, got {oedometric_modulus!r}")
        if consolidation_coefficient is not None and permeability is not None:
            raise ValueError(
                "consolidation_coefficient and permeability: give one of them, not both"
            )
        rho_w, g = flow.water_density, flow.gravity
        if consolidation_coefficient is not None:
            cv = _number("consolidation_coefficient", consolidation_coefficient)
            if not cv >= 0.0:
                raise ValueError(f"consolidation_coefficient must be >= 0, got {cv!r}")
            self._cv_const, self._source = cv, "consolidation_coefficient"
        elif permeability is not None:
            k = _number("permeability", permeability)
            if not k > 0.0:
                raise ValueError(f"permeability must be positive, got {permeability!r}")
            self._cv_const, self._source = k * self._em / (rho_w * g), "permeability"
        else:
            self._cv_const, self._source = None, "terminal_velocity"
        if isinstance(n_levels, bool) or not isinstance(n_levels, (int, np.integer)):
            raise ValueError(f"n_levels must be an integer >= 3, got {n_levels!r}")
        if n_levels < 3:
            raise ValueError(f"n_levels must be >= 3, got {n_levels}")
        self._nz = int(n_levels)
        if scheme not in _SCHEMES:
            raise ValueError(f"scheme must be one of {sorted(_SCHEMES)}, got {scheme!r}")
        self._scheme = scheme
        self._ru0 = self._parse_ratio(initial_pore_pressure_ratio)
        self._porosity_term = bool(porosity_term)

        n0 = int(flow.solid_particles.ids.max()) + 1 if flow.solid_particles.size else 0
        self._store_p = np.zeros((n0, self._nz))
        self._store_h = np.zeros(n0)
        self._store_n = np.zeros(n0)
        self._store_drained = np.zeros(n0, dtype=bool)
        self._store_init = np.zeros(n0, dtype=bool)
        self._ids = np.zeros(0, dtype=np.int64)  # ids of the rows of the working arrays
        self._p = np.zeros((0, self._nz))
        self._h_old = np.zeros(0)
        self._n_old = np.zeros(0)
        self._drained = np.zeros(0, dtype=bool)
        self._cv = np.zeros(0)
        self._pe = np.zeros(0)
        self.initialize_output_fields()
        st = self._columns(flow.solid_state)
        self._sync(st)
        self._update_coefficients(st)
        self._push(st)

    # ----------------------------------------------------------------- set-up
    def _parse_ratio(self, value):
        v = checked_parameter(self._grid, "initial_pore_pressure_ratio", value,
                              lambda r: (r >= 0.0) & (r <= 1.0), "in [0, 1]")  # fmt: skip
        if not isinstance(v, NodeMap):
            return np.full(self._grid.number_of_nodes, v)
        return np.asarray(v.values, dtype=np.float64).copy()

    def _sync(self, st):
        """Re-order the working arrays to the flow's current solid particles (by id)."""
        s = self._flow.solid_particles
        ids = np.asarray(s.ids, dtype=np.int64)
        if ids.shape == self._ids.shape and np.array_equal(ids, self._ids):
            return
        if self._ids.size:  # scatter the working rows back to the store
            self._store_p[self._ids] = self._p
            self._store_h[self._ids] = self._h_old
            self._store_n[self._ids] = self._n_old
            self._store_drained[self._ids] = self._drained
        if ids.size and ids.max() >= self._store_p.shape[0]:  # particles created later
            grow = int(ids.max()) + 1 - self._store_p.shape[0]
            self._store_p = np.vstack((self._store_p, np.zeros((grow, self._nz))))
            self._store_h = np.concatenate((self._store_h, np.zeros(grow)))
            self._store_n = np.concatenate((self._store_n, np.zeros(grow)))
            self._store_drained = np.concatenate((self._store_drained, np.zeros(grow, bool)))
            self._store_init = np.concatenate((self._store_init, np.zeros(grow, bool)))
        new = ~self._store_init[ids]
        if new.any():  # initial profile, docs/pore_consolidation.md, Initial condition
            sel = np.flatnonzero(new)
            ru = self._ru0[nearest_nodes(self._grid, np.asarray(s.x)[sel], np.asarray(s.y)[sel])]
            alpha, h = st["alpha"][sel], st["h"][sel]
            wet = alpha * h > _DRY
            scale = np.where(wet, ru * st["g_n"][sel] * h, 0.0)
            prof = initial_profile(
                np.ascontiguousarray(scale),
                np.ascontiguousarray(alpha * (st["rho_1"][sel] - self._flow.water_density)),
                np.ascontiguousarray((1.0 - alpha) * st["rho_2"][sel]),
                self._nz,
            )
            gid = ids[sel]
            self._store_p[gid] = prof
            self._store_h[gid] = h
            self._store_n[gid] = st["n"][sel]
            self._store_drained[gid] = False
            self._store_init[gid] = True
        self._ids = ids.copy()
        self._p = np.ascontiguousarray(self._store_p[ids])
        self._h_old = self._store_h[ids]
        self._n_old = self._store_n[ids]
        self._drained = self._store_drained[ids]

    def _update_coefficients(self, st):
        m = self._ids.size
        if self._cv_const is not None:
            self._cv = np.full(m, self._cv_const)
        else:
            f = self._flow
            k = f.drag_permeability(st["n"], st["terminal_velocity"])
            self._cv = k * self._em / (f.water_density * f.gravity)
        with np.errstate(divide="ignore", invalid="ignore"):
            pe = st["h"] * st["terminal_velocity"] / self._cv
        self._pe = np.where(self._cv > 0.0, pe, np.inf)

    # ---------------------------------------------------------------- public
    @property
    def flow(self):
        """The coupled :class:`SPHTwoPhaseFlow`."""
        return self._flow

    @property
    def n_levels(self) -> int:
        """Nodes per column."""
        return self._nz

    @property
    def scheme(self) -> str:
        """Time-stepping scheme ("implicit" = TR-BDF2, "backward_euler" or "ftcs")."""
        return self._scheme

    @property
    def oedometric_modulus(self) -> float:
        """E_m (Pa)."""
        return self._em

    @property
    def coefficient_source(self) -> str:
        """Where c_v comes from: "consolidation_coefficient", "permeability" or
        "terminal_velocity" (drag-Darcy identity, per particle)."""
        return self._source

    @property
    def column_profiles(self):
        """Excess pore pressure (Pa), shape (n_solid, n_levels), node 0 at the bed (copy)."""
        return self._p.copy()

    @property
    def basal_excess(self):
        """Basal excess pore pressure per current solid particle (Pa, copy)."""
        return self._p[:, 0].copy()

    @property
    def mean_excess(self):
        """Depth-averaged (trapezoidal) excess pore pressure per solid particle (Pa)."""
        if self._p.shape[0] == 0:
            return np.zeros(0)
        return trapezoidal_mean(self._p)

    @property
    def column_height(self):
        """Saturated-layer thickness alpha h per solid particle (m)."""
        st = self._columns(self._flow.solid_state)
        return st["alpha"] * st["h"]

    @property
    def basal_gradient(self):
        """d(excess p)/d x3 at the base (Pa/m) per solid particle, positive when the
        pressure increases upward (water then drains downward through a drained base);
        second-order one-sided on drained bases, exactly 0 on impermeable ones."""
        if self._p.shape[0] == 0:
            return np.zeros(0)
        return basal_gradient(self._p, np.ascontiguousarray(self.column_height), self._drained)

    @property
    def consolidation_coefficient_at_particles(self):
        """c_v per solid particle (m2/s, copy)."""
        return self._cv.copy()

    @property
    def peclet_number(self):
        """Basal Peclet number h V_T / c_v per solid particle (inf where c_v = 0)."""
        return self._pe.copy()

    @property
    def drained_base(self):
        """Drained-base flag per current solid particle (copy)."""
        return self._drained.copy()

    def set_drained_base(self, mask):
        """Mark which solid particles (current order) sit on a drained base.

        ``mask`` is boolean, one value per current solid particle; it is stored by
        particle id and applies from the next :meth:`run_one_step` until set
        again. A drained base holds ``p_b = -rho_w g_n alpha h`` (zero total pore
        pressure, docs/drainage_screen.md, Drained base); the others are impermeable.
        """
        self._sync(self._columns(self._flow.solid_state))
        m = np.asarray(mask)
        if m.shape != (self._ids.size,):
            raise ValueError(f"mask needs one value per solid particle ({self._ids.size})")
        self._drained = m.astype(bool).copy()
        if self._ids.size:
            self._store_drained[self._ids] = self._drained

    def impose_drained_base(self):
        """Re-impose the drained basal value on the drained columns for the flow's
        current state (after a sink such as a screen changed the flow without a step).

        Only the basal node of drained columns changes (to ``-rho_w g_n alpha h``); the
        flow and the node fields are updated.
        """
        st = self._columns(self._flow.solid_state)
        self._sync(st)
        if self._ids.size == 0 or not self._drained.any():
            return
        base = -self._flow.water_density * st["g_n"] * st["alpha"] * st["h_total"]
        self._p[self._drained, 0] = base[self._drained]
        self._push(st)

    @staticmethod
    def _columns(st) -> dict:
        """The solid state as the columns see it: where free water lies over the
        skeleton (docs/free_water.md) a column spans the skeleton only (``h``, ``n`` and
        ``rho_1`` of the skeleton at its loosest packing), and the free water's head is
        hydrostatic, not loading; ``h_total`` keeps the flow's height."""
        col = dict(st)
        col["h_total"] = st["h"]
        col["h"], col["n"] = st["skeleton_height"], st["skeleton_porosity"]
        col["rho_1"] = st["skeleton_rho_1"]
        return col

    # -------------------------------------------------------------- stepping
    def run_one_step(self, dt):
        """Advance the columns by ``dt`` (s), after ``flow.run_one_step(dt)``; returns dt."""
        dt = float(dt)
        if not (dt >= 0.0 and np.isfinite(dt)):
            raise ValueError(f"dt must be a finite non-negative number, got {dt}")
        f = self._flow
        st = self._columns(f.solid_state)
        self._sync(st)
        if self._ids.size == 0:
            self._push(st)
            return dt
        self._update_coefficients(st)
        alpha, h, gn = st["alpha"], st["h"], st["g_n"]
        height = alpha * h
        wet = height > _DRY
        dz = 1.0 / (self._nz - 1)
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(wet, self._cv * dt / (height * dz) ** 2, 0.0)
        floor = f.closure.porosity_floor  # porosity term off at the floor (-1: never)
        a, b = source_increments(
            self._h_old, h, self._n_old, st["n"], alpha, st["rho_2"],
            st["rho_1"] - f.water_density, gn, self._em if self._porosity_term else 0.0, floor,
        )  # fmt: skip
        base = -f.water_density * gn * (alpha * st["h_total"])  # drained: no pore pressure
        if _SCHEMES[self._scheme] < 0:
            ftcs_step(self._p, r, a, b, self._drained, base, _FTCS_R_MAX)
        else:
            implicit_step(self._p, r, a, b, self._drained, base, _SCHEMES[self._scheme])
        self._p[~wet] = 0.0
        # a drained base has zero total pressure, also under a (nearly) dry column
        dry_drained = self._drained & ~wet
        self._p[dry_drained, 0] = base[dry_drained]
        self._h_old = h.copy()
        self._n_old = st["n"].copy()
        self._push(st)
        return dt

    def _push(self, st):
        """Hand the pressures to the flow and write the node fields."""
        f = self._flow
        at = self._grid.at_node
        names = ("debris_flow__basal_excess_pore_pressure", "debris_flow__pore_pressure_ratio",
                 "debris_flow__peclet_number")  # fmt: skip
        if self._ids.size == 0:  # no solid: nothing where the flow's last updates were
            for name in names:
                at[name][f.active_nodes] = 0.0
            return
        basal = self._p[:, 0].copy()
        # the flow integrates the mean over its height h; the column spans h_k
        share = np.divide(st["h"], st["h_total"], out=np.ones_like(st["h"]),
                          where=st["h_total"] > 0.0)  # fmt: skip
        f.set_pore_pressure(basal, trapezoidal_mean(self._p) * share)
        vol = np.asarray(f.solid_particles.volume)
        total_p = f.water_density * st["g_n"] * st["alpha"] * st["h_total"] + basal
        sigma = st["g_n"] * st["h_total"] * st["rho_bar"]
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(sigma > 0.0, total_p / sigma, 0.0)
        # node means at the flow's active nodes (every solid particle lies in their
        # cells), all totals in one pass over the particles
        finite = np.isfinite(self._pe)
        w_pe = vol * finite
        nodes, at = f.active_nodes, self._grid.at_node
        tot = f.node_totals("solid", np.column_stack(
            (vol, vol * basal, vol * ratio, vol * total_p, w_pe,
             w_pe * np.where(finite, self._pe, 0.0))))  # fmt: skip
        den, d_pe = tot[0], tot[4]
        has = den > 0.0

        def mean(c, d=den):
            out = np.zeros(d.shape)
            np.divide(tot[c], d, out=out, where=d > 0.0)
            return out

        at["debris_flow__basal_excess_pore_pressure"][nodes] = mean(1)
        at["debris_flow__pore_pressure_ratio"][nodes] = mean(2)
        at["debris_flow__basal_pore_pressure"][nodes[has]] = mean(3)[has]
        pe = mean(5, d_pe)
        at["debris_flow__peclet_number"][nodes] = np.where(has & (d_pe <= 0.0), np.inf, pe)


def _number(name, value):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v
