"""The interphase interaction: drag, Coulomb friction and Manning, integrated exactly.

Per particle, the local two-body problem of a solid and a water column (masses
per area ``m_s = rho_s h_s``, ``m_w = rho_w h_w``) with the explicit accelerations
frozen at their step means and the drag per unit base area ``F = C (v_w - v_s)``,
``C = (h_w / n) n (1 - n)(rho_s - rho_w) g / (V_T n^m)``, is solved in closed form
(:func:`landlab_geoflow.kernels.interaction.local_step`): the mixture velocity moves
with the mean force and the relative velocity relaxes exponentially at rate
``C (m_s + m_w) / (m_s m_w)``; a solid that friction can hold stays at rest, a moving
solid that friction would reverse within the step stops. Manning's resistance of
the water enters the same solve as a linear damping of the water velocity,
``k_M = g n_m^2 |V| / h^(4/3)`` at the step's start.

The other phase's velocity and acceleration at a particle are the particle's own
values plus the difference of the two phases' Shepard interpolants at its position,
both with the particle's kernel (smoothing errors cancel, so phases moving together
see no relative velocity); a co-located partner of the other phase (the mutually
nearest particle, within ``_PARTNER_RADIUS`` smoothing lengths) is blended in with weight
``phi = (1 - (d / r)^2)^2``, so that partners solve the same local problem.

Examples
--------
>>> import numpy as np
>>> from landlab import RasterModelGrid
>>> from landlab_geoflow import SPHTwoPhaseFlow
>>> grid = RasterModelGrid((8, 8))
>>> _ = grid.add_zeros("topographic__elevation", at="node")
>>> for name, h in (("solid", 0.58), ("water", 0.42)):
...     f = grid.add_zeros(f"debris_flow__release_{name}_thickness", at="node")
...     f[(grid.x_of_node > 2) & (grid.x_of_node < 5)] = h
>>> flow = SPHTwoPhaseFlow(grid)
>>> i, j, phi = flow.interphase.partner_weights(flow.current_stage)
>>> i.size, float(phi.min())
(16, 1.0)
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..kernels.basal import coulomb_deceleration
from ..kernels.closure import densities
from ..kernels.cross_interpolation import other_phase_values
from ..kernels.free_water import (
    WATER_VISCOSITY,
    free_water_coefficients,
    free_water_shares,
    pore_drag_heights,
)
from ..kernels.interaction import drag_coefficient, interaction_update
from ..kernels.partners import nearest_partners
from ..kernels.sph_sums import shepard_weights

__all__ = ["InteractionContext", "Interphase", "drag_permeability"]


def drag_permeability(n, params, terminal_velocity=None):
    """Darcy permeability (m/s) equivalent to the drag law at porosity ``n``.

    Darcy seepage ``q = n (v_w - v_s)`` through a held skeleton under a head
    gradient equals the drag's terminal relative velocity when
    ``k = n^(m+1) rho_w V_T / ((1 - n)(rho_s - rho_w))``; ``n`` is clipped to
    ``[1e-6, 1 - 1e-6]``. ``terminal_velocity`` (scalar or one value per entry of
    ``n``) overrides the parameter's V_T; it is required when V_T is a node map.

    >>> from landlab_geoflow.solver.parameters import FlowParameters
    >>> float(drag_permeability(0.4, FlowParameters(terminal_velocity=5.0)))
    0.9523809523809526
    """
    n = np.clip(n, 1e-6, 1.0 - 1e-6)
    rho_s, rho_w = params.solid_density, params.water_density
    vt = params.terminal_velocity if terminal_velocity is None else terminal_velocity
    if params.is_map("terminal_velocity") and terminal_velocity is None:
        raise ValueError("terminal_velocity is a node map: give its values at the points")
    k = n ** (params.drag_exponent + 1.0) * rho_w * np.asarray(vt, dtype=np.float64)
    return k / ((1.0 - n) * (rho_s - rho_w))


@dataclass
class InteractionContext:
    """Inputs of the exact solve at one evaluation: own values ``own_s`` (ns, 4) and
    ``own_w`` (nw, 4) = (vx, vy, ax, ay), the other phase's values at each particle
    ``w_at_s``, ``s_at_w``, the solids' friction at the water particles ``f_at_w``,
    the other phase's heights ``hw_at``, ``hs_at``, the drag coefficients ``c_s``,
    ``c_w``, the Shepard ``weights``, the ``partners`` ``(i, j, phi)`` and, per particle
    of each phase, its partner's index and weight ``partner_index`` (-1, 0 if none)."""

    own_s: np.ndarray
    own_w: np.ndarray
    weights: tuple | None
    partners: tuple = None
    w_at_s: np.ndarray = None
    s_at_w: np.ndarray = None
    f_at_w: np.ndarray = None
    hw_at: np.ndarray = None
    hs_at: np.ndarray = None
    c_s: np.ndarray = None
    c_w: np.ndarray = None
    partner_index: tuple = None


