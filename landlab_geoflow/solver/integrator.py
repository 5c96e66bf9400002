"""Time integrators of the flow: velocity Verlet (default) and Runge-Kutta (RK4, midpoint).

**Velocity Verlet** (one evaluation of the explicit forces per step): positions
from the step's initial accelerations ``a0`` with drag and friction integrated
exactly, ``x1 = x0 + dt vbar(a0)``; the explicit forces ``a1`` at ``x1`` (with the
predicted velocities); the velocities from the exact drag/friction solve with the
mean ``(a0 + a1) / 2``. Second order; ``a1`` is the next step's ``a0``.

**Runge-Kutta** (four or two evaluations): the explicit accelerations of the RK
stages (moving solids' friction frozen along their direction) give the mean
acceleration handed to the exact solve; positions are the solve's mean velocity
plus the RK scheme's higher-order residual, shared by co-located partners.

Both return the :class:`~landlab_geoflow.solver.stage.Stage` at the new state when
it is still valid (no particle left or was re-ordered), else None.

Examples
--------
>>> from landlab import RasterModelGrid
>>> from landlab_geoflow import SPHTwoPhaseFlow
>>> grid = RasterModelGrid((8, 12))
>>> _ = grid.add_zeros("topographic__elevation", at="node")
>>> hs = grid.add_zeros("debris_flow__release_solid_thickness", at="node")
>>> hs[(grid.x_of_node > 2) & (grid.x_of_node < 6)] = 1.0
>>> flow = SPHTwoPhaseFlow(grid, basal_friction_angle=0.0)
>>> type(flow.integrator).__name__, round(flow.run_one_step(0.1), 3)
('VerletIntegrator', 0.1)
"""

from __future__ import annotations

import numpy as np

from ..failures import check_finite
from ..kernels.boundaries import OUTSIDE

__all__ = ["RungeKuttaIntegrator", "VerletIntegrator", "make_integrator"]


class _Integrator:
    def __init__(self, params, domain, state, evaluator, interphase, timings):
        self.params = params
        self.domain = domain
        self.state = state
        self.evaluator = evaluator
        self.interphase = interphase
        self.timings = timings

    def _check(self, key, x0, y0, xn, yn, vx, vy):
        """:class:`~landlab_geoflow.failures.FlowFailure` if a new position or velocity
        of phase ``key`` is not finite (before the walls and open edges see it: a
        particle that blew up must not leave as outflow)."""
        st = self.state
        phase, ids = ("solid", st.sid) if key == "s" else ("water", st.wid)
        check_finite(phase, ids, x0, y0, {"position": (xn, yn), "velocity": (vx, vy)})

    def _check_start(self, x0, v0):
        """The step's initial positions and velocities (set from outside, too): a
        non-finite one is named before the step spreads it to the neighbours."""
        for k, key in ((0, "s"), (2, "w")):
            self._check(key, x0[k], x0[k + 1], x0[k], x0[k + 1], v0[k], v0[k + 1])

    def check_stage(self, d):
        """:class:`~landlab_geoflow.failures.FlowFailure` at the first particle whose
        volume, height, smoothing length, acceleration or bed data at stage ``d`` is
        not finite (solids first)."""
        st = self.state
        for key, phase, ids in (("s", "solid", st.sid), ("w", "water", st.wid)):
            p, c = st.phase(key), d.phase(key)
            if c is not None:
                check_finite(phase, ids, p.x, p.y, {
                    "volume": p.volume, "height": c.hp, "smoothing length": c.ell,
                    "acceleration": (c.ax, c.ay), "bed gradient": (c.bx, c.by),
                    "normal gravity": c.g_n,
                })  # fmt: skip

    def _finish_move(self, key, xn, yn, v1, code):
        """Store new positions and velocities; remove particles outside (True if any)."""
        p = self.state.phase(key)
        p.x, p.y = xn, yn
        p.vx = np.ascontiguousarray(v1[:, 0]) if p.size else np.zeros(0)
        p.vy = np.ascontiguousarray(v1[:, 1]) if p.size else np.zeros(0)
        return self.state.remove(key, code == OUTSIDE)


