"""An independent shallow-water reference: first-order finite volumes on the same raster.

Used by the UCL obstacle test as a peer solution of the same equations (water only,
hydrostatic, Manning friction) with a different discretisation, so that the SPH flow
can be checked against a second solver on the measured case's exact geometry.

Scheme: cell-centred finite volumes on the grid nodes; HLL fluxes with the wave-speed
estimates of Toro (dry fronts: u +- 2c); the hydrostatic reconstruction of Audusse et
al. (2004) at every face, which keeps a lake at rest exactly at rest over steps in the
bed and the depth non-negative; CLOSED nodes are reflecting walls (mirror states);
FIXED_VALUE nodes are transmissive (zero-gradient copy of their open neighbour);
Manning friction is applied implicitly after each flux update; forward Euler with
``dt = cfl * dx / max(|u| + |v| + 2c)``. It is plain numpy: slow in absolute terms but
quick for the 1e4-1e5 cells of the verification runs. Nothing here is shared with the
package: it is a check, not part of the model.
"""

from __future__ import annotations

import numpy as np

_DRY = 1.0e-6


def _hll(hl, ul, vl, hr, ur, vr, g):
    """HLL flux normal to a face, for left/right states (h, normal u, tangential v)."""
    cl = np.sqrt(g * hl)
    cr = np.sqrt(g * hr)
    sl = np.minimum(ul - cl, ur - cr)
    sr = np.maximum(ul + cl, ur + cr)
    dry_l = hl <= _DRY
    dry_r = hr <= _DRY
    sl = np.where(dry_l, ur - 2.0 * cr, sl)
    sr = np.where(dry_l, ur + cr, sr)
    sl = np.where(dry_r, ul - cl, sl)
    sr = np.where(dry_r, ul + 2.0 * cl, sr)
    fl = (hl * ul, hl * ul * ul + 0.5 * g * hl * hl, hl * ul * vl)
    fr = (hr * ur, hr * ur * ur + 0.5 * g * hr * hr, hr * ur * vr)
    ql = (hl, hl * ul, hl * vl)
    qr = (hr, hr * ur, hr * vr)
    width = np.where(sr - sl > 1e-12, sr - sl, 1.0)
    out = []
    for a, b, qa, qb in zip(fl, fr, ql, qr, strict=True):
        star = (sr * a - sl * b + sl * sr * (qb - qa)) / width
        flux = np.where(sl >= 0.0, a, np.where(sr <= 0.0, b, star))
        out.append(np.where(dry_l & dry_r, 0.0, flux))
    return out


def _face_fluxes(h, un, ut, z, wet_cell, g):
    """Fluxes across the faces between index k and k+1 along the last axis.

    Returns the flux seen by the left cell and by the right cell (they differ by the
    hydrostatic-reconstruction pressure correction) for the three equations.
    """
    hl, hr = h[..., :-1], h[..., 1:]
    ul, ur = un[..., :-1], un[..., 1:]
    vl, vr = ut[..., :-1], ut[..., 1:]
    zl, zr = z[..., :-1], z[..., 1:]
    ol, orr = wet_cell[..., :-1], wet_cell[..., 1:]
    # walls: mirror the open side's state onto the closed side
    wall_r = ol & ~orr
    wall_l = orr & ~ol
    hr = np.where(wall_r, hl, hr)
    ur = np.where(wall_r, -ul, ur)
    vr = np.where(wall_r, vl, vr)
    zr = np.where(wall_r, zl, zr)
    hl = np.where(wall_l, hr, hl)
    ul = np.where(wall_l, -ur, ul)
    vl = np.where(wall_l, vr, vl)
    zl = np.where(wall_l, zr, zl)
    zf = np.maximum(zl, zr)
    hls = np.maximum(0.0, hl + zl - zf)
    hrs = np.maximum(0.0, hr + zr - zf)
    f0, f1, f2 = _hll(hls, ul, vl, hrs, ur, vr, g)
    closed_face = ~ol & ~orr
    left = (f0, f1 + 0.5 * g * (hl * hl - hls * hls), f2)
    right = (f0, f1 + 0.5 * g * (hr * hr - hrs * hrs), f2)
    left = tuple(np.where(closed_face, 0.0, f) for f in left)
    right = tuple(np.where(closed_face, 0.0, f) for f in right)
    return left, right