class Interphase:
    """The exact drag/friction solve of both phases (see the module docstring)."""

    _PARTNER_RADIUS = 0.1  # co-location radius, in smoothing lengths
    _EPS = 1e-9  # speed (m/s) below which a solid counts as at rest

    def __init__(self, params, domain, state):
        self.params = params
        self.domain = domain
        self.state = state

    def friction(self, d):
        """Coulomb friction deceleration of each solid particle (m/s2, along the bed)."""
        st, prm = self.state, self.params
        ns = st.s.size
        if ns == 0:
            return np.zeros(0)
        ds = d.s
        sr = st.closure.upper_layer_saturation
        _, _, _, rhop = densities(ds.n, ds.alpha, prm.solid_density, prm.water_density, sr)
        return coulomb_deceleration(
            ds.mat.tan_phi, rhop, ds.g_n, ds.h, st.dp_b, ds.sf, prm.solid_density,
            ds.hp,
        )  # fmt: skip

    def interact(self, d, v0, abar, f_s, dt, weights=None, context=None, a1=None):
        """Exact drag and Coulomb stopping, per particle, at evaluation ``d``.

        ``context`` (returned by a call at the same evaluation ``d``, velocities
        ``v0`` and friction ``f_s``, with accelerations ``a0``) and ``a1`` make this
        call the corrector with ``abar = (a0 + a1) / 2``: the other phase's velocities,
        heights, porosities and drag coefficients are those of the context, and
        only ``a1`` is interpolated (the interpolants are linear in the values).
        Returns ``(vs1, vsb, held, vw1, vwb, partners, context)``.
        """
        if context is None:
            ctx = self.context(d, v0, abar, f_s, weights)
        else:
            own_s, own_w = context.own_s.copy(), context.own_w.copy()
            a1_s, a1_w = np.column_stack((a1[0], a1[1])), np.column_stack((a1[2], a1[3]))
            own_s[:, 2], own_s[:, 3] = abar[0], abar[1]
            own_w[:, 2], own_w[:, 3] = abar[2], abar[3]
            ctx = dataclasses.replace(context, own_s=own_s, own_w=own_w)
            if own_s.shape[0] and own_w.shape[0]:
                w_at_s, s_at_w = context.w_at_s.copy(), context.s_at_w.copy()
                x_s, x_w = self.cross_values(a1_s, a1_w, ctx)
                w_at_s[:, 2:4] = 0.5 * (w_at_s[:, 2:4] + x_s)
                s_at_w[:, 2:4] = 0.5 * (s_at_w[:, 2:4] + x_w)
                ctx.w_at_s, ctx.s_at_w = w_at_s, s_at_w
        vs1, vsb, held, vw1, vwb = self.solve(d, ctx, f_s, dt)
        return vs1, vsb, held, vw1, vwb, ctx.partners, ctx

    def context(self, d, v0, acc, f_s, weights=None) -> InteractionContext:
        """Inputs of the exact solve: own and other-phase velocities and
        accelerations, heights and drag coefficients at both phases' particles."""
        st, prm = self.state, self.params
        ns, nw = st.s.size, st.w.size
        rs, rw, g = prm.solid_density, prm.water_density, prm.gravity
        own_s = np.ascontiguousarray(np.column_stack((v0[0], v0[1], acc[0], acc[1])))
        own_w = np.ascontiguousarray(np.column_stack((v0[2], v0[3], acc[2], acc[3])))
        ctx = InteractionContext(own_s=own_s, own_w=own_w, weights=weights)
        e = np.zeros(0, dtype=np.int64)
        if ns and nw:
            ds, dw = d.s, d.w
            if weights is None:  # the four Shepard interpolations' weights at this state
                ctx.weights = self.shepard_weights(d)
            # a co-located particle of the other phase carries that phase's value at
            # the point: blend it in, so that partners solve the same local problem
            i, j, phi = ctx.partners = self.partner_weights(d)
            w_at_s, s_at_w, f_at_w = self.cross_values(own_s, own_w, ctx, f_s)
            hw_at, hs_at = ds.hcross.copy(), dw.hcross.copy()
            n_s, n_w = ds.n.copy(), dw.n.copy()
            if i.size:
                hw_at[i] = phi * dw.hp[j] + (1.0 - phi) * hw_at[i]
                hs_at[j] = phi * ds.hp[i] + (1.0 - phi) * hs_at[j]
                # and for the drag, both take the mean of the two closures' porosities
                n_s[i] = (1.0 - 0.5 * phi) * ds.n[i] + 0.5 * phi * dw.n[j]
                n_w[j] = (1.0 - 0.5 * phi) * dw.n[j] + 0.5 * phi * ds.n[i]
        else:
            w_at_s, s_at_w, f_at_w = np.zeros((ns, 4)), np.zeros((nw, 4)), np.zeros(nw)
            hw_at, hs_at = np.zeros(ns), np.zeros(nw)
            ctx.partners = (e, e, np.zeros(0))
            n_s = d.s.n if ns else np.zeros(0)
            n_w = d.w.n if nw else np.zeros(0)
        ctx.w_at_s, ctx.s_at_w, ctx.f_at_w = w_at_s, s_at_w, f_at_w
        ctx.hw_at, ctx.hs_at = hw_at, hs_at
        m = prm.drag_exponent
        if ns:
            ctx.c_s = drag_coefficient(n_s, hw_at, rs, rw, g, d.s.mat.vt, m)
        if nw:
            ctx.c_w = drag_coefficient(n_w, d.w.hp, rs, rw, g, d.w.mat.vt, m)
        if ns and nw and prm.max_porosity < 1.0:
            # beyond the loosest packing the porous drag is the pore column's
            for key, hs, hw in (("s", d.s.hp, hw_at), ("w", hs_at, d.w.hp)):
                n_p, h_p, hf = pore_drag_heights(hs, hw, prm.max_porosity)
                free = hf > 0.0
                if free.any():
                    vt = d.phase(key).mat.vt
                    cp = drag_coefficient(n_p, h_p, rs, rw, g, vt, m)
                    c = ctx.c_s if key == "s" else ctx.c_w
                    c[free] = cp[free]
        return ctx

    def cross_values(self, vals_s, vals_w, ctx, f_s=None):
        """The other phase's values at each particle, ``(at solids, at water)``, and
        with ``f_s`` also the solids' friction interpolated at the water particles.

        Own value plus the difference of the two phases' Shepard interpolants with
        the particle's kernel, blended with a co-located partner's value; linear in
        the values. ``vals_s`` (ns, q) and ``vals_w`` (nw, q), C-contiguous.
        """
        (ss, ww, sw, ws), (w_ss, w_ww, w_sw, w_ws) = ctx.weights
        q = vals_s.shape[1]
        src = vals_s if f_s is None else np.ascontiguousarray(np.column_stack((vals_s, f_s)))
        ps, phs, pw, phw = self._partners_by_target(ctx)
        w_at_s = other_phase_values(*ss, w_ss, *sw, w_sw, vals_s, vals_w, ps, phs)
        at_w = other_phase_values(*ww, w_ww, *ws, w_ws, vals_w, src, pw, phw)
        if f_s is None:
            return w_at_s, at_w
        return w_at_s, np.ascontiguousarray(at_w[:, :q]), np.ascontiguousarray(at_w[:, q])

    def _partners_by_target(self, ctx):
        """Per particle of each phase, its partner's index (or -1) and weight."""
        if ctx.partner_index is None:
            i, j, phi = ctx.partners
            ns, nw = ctx.own_s.shape[0], ctx.own_w.shape[0]
            ps, pw = np.full(ns, -1, np.int64), np.full(nw, -1, np.int64)
            phs, phw = np.zeros(ns), np.zeros(nw)
            ps[i], phs[i], pw[j], phw[j] = j, phi, i, phi
            ctx.partner_index = (ps, phs, pw, phw)
        return ctx.partner_index

    def solve(self, d, ctx, f_s, dt):
        """The exact two-body solve of both phases from an interaction context."""
        st, prm = self.state, self.params
        ns, nw = st.s.size, st.w.size
        rs, rw = prm.solid_density, prm.water_density
        eps = self._EPS
        vs1, vsb, held = np.zeros((ns, 2)), np.zeros((ns, 2)), np.zeros(ns, dtype=bool)
        vw1, vwb = np.zeros((nw, 2)), np.zeros((nw, 2))
        own_s, own_w, w_at_s, s_at_w = ctx.own_s, ctx.own_w, ctx.w_at_s, ctx.s_at_w

        if ns:
            ds = d.s
            km = self._manning_rate(w_at_s[:, 0], w_at_s[:, 1], ds)
            c, bw, km = self._free_water(ds, ds.hp, ctx.hw_at, own_s, w_at_s, ctx.c_s, km)
            vs1, vsb, held = interaction_update(
                True, rs * ds.hp, rw * ctx.hw_at, c, own_s, w_at_s, f_s, ds.bx, ds.by,
                dt, eps, km, bw,
            )  # fmt: skip
        if nw:
            dw = d.w
            km = self._manning_rate(own_w[:, 0], own_w[:, 1], dw)
            c, bw, km = self._free_water(dw, ctx.hs_at, dw.hp, s_at_w, own_w, ctx.c_w, km)
            vw1, vwb, _ = interaction_update(
                False, rs * ctx.hs_at, rw * dw.hp, c, s_at_w, own_w, ctx.f_at_w, dw.bx,
                dw.by, dt, eps, km, bw,
            )  # fmt: skip
        return vs1, vsb, held, vw1, vwb

    def water_layers(self, d) -> dict:
        """The water's layers at the solid particles at evaluation ``d``, from the
        particles' present velocities: ``pore_velocity`` and ``free_velocity`` (ns, 2),
        ``v_s + beta (v_w - v_s)`` with the quasi-steady shares of the exact solve
        (:func:`~landlab_geoflow.kernels.free_water.free_water_shares`; ``v_w`` the
        water's velocity at the particle), and ``free_height`` (m). Without free water
        both velocities are the water's."""
        st = self.state
        ns, nw = st.s.size, st.w.size
        if ns == 0 or nw == 0:
            z = np.zeros((ns, 2))
            return dict(pore_velocity=z, free_velocity=z.copy(), free_height=np.zeros(ns))
        s, w = st.s, st.w
        v0 = (s.vx, s.vy, w.vx, w.vy)
        acc = tuple(np.zeros(a.shape[0]) for a in v0)
        ctx = self.context(d, v0, acc, np.zeros(ns))
        ds, prm = d.s, self.params
        vs, vw = ctx.own_s[:, :2], ctx.w_at_s[:, :2]
        hf = np.zeros(ns)
        bp, bf = np.ones(ns), np.ones(ns)
        if prm.max_porosity < 1.0:
            _, _, hf = pore_drag_heights(ds.hp, ctx.hw_at, prm.max_porosity)
            km = self._manning_rate(vw[:, 0], vw[:, 1], ds)
            bp, bf = free_water_shares(
                ds.hp, ctx.hw_at, np.ascontiguousarray(vs), np.ascontiguousarray(vw), ds.bx,
                ds.by, ds.sf, ctx.c_s, km, prm.max_porosity, ds.mat.manning_n,
                prm.water_density, prm.gravity, WATER_VISCOSITY,
            )  # fmt: skip
        rel = vw - vs
        return dict(pore_velocity=vs + bp[:, None] * rel, free_velocity=vs + bf[:, None] * rel,
                    free_height=hf)  # fmt: skip

    def _free_water(self, d, hs, hw, vs, vw, c, km):
        """The drag coefficient, the water-only relative rate and the water damping
        rate at the particles of evaluation ``d`` (phase record), with free water
        beyond ``max_porosity`` (:mod:`~landlab_geoflow.kernels.free_water`); the
        mixture's ``c``, zeros and ``km`` without."""
        prm = self.params
        if prm.max_porosity >= 1.0 or hs.size == 0 or not self.state.s.size:
            return c, np.zeros(c.shape[0]), km
        return free_water_coefficients(
            hs, hw, vs, vw, d.bx, d.by, d.sf, c, km, prm.max_porosity, d.mat.manning_n,
            prm.water_density, prm.gravity, WATER_VISCOSITY,
        )  # fmt: skip

    def _manning_rate(self, vx, vy, d):
        """Manning's resistance of the water as a linear damping rate (1/s) at the
        step's start: ``k_M = g n_m^2 |V| / h_n^(4/3)``, with ``|V|`` the water speed
        along the bed and ``h_n = h / sf`` the flow's bed-normal height there (``n_m``
        at the particles)."""
        n_m = d.mat.manning_n
        if not np.any(n_m > 0.0):
            return np.zeros(vx.shape[0])
        sp = np.sqrt(vx * vx + vy * vy + (d.bx * vx + d.by * vy) ** 2)
        h_n = d.h / d.sf
        with np.errstate(divide="ignore", invalid="ignore"):
            k = self.params.gravity * n_m * n_m * sp / h_n ** (4.0 / 3.0)
        return np.where(h_n > 0.0, k, 0.0)

    def shepard_weights(self, d):
        """Pair lists and Shepard weights of the interaction at evaluation ``d``:
        solid->solid, water->water, water at solids, solids at water."""
        st, dom = self.state, self.domain
        s, w = st.s, st.w
        kys, kyw = dom.ky(s.y), dom.ky(w.y)
        per = dom.kernel_periods
        lists = (d.s.pairs, d.w.pairs, d.sw, d.ws)
        ms, mw = dom.sph_mass(s), dom.sph_mass(w)
        args = (
            (s.x, kys, d.s.ell, s.x, kys, ms, d.s.hp),
            (w.x, kyw, d.w.ell, w.x, kyw, mw, d.w.hp),
            (s.x, kys, d.s.ell, w.x, kyw, mw, d.w.hp),
            (w.x, kyw, d.w.ell, s.x, kys, ms, d.s.hp),
        )
        wts = tuple(shepard_weights(*pl, *a, *per) for pl, a in zip(lists, args, strict=True))
        return lists, wts

    def partner_weights(self, d):
        """Co-located solid/water partners and their blending weights at stage ``d``.

        With ``partner_coupling="nearest"``, a solid and a water particle that are
        each other's nearest particle of the other phase and closer than
        ``_PARTNER_RADIUS`` mean smoothing lengths are partners
        (:func:`landlab_geoflow.kernels.partners.nearest_partners`; distances on the
        grid plane, in 1-D mode too). Returns their
        indices ``(i_solid, j_water)`` and the weight ``phi = (1 - (d / r)^2)^2``
        (1 when co-located, 0 at the radius); none with ``"none"``.
        """
        e = np.zeros(0, dtype=np.int64)
        st, dom = self.state, self.domain
        s, w = st.s, st.w
        if s.size == 0 or w.size == 0 or self.params.partner_coupling == "none":
            return e, e, np.zeros(0)
        # distances on the grid plane, also in 1-D mode (where the kernels ignore y): the
        # merged rows' particles at one x are distinct, so each finds its own partner
        return nearest_partners(
            *d.sw, *d.ws, s.x, s.y, d.s.ell, w.x, w.y, d.w.ell, dom.period_x, dom.period_y,
            self._PARTNER_RADIUS,
        )  # fmt: skip
