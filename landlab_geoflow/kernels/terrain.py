"""Bed geometry kernels: nodal derivatives of a raster and C¹ sampling at points.

The raster is given as a C-ordered ``(nrows, ncols)`` array whose row 0 is the
southern row (Landlab node order), with origin ``(x0, y0)`` at node 0 and
spacings ``dx``, ``dy``; it may be periodic in x and/or y (Landlab LOOPED
edges: the period is ``ncols * dx``, the cell between the last and the first
node column closes the ring).

Nodal derivatives are fourth-order central differences where the surface is
smooth on a seven-node stencil (every fourth difference of z at nodes i-1..i+1 at
most half the largest neighbouring second difference), and fall back to
second-order central differences at kinks of the curvature, on rough ground and
three nodes from grid edges and closed nodes, then to one-sided differences.
Interior slopes are limited as for a monotone Hermite interpolant (zero at local
extrema and plateau edges, at most three times the smaller adjacent secant), so
the patches add no pits or bumps between nodes. The cross derivative is the same
difference, along y, of the nodal x-derivative (not limited).

Points are sampled with a bicubic Hermite patch per cell built on the nodal
values z, z_x, z_y and z_xy: elevation and gradient are one C¹ function and its
exact gradient, so the bed force is the gradient of a potential (the lake at rest
stays at rest, V11 in docs/flow.md; a bilinear interpolation of nodal gradients is not
a gradient and is not well balanced). The Hessian (used only in the curvature
term of g_eff) is the bilinear interpolation of the nodal second differences.
In a cell with a closed corner every quantity falls back to the bilinear
interpolation over the open corners; elevation and gradient also fall back to
bilinear in cells that :func:`hermite_cells` rejects (next to a kink of the
curvature where the patch's slope would overshoot, or where the patch leaves
its corners' elevation range, which also happens where a true peak or pit lies
inside a cell rather than at a node).

Sampling flags
--------------
``FLAG_OK`` (0)
    Inside the grid, every node with non-zero bilinear weight is open.
``FLAG_OUTSIDE`` (1)
    Outside the span of the grid's nodes. Values are those of the nearest
    point on the grid boundary (never NaN).
``FLAG_CLOSED`` (2)
    At least one node with non-zero weight is closed. Values are the
    weight-renormalised average over the open nodes (0 if none is open).
"""

import math

import numpy as np
from numba import njit, prange

FLAG_OK = 0
FLAG_OUTSIDE = 1
FLAG_CLOSED = 2


@njit(cache=True)
def _node(closed, j, i, perx, pery):
    """Flat index of node (j, i) wrapped on periodic axes, or -1 if absent or closed."""
    ny, nx = closed.shape
    jj = np.int64(j)
    ii = np.int64(i)
    if perx:
        ii = ii % nx
    if pery:
        jj = jj % ny
    if jj < 0 or jj >= ny or ii < 0 or ii >= nx or closed[jj, ii]:
        return -1
    return jj * nx + ii


# a node's fourth-order differences are used only where the surface is smooth on
# the stencil: at each of the nodes i-1, i, i+1 the fourth difference of z is at
# most this fraction of the largest neighbouring second difference (a kink in the
# curvature, e.g. where an arc meets a plane, or DEM noise fails the test)
_SMOOTH_RATIO = 0.5


@njit(cache=True)
def _stencil(closed, j, i, dj, di, perx, pery, out):
    """Flat indices of nodes i-3..i+3 along (dj, di) into ``out`` (-1 if absent/closed)."""
    for k in range(7):
        out[k] = _node(closed, j + (k - 3) * dj, i + (k - 3) * di, perx, pery)