class VerletIntegrator(_Integrator):
    """Velocity Verlet with the exact drag/friction solve (see the module docstring)."""

    def step(self, dt, d0):
        st, ip = self.state, self.interphase
        s, w = st.s, st.w
        ns, nw = s.size, w.size
        x0 = [s.x.copy(), s.y.copy(), w.x.copy(), w.y.copy()]
        v0 = [s.vx.copy(), s.vy.copy(), w.vx.copy(), w.vy.copy()]
        self._check_start(x0, v0)
        f_s = ip.friction(d0)
        a0 = [*d0.accelerations("s", ns), *d0.accelerations("w", nw)]
        with self.timings.tick("interaction"):
            vs_p, vsb, _, vw_p, vwb, _, ctx = ip.interact(d0, v0, a0, f_s, dt)
        xn = [x0[0] + dt * vsb[:, 0], x0[1] + dt * vsb[:, 1],
              x0[2] + dt * vwb[:, 0], x0[3] + dt * vwb[:, 1]]  # fmt: skip
        vp = [np.ascontiguousarray(vs_p[:, 0]), np.ascontiguousarray(vs_p[:, 1]),
              np.ascontiguousarray(vw_p[:, 0]), np.ascontiguousarray(vw_p[:, 1])]  # fmt: skip
        codes, blocked = [], []
        for k, key in ((0, "s"), (2, "w")):
            self._check(key, x0[k], x0[k + 1], xn[k], xn[k + 1], vp[k], vp[k + 1])
        for k in (0, 2):
            vx_before, vy_before = vp[k].copy(), vp[k + 1].copy()
            codes.append(self.domain.walls(x0[k], x0[k + 1], xn[k], xn[k + 1], vp[k], vp[k + 1]))
            blocked.append(((vp[k] == 0.0) & (vx_before != 0.0),
                            (vp[k + 1] == 0.0) & (vy_before != 0.0)))  # fmt: skip
        d1 = self.evaluator.evaluate(xn[0], xn[1], vp[0], vp[1], xn[2], xn[3], vp[2], vp[3],
                                     d0.s.hp if ns else s.height,
                                     d0.s.ell if ns else s.smoothing_length,
                                     d0.w.hp if nw else w.height,
                                     d0.w.ell if nw else w.smoothing_length)  # fmt: skip
        self.check_stage(d1)  # before its accelerations reach the velocities
        a1 = [*d1.accelerations("s", ns), *d1.accelerations("w", nw)]
        abar = [0.5 * (a0[i] + a1[i]) for i in range(4)]
        with self.timings.tick("interaction"):
            vs1, _, _, vw1, _, _, _ = ip.interact(d0, v0, abar, f_s, dt, context=ctx, a1=a1)
        for key, k, v1, (bx, by) in (("s", 0, vs1, blocked[0]), ("w", 2, vw1, blocked[1])):
            v1[bx, 0] = 0.0  # the walls' blocking of the predictor holds for the step
            v1[by, 1] = 0.0
            self._check(key, x0[k], x0[k + 1], xn[k], xn[k + 1], v1[:, 0], v1[:, 1])
        gone = self._finish_move("s", xn[0], xn[1], vs1, codes[0])
        gone |= self._finish_move("w", xn[2], xn[3], vw1, codes[1])
        return None if gone else d1


