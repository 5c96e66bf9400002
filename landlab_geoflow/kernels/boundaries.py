"""Particle boundary conditions on a raster: walls (CLOSED nodes), open edges, periodic wrap.

A point is *in a wall* when its nearest node is CLOSED (the wall face lies half a
cell from the closed node, on the raster's cell faces). *Outside* means beyond
the node span plus half a cell in a non-periodic direction (open grid edge).
"""

import math

import numpy as np
from numba import njit, prange

INSIDE = 0
WALL = 1
OUTSIDE = 2


@njit(cache=True, inline="always")
def _where(px, py, x0, y0, dx, dy, ny, nx, closed, perx, pery):
    fx = (px - x0) / dx
    fy = (py - y0) / dy
    if not (fx == fx and fy == fy):
        return OUTSIDE
    i = int(math.floor(fx + 0.5))
    j = int(math.floor(fy + 0.5))
    if perx:
        i %= nx
    if pery:
        j %= ny
    if i < 0 or i >= nx or j < 0 or j >= ny:
        return OUTSIDE
    if closed[j, i]:
        return WALL
    return INSIDE


@njit(cache=True, parallel=True)
def locate(px, py, x0, y0, dx, dy, closed, perx, pery):
    """INSIDE / WALL / OUTSIDE code for each point (int8)."""
    ny, nx = closed.shape
    n = px.shape[0]
    out = np.empty(n, dtype=np.int8)
    for k in prange(n):
        out[k] = _where(px[k], py[k], x0, y0, dx, dy, ny, nx, closed, perx, pery)
    return out


@njit(cache=True, parallel=True)
def enforce_walls(x_old, y_old, x_new, y_new, vx, vy, x0, y0, dx, dy, closed, perx, pery):
    """Keep particles out of walls, in place; returns the final location codes.

    A particle whose new position is in a wall slides along it: first the
    x-only move is tried (the blocked y velocity is set to zero), then the
    y-only move (zero x velocity), else it stays where it was, at rest.
    """
    ny, nx = closed.shape
    n = x_new.shape[0]
    code = np.empty(n, dtype=np.int8)
    for k in prange(n):
        c = _where(x_new[k], y_new[k], x0, y0, dx, dy, ny, nx, closed, perx, pery)
        if c == WALL:
            cx = _where(x_new[k], y_old[k], x0, y0, dx, dy, ny, nx, closed, perx, pery)
            cy = _where(x_old[k], y_new[k], x0, y0, dx, dy, ny, nx, closed, perx, pery)
            if cx != WALL:
                y_new[k] = y_old[k]
                vy[k] = 0.0
                c = cx
            elif cy != WALL:
                x_new[k] = x_old[k]
                vx[k] = 0.0
                c = cy
            else:
                x_new[k] = x_old[k]
                y_new[k] = y_old[k]
                vx[k] = 0.0
                vy[k] = 0.0
                c = _where(x_old[k], y_old[k], x0, y0, dx, dy, ny, nx, closed, perx, pery)
        code[k] = c
    return code


@njit(cache=True)
def wrap(x, xmin, period):
    """Wrap coordinates into [xmin, xmin + period) in place (no-op if period <= 0)."""
    if period <= 0.0:
        return
    for k in range(x.shape[0]):
        x[k] = xmin + (x[k] - xmin) - period * math.floor((x[k] - xmin) / period)


@njit(cache=True, inline="always")
def _spline_shape(q):
    """Unnormalised cubic spline f(q) and df/dq for 0 <= q < 2 (the kernel's shape)."""
    if q < 1.0:
        return 1.0 - 1.5 * q * q + 0.75 * q * q * q, -3.0 * q + 2.25 * q * q
    return 0.25 * (2.0 - q) ** 3, -0.75 * (2.0 - q) ** 2