@njit(cache=True)
def _smooth(zf, st):
    """Whether the seven-node stencil ``st`` is open and smooth (see _SMOOTH_RATIO)."""
    for k in range(7):
        if st[k] < 0:
            return False
    for c in range(2, 5):  # nodes i-1, i, i+1
        sm = zf[st[c - 2]] - 2.0 * zf[st[c - 1]] + zf[st[c]]
        s0 = zf[st[c - 1]] - 2.0 * zf[st[c]] + zf[st[c + 1]]
        sp = zf[st[c]] - 2.0 * zf[st[c + 1]] + zf[st[c + 2]]
        d4 = sp - 2.0 * s0 + sm
        big = max(abs(sm), max(abs(s0), abs(sp)))
        if abs(d4) > _SMOOTH_RATIO * big:
            return False
    return True


@njit(cache=True)
def _d1(zf, closed, j, i, dj, di, h, perx, pery, st, limit):
    """First derivative along (dj, di) at node (j, i), avoiding closed nodes.

    Fourth-order central where the seven-node stencil is open and smooth, else
    second-order central, else second- or first-order one-sided. ``st`` is a
    scratch array of seven ints. With ``limit`` an interior slope is limited as
    for a monotone cubic Hermite interpolant (Fritsch & Carlson 1980): zero where
    the two adjacent secants differ in sign or one is zero (local extrema,
    plateau edges: no spurious pits or bumps in the patches), otherwise at most
    three times the smaller secant.
    """
    _stencil(closed, j, i, dj, di, perx, pery, st)
    m2, m1, c, p1, p2 = st[1], st[2], st[3], st[4], st[5]
    if p1 >= 0 and m1 >= 0:
        if _smooth(zf, st):
            d = (8.0 * (zf[p1] - zf[m1]) - (zf[p2] - zf[m2])) / (12.0 * h)
        else:
            d = (zf[p1] - zf[m1]) / (2.0 * h)
        if limit:
            sl = (zf[c] - zf[m1]) / h
            sr = (zf[p1] - zf[c]) / h
            if sl * sr <= 0.0:
                return 0.0
            cap = 3.0 * min(abs(sl), abs(sr))
            if abs(d) > cap:
                d = cap if d > 0.0 else -cap
        return d
    if p1 >= 0:
        if p2 >= 0:
            return (-3.0 * zf[c] + 4.0 * zf[p1] - zf[p2]) / (2.0 * h)
        return (zf[p1] - zf[c]) / h
    if m1 >= 0:
        if m2 >= 0:
            return (3.0 * zf[c] - 4.0 * zf[m1] + zf[m2]) / (2.0 * h)
        return (zf[c] - zf[m1]) / h
    return 0.0


@njit(cache=True)
def _d2(zf, closed, j, i, dj, di, h, perx, pery, st):
    """Second derivative along (dj, di) at node (j, i), avoiding closed nodes.

    Fourth-order central where the seven-node stencil is open and smooth, else
    the three-point central difference, else the one-sided three-point
    difference (0 if none).
    """
    _stencil(closed, j, i, dj, di, perx, pery, st)
    m2, m1, c, p1, p2 = st[1], st[2], st[3], st[4], st[5]
    if p1 >= 0 and m1 >= 0:
        if _smooth(zf, st):
            s = 16.0 * (zf[p1] + zf[m1]) - (zf[p2] + zf[m2]) - 30.0 * zf[c]
            return s / (12.0 * h * h)
        return (zf[p1] - 2.0 * zf[c] + zf[m1]) / (h * h)
    if p1 >= 0 and p2 >= 0:
        return (zf[c] - 2.0 * zf[p1] + zf[p2]) / (h * h)
    if m1 >= 0 and m2 >= 0:
        return (zf[c] - 2.0 * zf[m1] + zf[m2]) / (h * h)
    return 0.0