class RungeKuttaIntegrator(_Integrator):
    """Classic RK4 (``stages=4``) or the midpoint rule (``stages=2``) for the explicit
    forces, with the exact drag/friction solve (see the module docstring)."""

    def __init__(self, *args, stages=4):
        super().__init__(*args)
        self.stages = stages

    def step(self, dt, d1):
        st, prm = self.state, self.params
        s, w = st.s, st.w
        ns, nw = s.size, w.size
        x0 = [s.x.copy(), s.y.copy(), w.x.copy(), w.y.copy()]
        v0 = [s.vx.copy(), s.vy.copy(), w.vx.copy(), w.vy.copy()]
        self._check_start(x0, v0)
        f_s = self.interphase.friction(d1)
        # friction of moving solids, frozen along their direction, enters the RK
        # stage states (not the mean explicit acceleration handed to the interaction)
        sp = np.sqrt(v0[0] ** 2 + v0[1] ** 2)
        moving = sp > 1e-9
        fq = np.zeros(ns)
        if ns:
            ex = np.where(moving, v0[0] / np.where(moving, sp, 1.0), 0.0)
            ey = np.where(moving, v0[1] / np.where(moving, sp, 1.0), 0.0)
            q = np.sqrt(1.0 + (d1.s.bx * ex + d1.s.by * ey) ** 2)
            fq = np.where(moving, f_s / q, 0.0)
            # never let the frozen friction reverse the motion within a stage
            fq = np.minimum(fq, sp / dt)
            fric = [-fq * ex, -fq * ey, np.zeros(nw), np.zeros(nw)]
        else:
            fric = [np.zeros(0), np.zeros(0), np.zeros(nw), np.zeros(nw)]
        a1 = [*d1.accelerations("s", ns), *d1.accelerations("w", nw)]
        hl = [s.height, s.smoothing_length, w.height, w.smoothing_length]

        def stage(c, vst, ast, d_prev):
            xs = [x0[i] + c * dt * vst[i] for i in range(4)]
            vs = [v0[i] + c * dt * (ast[i] + fric[i]) for i in range(4)]
            hs0 = d_prev.s.hp if d_prev.s is not None else hl[0]
            es0 = d_prev.s.ell if d_prev.s is not None else hl[1]
            hw0 = d_prev.w.hp if d_prev.w is not None else hl[2]
            ew0 = d_prev.w.ell if d_prev.w is not None else hl[3]
            d = self.evaluator.evaluate(xs[0], xs[1], vs[0], vs[1], xs[2], xs[3], vs[2], vs[3],
                                        hs0, es0, hw0, ew0, lists=d_prev.lists)  # fmt: skip
            return vs, [*d.accelerations("s", ns), *d.accelerations("w", nw)], d

        if self.stages == 4:
            v2, a2, d2 = stage(0.5, v0, a1, d1)
            v3, a3, d3 = stage(0.5, v2, a2, d2)
            v4, a4, _ = stage(1.0, v3, a3, d3)
            x_rk = [x0[i] + dt / 6.0 * (v0[i] + 2 * v2[i] + 2 * v3[i] + v4[i]) for i in range(4)]
            abar = [(a1[i] + 2 * a2[i] + 2 * a3[i] + a4[i]) / 6.0 for i in range(4)]
        else:
            v2, a2, _ = stage(0.5, v0, a1, d1)
            x_rk = [x0[i] + dt * v2[i] for i in range(4)]
            abar = list(a2)
        with self.timings.tick("interaction"):
            vs1, vsb, held, vw1, vwb, (pi, pj, phi), _ = self.interphase.interact(
                d1, v0, abar, f_s, dt
            )
        # positions: the interaction's mean velocity plus the RK scheme's higher-order
        # residual (RK position minus its own first two Taylor terms); co-located
        # partners share the mass-weighted residual of the pair, so that locked
        # phases move together
        res = [x_rk[i] - x0[i] - dt * (v0[i] + 0.5 * dt * (abar[i] + fric[i])) for i in range(4)]
        res[0][held] = 0.0  # a held solid does not move; water next to it follows
        res[1][held] = 0.0
        if pi.size:
            ms_p = prm.solid_density * d1.s.hp[pi]
            mw_p = prm.water_density * d1.w.hp[pj]
            ws_p = np.where(held[pi], 1.0, ms_p / (ms_p + mw_p))
            for a, b in ((0, 2), (1, 3)):
                mix = ws_p * res[a][pi] + (1.0 - ws_p) * res[b][pj]
                res[a][pi] += phi * (mix - res[a][pi])
                res[b][pj] += phi * (mix - res[b][pj])
        new = ((x0[0] + dt * vsb[:, 0] + res[0], x0[1] + dt * vsb[:, 1] + res[1], vs1),
               (x0[2] + dt * vwb[:, 0] + res[2], x0[3] + dt * vwb[:, 1] + res[3], vw1))  # fmt: skip
        for key, k, (xn, yn, v1) in (("s", 0, new[0]), ("w", 2, new[1])):
            p = st.phase(key)
            vx = np.ascontiguousarray(v1[:, 0]) if p.size else np.zeros(0)
            vy = np.ascontiguousarray(v1[:, 1]) if p.size else np.zeros(0)
            xn, yn = np.ascontiguousarray(xn), np.ascontiguousarray(yn)
            self._check(key, x0[k], x0[k + 1], xn, yn, vx, vy)
            code = self.domain.walls(x0[k], x0[k + 1], xn, yn, vx, vy)
            p.x, p.y, p.vx, p.vy = xn, yn, vx, vy
            st.remove(key, code == OUTSIDE)
        return None  # the stages' lists do not fit the new state: evaluate afresh


def make_integrator(params, domain, state, evaluator, interphase, timings):
    """The integrator of ``params.time_scheme``."""
    args = (params, domain, state, evaluator, interphase, timings)
    if params.time_scheme == "verlet":
        return VerletIntegrator(*args)
    return RungeKuttaIntegrator(*args, stages=4 if params.time_scheme == "rk4" else 2)