@njit(cache=True, parallel=True)
def _wall_fraction_1d(px, py, ell, x0, y0, dx, dy, closed, wall_dist, gam, gx, ag):
    """1-D branch of :func:`wall_kernel_fraction` (results written in place)."""
    ny, nx = closed.shape
    sig = 2.0 / 3.0
    for k in prange(px.shape[0]):
        lk = ell[k]
        r = 2.0 * lk
        inn = min(max(int(math.floor((px[k] - x0) / dx + 0.5)), 0), nx - 1)
        jj = min(max(int(math.floor((py[k] - y0) / dy + 0.5)), 0), ny - 1)
        if wall_dist[jj, inn] > r + 1.5 * dx:
            continue
        i0 = int(math.floor((px[k] - r - x0) / dx))
        i1 = int(math.ceil((px[k] + r - x0) / dx))
        tot = 0.0
        opn = 0.0
        sx = 0.0
        sa = 0.0
        any_closed = False
        for i in range(i0, i1 + 1):
            ddx = px[k] - (x0 + i * dx)
            rr = abs(ddx)
            q = rr / lk
            if q >= 2.0:
                continue
            w, dw = _spline_shape(q)
            tot += w
            if closed[jj, min(max(i, 0), nx - 1)]:
                any_closed = True
                if rr > 0.0:
                    g = sig / (lk * lk) * dw / rr * dx
                    sx += g * ddx
                    sa -= g * rr * rr
            else:
                opn += w
        if not any_closed:
            continue
        if tot > 0.0:
            gam[k] = max(opn / tot, 0.25)
        gx[k] = sx
        ag[k] = sa


@njit(cache=True, parallel=True)
def wall_kernel_fraction(px, py, ell, x0, y0, dx, dy, closed, wall_dist, dim):
    """Kernel truncation by walls: open fraction of the support and the wall gradient sum.

    By quadrature over the node cells within each particle's support (nodes
    beyond the grid take the status of the nearest edge node). ``wall_dist`` is the
    distance (m) from each node to the nearest closed node: particles farther than
    their support from any wall are skipped at once.

    * ``gamma = sum_open W / sum_all W``: 1 away from walls, about 1/2 on a straight
      wall; the SPH height over the open part of the support is ``h / gamma``.
    * ``(gx, gy) = sum_closed dx dy grad_i W``: the wall cells acting as ghost
      particles that carry the particle's own height and pressure (a mirror
      wall); their pressure force is ``-2 P_i / (Omega_i h_i) (gx, gy)``.
    * ``ag = -sum_closed dx dy r dW/dr``: the ghosts' share of the grad-h sum
      alpha per unit height (alpha_i += h_i ag_i), so that Omega is the same on
      both sides of a wall.

    In 1-D mode (``dim == 1``, a strip along x) the quadrature runs along the
    node row of each particle's ``py`` with cell length ``dx`` (ghost mass per
    unit width ``h_i dx``) and the 1-D kernel; ``gy`` is zero.

    Returns
    -------
    gamma, gx, gy, ag : ndarray
    """
    ny, nx = closed.shape
    n = px.shape[0]
    gam = np.ones(n)
    gx = np.zeros(n)
    gy = np.zeros(n)
    ag = np.zeros(n)
    if dim == 1:
        _wall_fraction_1d(px, py, ell, x0, y0, dx, dy, closed, wall_dist, gam, gx, ag)
        return gam, gx, gy, ag
    sig = 10.0 / (7.0 * math.pi)
    for k in prange(n):
        lk = ell[k]
        r = 2.0 * lk
        inn = min(max(int(math.floor((px[k] - x0) / dx + 0.5)), 0), nx - 1)
        jnn = min(max(int(math.floor((py[k] - y0) / dy + 0.5)), 0), ny - 1)
        if wall_dist[jnn, inn] > r + 1.5 * max(dx, dy):
            continue
        i0 = int(math.floor((px[k] - r - x0) / dx))
        i1 = int(math.ceil((px[k] + r - x0) / dx))
        j0 = int(math.floor((py[k] - r - y0) / dy))
        j1 = int(math.ceil((py[k] + r - y0) / dy))
        any_closed = False
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                if closed[min(max(j, 0), ny - 1), min(max(i, 0), nx - 1)]:
                    any_closed = True
        if not any_closed:
            continue
        tot = 0.0
        opn = 0.0
        sx = 0.0
        sy = 0.0
        sa = 0.0
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                ddx = px[k] - (x0 + i * dx)
                ddy = py[k] - (y0 + j * dy)
                rr = math.sqrt(ddx * ddx + ddy * ddy)
                q = rr / lk
                if q >= 2.0:
                    continue
                w, dw = _spline_shape(q)
                tot += w
                if closed[min(max(j, 0), ny - 1), min(max(i, 0), nx - 1)]:
                    if rr > 0.0:
                        g = sig / (lk * lk * lk) * dw / rr * dx * dy
                        sx += g * ddx
                        sy += g * ddy
                        sa -= g * rr * rr
                else:
                    opn += w
        if tot > 0.0:
            gam[k] = max(opn / tot, 0.25)
        gx[k] = sx
        gy[k] = sy
        ag[k] = sa
    return gam, gx, gy, ag