@njit(cache=True, parallel=True)
def nodal_bed_derivatives(z, closed, dx, dy, perx=False, pery=False):
    """Nodal gradient and Hessian of a raster.

    Parameters
    ----------
    z : ndarray of float64, shape (nrows, ncols)
        Elevation at nodes, row 0 south.
    closed : ndarray of bool, shape (nrows, ncols)
        True at closed (wall / nodata) nodes, whose values are never read.
    dx, dy : float
        Node spacings.
    perx, pery : bool
        Periodic (looped) in x, in y.

    Returns
    -------
    zx, zy, zxx, zxy, zyy : ndarray of float64, shape (nrows, ncols)
        Zero at closed nodes.

    Examples
    --------
    >>> import numpy as np
    >>> y, x = np.mgrid[0:4, 0:5].astype(float)
    >>> z = 2.0 * x - 3.0 * y + 0.5 * x * x
    >>> zx, zy, zxx, zxy, zyy = nodal_bed_derivatives(z, np.zeros(z.shape, bool), 1.0, 1.0)
    >>> err = [np.abs(zx - (2.0 + x)).max(), np.abs(zy + 3.0).max(), np.abs(zxx - 1.0).max()]
    >>> [round(float(e), 12) for e in err]  # exact on a quadratic
    [0.0, 0.0, 0.0]
    """
    ny, nx = z.shape
    zf = z.reshape(-1)
    zx = np.zeros((ny, nx))
    zy = np.zeros((ny, nx))
    zxx = np.zeros((ny, nx))
    zxy = np.zeros((ny, nx))
    zyy = np.zeros((ny, nx))
    for j in prange(ny):
        st = np.empty(7, dtype=np.int64)
        for i in range(nx):
            if closed[j, i]:
                continue
            zx[j, i] = _d1(zf, closed, j, i, 0, 1, dx, perx, pery, st, True)
            zy[j, i] = _d1(zf, closed, j, i, 1, 0, dy, perx, pery, st, True)
            zxx[j, i] = _d2(zf, closed, j, i, 0, 1, dx, perx, pery, st)
            zyy[j, i] = _d2(zf, closed, j, i, 1, 0, dy, perx, pery, st)
    zxf = zx.reshape(-1)
    for j in prange(ny):
        st = np.empty(7, dtype=np.int64)
        for i in range(nx):
            if closed[j, i]:
                continue
            zxy[j, i] = _d1(zxf, closed, j, i, 1, 0, dy, perx, pery, st, False)
    return zx, zy, zxx, zxy, zyy


@njit(cache=True)
def _edge_ok(zf, closed, j, i, dj, di, h, perx, pery, slope, st):
    """Whether the Hermite gradient along the cell edge from node (j, i) to the next
    node along (dj, di) keeps the shape of the data.

    Checked only next to a node where the surface is not smooth (a kink in the
    curvature, rough ground): where the secants of the edge and of its two
    neighbouring edges are monotone (locally convex or concave data), the
    Hermite slope along the edge must be monotone too, i.e. the edge's secant
    lies between (2 s0 + s1) / 3 and (s0 + 2 s1) / 3 of the nodal slopes.
    """
    a = _node(closed, j, i, perx, pery)
    b = _node(closed, j + dj, i + di, perx, pery)
    am = _node(closed, j - dj, i - di, perx, pery)
    bp = _node(closed, j + 2 * dj, i + 2 * di, perx, pery)
    if a < 0 or b < 0 or am < 0 or bp < 0:
        return True
    _stencil(closed, j, i, dj, di, perx, pery, st)
    smooth_a = _smooth(zf, st)
    _stencil(closed, j + dj, i + di, dj, di, perx, pery, st)
    if smooth_a and _smooth(zf, st):
        return True
    sl = (zf[a] - zf[am]) / h
    sc = (zf[b] - zf[a]) / h
    sr = (zf[bp] - zf[b]) / h
    eps = 1e-9 * (abs(sl) + abs(sc) + abs(sr))  # secants equal to round-off count as monotone
    if not ((sl <= sc + eps and sc <= sr + eps) or (sl >= sc - eps and sc >= sr - eps)):
        return True
    s0 = slope[a]
    s1 = slope[b]
    lo = min((2.0 * s0 + s1) / 3.0, (s0 + 2.0 * s1) / 3.0)
    hi = max((2.0 * s0 + s1) / 3.0, (s0 + 2.0 * s1) / 3.0)
    return lo - eps <= sc and sc <= hi + eps