class ShallowWaterFV:
    """Water-only shallow-water solver on a raster (arrays shaped ``(nrows, ncols)``).

    Parameters
    ----------
    z : ndarray
        Bed elevation at the cell centres (m).
    h : ndarray
        Initial water depth (m).
    closed : ndarray of bool
        Wall cells.
    outflow : ndarray of bool
        Transmissive cells (zero-gradient copy of the neighbour upstream in x).
    dx : float
        Cell size (m), equal in x and y.
    manning_n : float
        Manning coefficient (s m^-1/3).
    """

    def __init__(self, z, h, closed, outflow, dx, manning_n=0.0, g=9.81, cfl=0.45):
        # a ring of wall cells around the arrays: the array edge is a reflecting wall
        closed = np.pad(np.asarray(closed, dtype=bool), 1, constant_values=True)
        self.z = np.pad(np.asarray(z, dtype=float), 1, mode="edge")
        self.hp = np.where(closed, 0.0, np.pad(np.asarray(h, dtype=float), 1))
        self.qxp = np.zeros_like(self.hp)
        self.qyp = np.zeros_like(self.hp)
        self.outflow = np.pad(np.asarray(outflow, dtype=bool), 1) & ~closed
        self.open = ~closed
        self.update = self.open & ~self.outflow
        self.dx, self.n, self.g, self.cfl = float(dx), float(manning_n), float(g), float(cfl)
        self.time = 0.0

    @property
    def h(self):
        """Water depth at the cells (m), shaped as the input arrays."""
        return self.hp[1:-1, 1:-1]

    def _velocities(self):
        wet = self.hp > _DRY
        safe = np.where(wet, self.hp, 1.0)
        return np.where(wet, self.qxp / safe, 0.0), np.where(wet, self.qyp / safe, 0.0)

    def velocities(self):
        """Depth-averaged velocity components at the cells (m/s)."""
        u, v = self._velocities()
        return u[1:-1, 1:-1], v[1:-1, 1:-1]

    def stable_dt(self):
        u, v = self._velocities()
        c = np.sqrt(self.g * self.hp)
        s = float(np.max((np.abs(u) + np.abs(v) + 2.0 * c)[self.open]))
        return self.cfl * self.dx / s if s > 0.0 else np.inf

    def step(self, dt):
        g, dx = self.g, self.dx
        u, v = self._velocities()
        # x faces (along axis 1)
        (lx0, lx1, lx2), (rx0, rx1, rx2) = _face_fluxes(self.hp, u, v, self.z, self.open, g)
        # y faces: transpose so that the faces run along the last axis
        (ly0, ly1, ly2), (ry0, ry1, ry2) = _face_fluxes(
            self.hp.T, v.T, u.T, self.z.T, self.open.T, g
        )
        dh = np.zeros_like(self.hp)
        dqx = np.zeros_like(self.hp)
        dqy = np.zeros_like(self.hp)
        # flux out through the right face (left-cell version), in through the left face
        dh[:, :-1] -= lx0
        dh[:, 1:] += rx0
        dqx[:, :-1] -= lx1
        dqx[:, 1:] += rx1
        dqy[:, :-1] -= lx2
        dqy[:, 1:] += rx2
        dh.T[:, :-1] -= ly0
        dh.T[:, 1:] += ry0
        dqy.T[:, :-1] -= ly1
        dqy.T[:, 1:] += ry1
        dqx.T[:, :-1] -= ly2
        dqx.T[:, 1:] += ry2
        k = dt / dx
        m = self.update
        h = np.where(m, self.hp + k * dh, self.hp)
        qx = np.where(m, self.qxp + k * dqx, self.qxp)
        qy = np.where(m, self.qyp + k * dqy, self.qyp)
        h = np.maximum(h, 0.0)
        dry = h <= _DRY
        qx = np.where(dry, 0.0, qx)
        qy = np.where(dry, 0.0, qy)
        if self.n > 0.0:
            safe = np.where(dry, 1.0, h)
            speed = np.hypot(qx, qy) / safe
            denom = 1.0 + dt * g * self.n**2 * speed / safe ** (4.0 / 3.0)
            qx = np.where(dry, 0.0, qx / denom)
            qy = np.where(dry, 0.0, qy / denom)
        # transmissive cells copy the cell upstream in x
        rows, cols = np.nonzero(self.outflow)
        h[rows, cols] = h[rows, cols - 1]
        qx[rows, cols] = np.maximum(qx[rows, cols - 1], 0.0)
        qy[rows, cols] = qy[rows, cols - 1]
        self.hp, self.qxp, self.qyp = h, qx, qy
        self.time += dt

    def run_until(self, t_end):
        while self.time < t_end - 1e-12:
            self.step(min(self.stable_dt(), t_end - self.time))

    def volume(self):
        return float(self.hp[self.open].sum() * self.dx * self.dx)


def sample_bilinear(field, x0, y0, dx, x, y):
    """Bilinear sample of a cell-centred field whose (0, 0) centre is at (x0, y0)."""
    fx = (np.asarray(x) - x0) / dx
    fy = (np.asarray(y) - y0) / dx
    j = np.clip(np.floor(fx).astype(int), 0, field.shape[1] - 2)
    i = np.clip(np.floor(fy).astype(int), 0, field.shape[0] - 2)
    tx, ty = fx - j, fy - i
    return (
        field[i, j] * (1 - tx) * (1 - ty)
        + field[i, j + 1] * tx * (1 - ty)
        + field[i + 1, j] * (1 - tx) * ty
        + field[i + 1, j + 1] * tx * ty
    )
