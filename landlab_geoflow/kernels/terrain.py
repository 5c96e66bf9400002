"""Bed geometry kernels: nodal derivatives of a raster and bilinear sampling at points.

The raster is given as a C-ordered ``(nrows, ncols)`` array whose row 0 is the
southern row (Landlab node order), with origin ``(x0, y0)`` at node 0 and
spacings ``dx``, ``dy``. Nodal first derivatives are central differences
(second-order one-sided differences at grid edges and next to closed nodes);
nodal second derivatives are the standard three-point differences and the
cross derivative is the central difference of the nodal x-derivative. These
nodal values are then interpolated bilinearly to points (model-spec §8.2): the
analytic gradient of the bilinear patch is discontinuous and is not used.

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
def _d1(z, closed, j, i, dj, di, h):
    """First derivative along (dj, di) at node (j, i), avoiding closed nodes."""
    jp, ip, jm, im = j + dj, i + di, j - dj, i - di
    up = 0 <= jp < z.shape[0] and 0 <= ip < z.shape[1] and not closed[jp, ip]
    dn = 0 <= jm < z.shape[0] and 0 <= im < z.shape[1] and not closed[jm, im]
    if up and dn:
        return (z[jp, ip] - z[jm, im]) / (2.0 * h)
    if up:
        jpp, ipp = j + 2 * dj, i + 2 * di
        if 0 <= jpp < z.shape[0] and 0 <= ipp < z.shape[1] and not closed[jpp, ipp]:
            return (-3.0 * z[j, i] + 4.0 * z[jp, ip] - z[jpp, ipp]) / (2.0 * h)
        return (z[jp, ip] - z[j, i]) / h
    if dn:
        jmm, imm = j - 2 * dj, i - 2 * di
        if 0 <= jmm < z.shape[0] and 0 <= imm < z.shape[1] and not closed[jmm, imm]:
            return (3.0 * z[j, i] - 4.0 * z[jm, im] + z[jmm, imm]) / (2.0 * h)
        return (z[j, i] - z[jm, im]) / h
    return 0.0


@njit(cache=True)
def _d2(z, closed, j, i, dj, di, h):
    """Second derivative along (dj, di) at node (j, i), avoiding closed nodes."""
    ny, nx = z.shape
    jp, ip, jm, im = j + dj, i + di, j - dj, i - di
    up = 0 <= jp < ny and 0 <= ip < nx and not closed[jp, ip]
    dn = 0 <= jm < ny and 0 <= im < nx and not closed[jm, im]
    if up and dn:
        return (z[jp, ip] - 2.0 * z[j, i] + z[jm, im]) / (h * h)
    if up:
        jpp, ipp = j + 2 * dj, i + 2 * di
        if 0 <= jpp < ny and 0 <= ipp < nx and not closed[jpp, ipp]:
            return (z[j, i] - 2.0 * z[jp, ip] + z[jpp, ipp]) / (h * h)
        return 0.0
    if dn:
        jmm, imm = j - 2 * dj, i - 2 * di
        if 0 <= jmm < ny and 0 <= imm < nx and not closed[jmm, imm]:
            return (z[j, i] - 2.0 * z[jm, im] + z[jmm, imm]) / (h * h)
        return 0.0
    return 0.0


@njit(cache=True, parallel=True)
def nodal_bed_derivatives(z, closed, dx, dy):
    """Nodal gradient and Hessian of a raster.

    Parameters
    ----------
    z : ndarray of float64, shape (nrows, ncols)
        Elevation at nodes, row 0 south.
    closed : ndarray of bool, shape (nrows, ncols)
        True at closed (wall / nodata) nodes, whose values are never read.
    dx, dy : float
        Node spacings.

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
    >>> np.allclose(zx, 2.0 + x), np.allclose(zy, -3.0), np.allclose(zxx, 1.0)
    (True, True, True)
    """
    ny, nx = z.shape
    zx = np.zeros((ny, nx))
    zy = np.zeros((ny, nx))
    zxx = np.zeros((ny, nx))
    zxy = np.zeros((ny, nx))
    zyy = np.zeros((ny, nx))
    for j in prange(ny):
        for i in range(nx):
            if closed[j, i]:
                continue
            zx[j, i] = _d1(z, closed, j, i, 0, 1, dx)
            zy[j, i] = _d1(z, closed, j, i, 1, 0, dy)
            zxx[j, i] = _d2(z, closed, j, i, 0, 1, dx)
            zyy[j, i] = _d2(z, closed, j, i, 1, 0, dy)
    for j in prange(ny):
        for i in range(nx):
            if closed[j, i]:
                continue
            zxy[j, i] = _d1(zx, closed, j, i, 1, 0, dy)
    return zx, zy, zxx, zxy, zyy


@njit(cache=True)
def bilinear_weights(px, py, x0, y0, dx, dy, ny, nx, closed):
    """Cell indices, renormalised weights and flag for one point.

    Returns ``(j, i, w00, w10, w01, w11, flag)`` where the weights belong to
    nodes (j, i), (j, i+1), (j+1, i), (j+1, i+1); weights of closed nodes are
    zero and the rest renormalised to sum to one (all zero if none is open).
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
    if not (fx >= 0.0 and fx <= nx - 1.0 and fy >= 0.0 and fy <= ny - 1.0):
        flag = FLAG_OUTSIDE
        if not np.isfinite(fx):
            fx = 0.0
        if not np.isfinite(fy):
            fy = 0.0
        fx = min(max(fx, 0.0), nx - 1.0)
        fy = min(max(fy, 0.0), ny - 1.0)
    i = min(int(math.floor(fx)), nx - 2) if nx > 1 else 0
    j = min(int(math.floor(fy)), ny - 2) if ny > 1 else 0
    tx = fx - i if nx > 1 else 0.0
    ty = fy - j if ny > 1 else 0.0
    i1 = min(i + 1, nx - 1)
    j1 = min(j + 1, ny - 1)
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
    return j, i, w00, w10, w01, w11, flag