@njit(cache=True)
def _within_corners(z, zx, zy, zxy, closed, j, i, dx, dy, perx, pery):
    """Whether the Hermite patch of cell (j, i) stays within its corners' elevation range.

    Checked at 8 x 8 interior points: a patch that dips below or rises above all
    four corners invents a pit or a bump that no data supports (rough DEMs).
    Cells with a missing or closed corner return True (they are bilinear anyway).
    """
    ny, nx = z.shape
    j1 = (j + 1) % ny if pery else j + 1
    i1 = (i + 1) % nx if perx else i + 1
    if j1 >= ny or i1 >= nx:
        return True
    if closed[j, i] or closed[j, i1] or closed[j1, i] or closed[j1, i1]:
        return True
    lo = min(min(z[j, i], z[j, i1]), min(z[j1, i], z[j1, i1]))
    hi = max(max(z[j, i], z[j, i1]), max(z[j1, i], z[j1, i1]))
    eps = 1e-9 * (hi - lo + abs(hi) + abs(lo))
    for a in range(8):
        for b in range(8):
            tx = (a + 0.5) / 8.0
            ty = (b + 0.5) / 8.0
            v, _, _ = _bicubic(z, zx, zy, zxy, j, i, j1, i1, tx, ty, dx, dy)
            if v < lo - eps or v > hi + eps:
                return False
    return True


@njit(cache=True, parallel=True)
def hermite_cells(z, zx, zy, zxy, closed, dx, dy, perx=False, pery=False):
    """Cells where the bicubic Hermite patch is used (True) or the bilinear fallback.

    A cell (j, i), between nodes j, j + 1 and i, i + 1 (wrapped on periodic
    axes), falls back to the bilinear interpolation of the nodal values when
    the Hermite gradient along one of its four edges would not keep the
    monotone shape of locally convex or concave data next to a kink of the
    curvature (see :func:`_edge_ok`): there the patch would add a spurious
    overshoot of the slope (e.g. 0.3 % where a 22-degree plane meets an arc);
    and where the patch leaves the elevation range of its four corners (a pit or
    a bump that no data supports, :func:`_within_corners`).

    Returns
    -------
    ndarray of bool, shape (nrows, ncols)
        Entry (j, i) for the cell whose lower-left node is (j, i); the last
        row / column is meaningful only on periodic axes.
    """
    ny, nx = z.shape
    zf = z.reshape(-1)
    sx = zx.reshape(-1)
    sy = zy.reshape(-1)
    ok = np.ones((ny, nx), dtype=np.bool_)
    for j in prange(ny):
        st = np.empty(7, dtype=np.int64)
        for i in range(nx):
            good = True
            for k in range(2):
                if good and not _edge_ok(zf, closed, j + k, i, 0, 1, dx, perx, pery, sx, st):
                    good = False
                if good and not _edge_ok(zf, closed, j, i + k, 1, 0, dy, perx, pery, sy, st):
                    good = False
            if good:
                good = _within_corners(z, zx, zy, zxy, closed, j, i, dx, dy, perx, pery)
            ok[j, i] = good
    return ok


@njit(cache=True, inline="always")
def _axis_cell(f, n, per):
    """Along one axis: cell index, next index (wrapped if periodic), position in the
    cell, and whether ``f`` (in node units) was outside the nodes' span (clamped)."""
    out = False
    if per:
        f = f - n * math.floor(f / n)
        i = min(int(math.floor(f)), n - 1)
        i1 = (i + 1) % n
    else:
        if not (f >= 0.0 and f <= n - 1.0):
            out = True
            f = min(max(f, 0.0), n - 1.0)
        i = min(int(math.floor(f)), n - 2) if n > 1 else 0
        i1 = min(i + 1, n - 1)
    t = f - i if (n > 1 or per) else 0.0
    return i, i1, t, out


