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