@njit(cache=True)
def _interp(a, j, i, w00, w10, w01, w11):
    nx = a.shape[1]
    ny = a.shape[0]
    i1 = min(i + 1, nx - 1)
    j1 = min(j + 1, ny - 1)
    return w00 * a[j, i] + w10 * a[j, i1] + w01 * a[j1, i] + w11 * a[j1, i1]


@njit(cache=True, parallel=True)
def sample_bed(px, py, x0, y0, dx, dy, z, zx, zy, zxx, zxy, zyy, closed):
    """Bilinearly interpolate elevation, gradient and Hessian to points.

    Parameters
    ----------
    px, py : ndarray of float64
        Point coordinates.
    x0, y0, dx, dy : float
        Grid origin (node 0) and spacings.
    z, zx, zy, zxx, zxy, zyy : ndarray, shape (nrows, ncols)
        Nodal elevation and derivatives (from :func:`nodal_bed_derivatives`).
    closed : ndarray of bool, shape (nrows, ncols)

    Returns
    -------
    out : ndarray of float64, shape (6, n)
        Rows b, b_x, b_y, b_xx, b_xy, b_yy (each row contiguous).
    flag : ndarray of int8, shape (n,)
        ``FLAG_OK``, ``FLAG_OUTSIDE`` or ``FLAG_CLOSED``.
    """
    n = px.shape[0]
    ny, nx = z.shape
    out = np.zeros((6, n))
    flag = np.zeros(n, dtype=np.int8)
    for k in prange(n):
        j, i, w00, w10, w01, w11, f = bilinear_weights(px[k], py[k], x0, y0, dx, dy, ny, nx, closed)
        flag[k] = f
        out[0, k] = _interp(z, j, i, w00, w10, w01, w11)
        out[1, k] = _interp(zx, j, i, w00, w10, w01, w11)
        out[2, k] = _interp(zy, j, i, w00, w10, w01, w11)
        out[3, k] = _interp(zxx, j, i, w00, w10, w01, w11)
        out[4, k] = _interp(zxy, j, i, w00, w10, w01, w11)
        out[5, k] = _interp(zyy, j, i, w00, w10, w01, w11)
    return out, flag


@njit(cache=True, parallel=True)
def bed_normal_and_gravity(bx, by, bxx, bxy, byy, u, v, g):
    """Unit upward bed normal and the bed-normal gravity g_eff (model-spec §8.2).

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