@njit(cache=True)
def cell_weights(px, py, x0, y0, dx, dy, ny, nx, closed, perx, pery):
    """Cell of one point, its local coordinates, bilinear weights and flag.

    Returns ``(j, i, j1, i1, tx, ty, w00, w10, w01, w11, flag)``: the cell's
    corner nodes are (j, i), (j, i1), (j1, i), (j1, i1) (``i1 = i + 1``, wrapped
    on a periodic axis), ``tx, ty`` in [0, 1] the position in the cell, and the
    weights belong to the four corners in that order; weights of closed nodes
    are zero and the rest renormalised to sum to one (all zero if none is open).
    """
    flag = FLAG_OK
    fx = (px - x0) / dx
    fy = (py - y0) / dy
    # points within 1e-9 cells of a node line sit on it (round-off must not make a
    # point on an open node "touch" the closed node next to it)
    rx = math.floor(fx + 0.5)
    ry = math.floor(fy + 0.5)
    if abs(fx - rx) < 1e-9:
        fx = rx
    if abs(fy - ry) < 1e-9:
        fy = ry
    if not np.isfinite(fx) or not np.isfinite(fy):
        flag = FLAG_OUTSIDE
        if not np.isfinite(fx):
            fx = 0.0
        if not np.isfinite(fy):
            fy = 0.0
    i, i1, tx, outx = _axis_cell(fx, nx, perx)
    j, j1, ty, outy = _axis_cell(fy, ny, pery)
    if outx or outy:
        flag = FLAG_OUTSIDE
    w00 = (1.0 - tx) * (1.0 - ty)
    w10 = tx * (1.0 - ty)
    w01 = (1.0 - tx) * ty
    w11 = tx * ty
    bad = False
    if closed[j, i] and w00 > 0.0:
        w00 = 0.0
        bad = True
    if closed[j, i1] and w10 > 0.0:
        w10 = 0.0
        bad = True
    if closed[j1, i] and w01 > 0.0:
        w01 = 0.0
        bad = True
    if closed[j1, i1] and w11 > 0.0:
        w11 = 0.0
        bad = True
    if bad:
        flag = FLAG_CLOSED
        s = w00 + w10 + w01 + w11
        if s > 0.0:
            w00 /= s
            w10 /= s
            w01 /= s
            w11 /= s
    return j, i, j1, i1, tx, ty, w00, w10, w01, w11, flag


@njit(cache=True)
def bilinear_weights(px, py, x0, y0, dx, dy, ny, nx, closed):
    """Cell indices, renormalised weights and flag for one point (non-periodic).

    Returns ``(j, i, w00, w10, w01, w11, flag)`` where the weights belong to
    nodes (j, i), (j, i+1), (j+1, i), (j+1, i+1); weights of closed nodes are
    zero and the rest renormalised to sum to one (all zero if none is open).
    """
    j, i, _, _, _, _, w00, w10, w01, w11, flag = cell_weights(
        px, py, x0, y0, dx, dy, ny, nx, closed, False, False
    )
    return j, i, w00, w10, w01, w11, flag


@njit(cache=True)
def _hermite(t):
    """Cubic Hermite basis on [0, 1] and its derivative.

    Returns ``(h0, h1, g0, g1, d0, d1, e0, e1)``: value bases h0 (value 1 at
    t = 0), h1 (at t = 1), slope bases g0, g1, and their derivatives d0, d1,
    e0, e1 with respect to t.
    """
    t2 = t * t
    t3 = t2 * t
    h1 = 3.0 * t2 - 2.0 * t3
    h0 = 1.0 - h1
    g0 = t3 - 2.0 * t2 + t
    g1 = t3 - t2
    d1 = 6.0 * (t - t2)
    d0 = -d1
    e0 = 3.0 * t2 - 4.0 * t + 1.0
    e1 = 3.0 * t2 - 2.0 * t
    return h0, h1, g0, g1, d0, d1, e0, e1


@njit(cache=True)
def _corner(z, zx, zy, zxy, jj, ii, zr, dx, dy, hx, gx, dhx, dgx, hy, gy, dhy, dgy):
    """One corner's share of the patch value and of its t-derivatives.

    The corner is node (jj, ii), its value taken relative to ``zr`` and its slopes
    scaled by dx, dy, dx dy; ``h, g`` are its value and slope bases along each
    axis, ``dh, dg`` their derivatives.
    """
    f = z[jj, ii] - zr
    fx = zx[jj, ii] * dx
    fy = zy[jj, ii] * dy
    fxy = zxy[jj, ii] * dx * dy
    val = f * hx * hy + fx * gx * hy + fy * hx * gy + fxy * gx * gy
    dtx = f * dhx * hy + fx * dgx * hy + fy * dhx * gy + fxy * dgx * gy
    dty = f * hx * dhy + fx * gx * dhy + fy * hx * dgy + fxy * gx * dgy
    return val, dtx, dty


@njit(cache=True)
def _bicubic(z, zx, zy, zxy, j, i, j1, i1, tx, ty, dx, dy):
    """Value and gradient at (tx, ty) of the bicubic Hermite patch on one cell."""
    a0, a1, ag0, ag1, da0, da1, dag0, dag1 = _hermite(tx)
    b0, b1, bg0, bg1, db0, db1, dbg0, dbg1 = _hermite(ty)
    # values relative to the first corner: the value bases sum to one and their
    # derivatives to zero, so this is exact and keeps round-off at the slope's scale
    zr = z[j, i]
    d = (z, zx, zy, zxy)
    v00, x00, y00 = _corner(*d, j, i, zr, dx, dy, a0, ag0, da0, dag0, b0, bg0, db0, dbg0)
    v10, x10, y10 = _corner(*d, j, i1, zr, dx, dy, a1, ag1, da1, dag1, b0, bg0, db0, dbg0)
    v01, x01, y01 = _corner(*d, j1, i, zr, dx, dy, a0, ag0, da0, dag0, b1, bg1, db1, dbg1)
    v11, x11, y11 = _corner(*d, j1, i1, zr, dx, dy, a1, ag1, da1, dag1, b1, bg1, db1, dbg1)
    val = zr + (v00 + v10 + v01 + v11)
    return val, (x00 + x10 + x01 + x11) / dx, (y00 + y10 + y01 + y11) / dy


@njit(cache=True, parallel=True)
def sample_bed(
    px, py, x0, y0, dx, dy, z, zx, zy, zxx, zxy, zyy, closed, hcell, perx=False, pery=False
):
    """Elevation, gradient and Hessian of the bed at points.

    Elevation and gradient come from the bicubic Hermite patch of the point's
    cell (C¹ across cells), the Hessian from the bilinear interpolation of the
    nodal second derivatives; in a cell with a closed corner all six are the
    renormalised bilinear interpolation over the open corners, and in a cell
    that ``hcell`` marks False (:func:`hermite_cells`) elevation and gradient
    are bilinear.

    Parameters
    ----------
    px, py : ndarray of float64
        Point coordinates.
    x0, y0, dx, dy : float
        Grid origin (node 0) and spacings.
    z, zx, zy, zxx, zxy, zyy : ndarray, shape (nrows, ncols)
        Nodal elevation and derivatives (from :func:`nodal_bed_derivatives`).
    closed : ndarray of bool, shape (nrows, ncols)
    hcell : ndarray of bool, shape (nrows, ncols)
        Cells that use the Hermite patch (from :func:`hermite_cells`).
    perx, pery : bool
        Periodic (looped) in x, in y.

    Returns
    -------
    out : ndarray of float64, shape (6, n)
        Rows b, b_x, b_y, b_xx, b_xy, b_yy (each row contiguous).
    flag : ndarray of int8, shape (n,)
        ``FLAG_OK``, ``FLAG_OUTSIDE`` or ``FLAG_CLOSED``.

    Examples
    --------
    A cubic is reproduced exactly where the fourth-order nodal differences are:

    >>> import numpy as np
    >>> y, x = np.mgrid[0:10, 0:10].astype(float)
    >>> f = lambda x, y: 0.1 * x**3 + x * y + 0.5 * y * y
    >>> closed = np.zeros(x.shape, bool)
    >>> d = nodal_bed_derivatives(f(x, y), closed, 1.0, 1.0)
    >>> hcell = hermite_cells(f(x, y), d[0], d[1], d[3], closed, 1.0, 1.0)
    >>> out, flag = sample_bed(np.array([4.3]), np.array([4.6]), 0.0, 0.0, 1.0, 1.0,
    ...                        f(x, y), *d, closed, hcell)
    >>> round(float(out[0, 0]), 6), round(f(4.3, 4.6), 6)  # elevation
    (38.3107, 38.3107)
    >>> round(float(out[1, 0]), 6), round(0.3 * 4.3**2 + 4.6, 6)  # x slope
    (10.147, 10.147)
    """
    n = px.shape[0]
    ny, nx = z.shape
    out = np.zeros((6, n))
    flag = np.zeros(n, dtype=np.int8)
    for k in prange(n):
        j, i, j1, i1, tx, ty, w00, w10, w01, w11, f = cell_weights(
            px[k], py[k], x0, y0, dx, dy, ny, nx, closed, perx, pery
        )
        flag[k] = f
        if f == FLAG_CLOSED or not hcell[j, i]:
            out[0, k] = w00 * z[j, i] + w10 * z[j, i1] + w01 * z[j1, i] + w11 * z[j1, i1]
            out[1, k] = w00 * zx[j, i] + w10 * zx[j, i1] + w01 * zx[j1, i] + w11 * zx[j1, i1]
            out[2, k] = w00 * zy[j, i] + w10 * zy[j, i1] + w01 * zy[j1, i] + w11 * zy[j1, i1]
        else:
            out[0, k], out[1, k], out[2, k] = _bicubic(z, zx, zy, zxy, j, i, j1, i1, tx, ty, dx, dy)
        out[3, k] = w00 * zxx[j, i] + w10 * zxx[j, i1] + w01 * zxx[j1, i] + w11 * zxx[j1, i1]
        out[4, k] = w00 * zxy[j, i] + w10 * zxy[j, i1] + w01 * zxy[j1, i] + w11 * zxy[j1, i1]
        out[5, k] = w00 * zyy[j, i] + w10 * zyy[j, i1] + w01 * zyy[j1, i] + w11 * zyy[j1, i1]
    return out, flag


@njit(cache=True, parallel=True)
def bed_normal_and_gravity(bx, by, bxx, bxy, byy, u, v, g):
    """Unit upward bed normal and the bed-normal gravity g_eff (docs/flow.md, Terrain).

    ``g_eff = (g + w·K·w) / (1 + |∇b|²)``, clamped at zero, where ``w = (u, v)``
    is the horizontal velocity and ``K`` the Hessian. With ``u = v = 0`` this is
    ``g cos²θ`` on a plane of slope θ, the factor that converts vertical
    heights into bed-normal stress (``ρ g_eff h_v = ρ g cosθ h_n``).

    Returns
    -------
    nx, ny, nz, g_eff : ndarray of float64
    """
    n = bx.shape[0]
    nxo = np.empty(n)
    nyo = np.empty(n)
    nzo = np.empty(n)
    geff = np.empty(n)
    for k in prange(n):
        s2 = 1.0 + bx[k] * bx[k] + by[k] * by[k]
        inv = 1.0 / math.sqrt(s2)
        nxo[k] = -bx[k] * inv
        nyo[k] = -by[k] * inv
        nzo[k] = inv
        curv = u[k] * u[k] * bxx[k] + 2.0 * u[k] * v[k] * bxy[k] + v[k] * v[k] * byy[k]
        ge = (g + curv) / s2
        geff[k] = ge if ge > 0.0 else 0.0
    return nxo, nyo, nzo, geff
