"""Conservative particle <-> node transfer by bilinear (cloud-in-cell) weights.

Each particle's quantity is shared among the four nodes of the raster cell it
lies in, with the bilinear weights of :func:`~landlab_geoflow.kernels.terrain.bilinear_weights`
(closed nodes get no share; the others are renormalised). The weights of one
particle sum to one, so the node totals reproduce the particle total to
round-off. The same weights, read the other way round, distribute node volumes
onto a particle lattice when particles are seeded.
"""

import numpy as np
from numba import njit

from .terrain import FLAG_OUTSIDE, bilinear_weights


@njit(cache=True, inline="always")
def _corners(px, py, x0, y0, dx, dy, ny, nx, closed):
    """Flat indices ``j * nx + i`` of the four nodes of a point's cell, their bilinear
    weights and whether the point can be placed (inside the grid, one open node)."""
    j, i, w00, w10, w01, w11, flag = bilinear_weights(px, py, x0, y0, dx, dy, ny, nx, closed)
    ok = flag != FLAG_OUTSIDE and w00 + w10 + w01 + w11 != 0.0
    i1 = min(i + 1, nx - 1)
    j1 = min(j + 1, ny - 1)
    return (j * nx + i, j * nx + i1, j1 * nx + i, j1 * nx + i1), (w00, w10, w01, w11), ok


@njit(cache=True)
def scatter_columns_to_slots(px, py, q, x0, y0, dx, dy, closed, slot, out):
    """Add each column of ``q`` to the nodes around the particles, node ``n`` at
    ``out[:, slot[n]]`` (in place; an empty ``slot`` is the identity).

    Parameters
    ----------
    px, py : ndarray of float64, shape (n,)
        Particle positions.
    q : ndarray of float64, shape (n, k)
        The extensive quantities to transfer (a volume, or volume times a property).
    x0, y0, dx, dy : float
        Grid origin and spacings.
    closed : ndarray of bool, shape (nrows, ncols)
    slot : ndarray of int64, shape (nrows * ncols,) or (0,)
        Column of ``out`` of each flat node index (-1: the node is not held).
    out : ndarray of float64, shape (k, m)
        Accumulators (node totals, same units as the columns of q).

    Returns
    -------
    int
        Number of particles that could not be placed (outside the grid, with all
        four nodes closed, or a node not held); their quantities are not added.

    Examples
    --------
    >>> import numpy as np
    >>> slot = np.full(9, -1)
    >>> slot[[3, 4]] = [0, 1]  # only the nodes (1, 0) and (1, 1) are held
    >>> out = np.zeros((1, 2))
    >>> lost = scatter_columns_to_slots(np.array([0.5]), np.array([1.0]), np.array([[2.0]]),
    ...                                 0.0, 0.0, 1.0, 1.0, np.zeros((3, 3), bool), slot, out)
    >>> lost, out.tolist()
    (0, [[1.0, 1.0]])
    """
    ny, nx = closed.shape
    nq = q.shape[1]
    direct = slot.shape[0] == 0
    lost = 0
    for k in range(px.shape[0]):
        nodes, w, ok = _corners(px[k], py[k], x0, y0, dx, dy, ny, nx, closed)
        if ok and not direct:
            for c in range(4):
                ok = ok and (w[c] == 0.0 or slot[nodes[c]] >= 0)
        if not ok:
            lost += 1
            continue
        for c in range(4):
            if w[c] != 0.0:
                col = nodes[c] if direct else slot[nodes[c]]
                for v in range(nq):
                    out[v, col] += w[c] * q[k, v]
    return lost


@njit(cache=True)
def scatter_columns_to_nodes(px, py, q, x0, y0, dx, dy, closed, out):
    """Add each column of ``q`` to the nodes around the particles (in place).

    One pass for several quantities: the bilinear weights of a particle are
    computed once for all columns. Parameters and return value as
    :func:`scatter_columns_to_slots` with every node held, ``out`` of shape
    ``(k, nrows, ncols)`` (C-contiguous).

    Examples
    --------
    >>> import numpy as np
    >>> out = np.zeros((2, 3, 3))
    >>> q = np.array([[2.0, 6.0]])
    >>> lost = scatter_columns_to_nodes(np.array([0.5]), np.array([1.0]), q,
    ...                                 0.0, 0.0, 1.0, 1.0, np.zeros((3, 3), bool), out)
    >>> lost, out[0, 1, :2].tolist(), out[1].sum()
    (0, [1.0, 1.0], 6.0)
    """
    ny, nx = closed.shape
    flat = out.reshape((out.shape[0], ny * nx))
    return scatter_columns_to_slots(px, py, q, x0, y0, dx, dy, closed,
                                    np.zeros(0, dtype=np.int64), flat)  # fmt: skip


@njit(cache=True, inline="always")
def _new_slot(node, m, slot, nodes, tot):
    """Give ``node`` the next slot ``m`` (totals zero); returns the slot after it."""
    slot[node] = m
    nodes[m] = node
    for v in range(tot.shape[0]):
        tot[v, m] = 0.0
    return m + 1


@njit(cache=True)
def gather_to_nodes(px, py, q, split, x0, y0, dx, dy, closed, prev, slot):
    """Node totals of two particle sets in one pass, at the nodes they reach.

    Particles ``[0, split)`` add the columns of ``q`` to the rows ``[0, k)`` of the
    totals, the others to the rows ``[k, 2k)``, with the weights of
    :func:`scatter_columns_to_nodes`. The nodes are those that receive a share (in
    the order the particles reach them), then the nodes of ``prev`` not among them
    (totals zero).

    Parameters
    ----------
    px, py : ndarray of float64, shape (n,)
        Positions of both sets, the first set's first.
    q : ndarray of float64, shape (n, k)
        The extensive quantities of each particle.
    split : int
        Number of particles of the first set.
    x0, y0, dx, dy : float
        Grid origin and spacings.
    closed : ndarray of bool, shape (nrows, ncols)
    prev : ndarray of int64
        Flat indices of nodes to include with zero totals where no particle reaches.
    slot : ndarray of int64, shape (nrows * ncols,)
        Scratch, all -1; left all -1.

    Returns
    -------
    nodes : ndarray of int64, shape (m,)
        Flat node indices, distinct.
    n_now : int
        How many of them (the first) receive a share.
    totals : ndarray of float64, shape (2k, m)
    lost : int
        Particles that could not be placed.

    Examples
    --------
    >>> import numpy as np
    >>> q = np.array([[2.0], [4.0]])  # a solid and a water particle
    >>> nodes, n_now, tot, lost = gather_to_nodes(
    ...     np.array([0.5, 1.0]), np.array([1.0, 1.0]), q, 1, 0.0, 0.0, 1.0, 1.0,
    ...     np.zeros((3, 3), bool), np.array([0, 4]), np.full(9, -1))
    >>> nodes.tolist(), n_now, tot.tolist(), lost
    ([3, 4, 0], 2, [[1.0, 1.0, 0.0], [0.0, 4.0, 0.0]], 0)
    """
    ny, nx = closed.shape
    n, nq = q.shape
    cap = min(4 * n + prev.shape[0], ny * nx)
    nodes = np.empty(cap, dtype=np.int64)
    tot = np.empty((2 * nq, cap))
    m = 0
    lost = 0
    for k in range(n):
        corners, w, ok = _corners(px[k], py[k], x0, y0, dx, dy, ny, nx, closed)
        if not ok:
            lost += 1
            continue
        row = 0 if k < split else nq
        for c in range(4):
            if w[c] == 0.0:
                continue
            s = slot[corners[c]]
            if s < 0:
                s = m
                m = _new_slot(corners[c], m, slot, nodes, tot)
            for v in range(nq):
                tot[row + v, s] += w[c] * q[k, v]
    n_now = m
    for r in range(prev.shape[0]):
        if slot[prev[r]] < 0:
            m = _new_slot(prev[r], m, slot, nodes, tot)
    for r in range(m):
        slot[nodes[r]] = -1
    return nodes[:m].copy(), n_now, tot[:, :m].copy(), lost


@njit(cache=True)
def scatter_to_nodes(px, py, q, x0, y0, dx, dy, closed, out):
    """Add ``q[k]`` of each particle to the nodes around it (in place).

    Parameters
    ----------
    px, py, q : ndarray of float64, shape (n,)
        Particle positions and the extensive quantity to transfer (a volume, or
        volume times a property); ``q`` C-contiguous.
    x0, y0, dx, dy : float
        Grid origin and spacings.
    closed : ndarray of bool, shape (nrows, ncols)
    out : ndarray of float64, shape (nrows, ncols), C-contiguous
        Accumulator (node totals, same units as q).

    Returns
    -------
    int
        Number of particles that could not be placed (outside the grid, or with
        all four nodes closed); their quantity is not added.

    Examples
    --------
    >>> import numpy as np
    >>> out = np.zeros((3, 3))
    >>> lost = scatter_to_nodes(np.array([0.5]), np.array([1.0]), np.array([2.0]),
    ...                         0.0, 0.0, 1.0, 1.0, np.zeros((3, 3), bool), out)
    >>> lost, out[1, :2].tolist(), out.sum()
    (0, [1.0, 1.0], 2.0)
    """
    ny, nx = closed.shape
    return scatter_columns_to_nodes(px, py, q.reshape((q.shape[0], 1)), x0, y0, dx, dy,
                                    closed, out.reshape((1, ny, nx)))  # fmt: skip


@njit(cache=True)
def _tent(qv, px, py, hx, hy, lx0, ly0, dp, lattice_ok, out, write):
    ly, lx = lattice_ok.shape
    a0 = max(int(np.ceil((px - hx - lx0) / dp - 1e-9)), 0)
    a1 = min(int(np.floor((px + hx - lx0) / dp + 1e-9)), lx - 1)
    b0 = max(int(np.ceil((py - hy - ly0) / dp - 1e-9)), 0)
    b1 = min(int(np.floor((py + hy - ly0) / dp + 1e-9)), ly - 1)
    s = 0.0
    for b in range(b0, b1 + 1):
        ty = abs(ly0 + b * dp - py) / hy
        wy = 1.0 - (0.0 if ty < 1e-9 else ty)
        if wy <= 1e-12:
            continue
        for a in range(a0, a1 + 1):
            if not lattice_ok[b, a]:
                continue
            tx = abs(lx0 + a * dp - px) / hx
            wx = 1.0 - (0.0 if tx < 1e-9 else tx)
            if wx > 1e-12:
                s += wx * wy
    if s <= 0.0 or not write:
        return s
    for b in range(b0, b1 + 1):
        ty = abs(ly0 + b * dp - py) / hy
        wy = 1.0 - (0.0 if ty < 1e-9 else ty)
        if wy <= 1e-12:
            continue
        for a in range(a0, a1 + 1):
            if not lattice_ok[b, a]:
                continue
            tx = abs(lx0 + a * dp - px) / hx
            wx = 1.0 - (0.0 if tx < 1e-9 else tx)
            if wx > 1e-12:
                out[b, a] += qv * (wx * wy / s)
    return s


@njit(cache=True)
def _cell(qv, px, py, hx, hy, lx0, ly0, dp, lattice_ok, out):
    ly, lx = lattice_ok.shape
    a0 = max(int(np.ceil((px - 0.5 * hx - lx0) / dp - 1e-9)), 0)
    a1 = min(int(np.ceil((px + 0.5 * hx - lx0) / dp - 1e-9)) - 1, lx - 1)
    b0 = max(int(np.ceil((py - 0.5 * hy - ly0) / dp - 1e-9)), 0)
    b1 = min(int(np.ceil((py + 0.5 * hy - ly0) / dp - 1e-9)) - 1, ly - 1)
    k = 0
    for b in range(b0, b1 + 1):
        for a in range(a0, a1 + 1):
            if lattice_ok[b, a]:
                k += 1
    if k == 0:
        return 0
    share = qv / k
    for b in range(b0, b1 + 1):
        for a in range(a0, a1 + 1):
            if lattice_ok[b, a]:
                out[b, a] += share
    return k


@njit(cache=True)
def distribute_to_lattice(node_q, nx0, ny0, ndx, ndy, lx0, ly0, dp, lattice_ok, out):
    """Share node quantities among the points of a particle lattice, conserving totals.

    Node ``(j, i)`` sits at ``(nx0 + i ndx, ny0 + j ndy)``; lattice point
    ``(b, a)`` at ``(lx0 + a dp, ly0 + b dp)``. Lattice points where
    ``lattice_ok`` is False receive nothing.

    * ``dp < ndx`` (finer lattice): the node's quantity is shared equally among
      the valid lattice points inside its cell ``[x - dx/2, x + dx/2)`` x
      ``[y - dy/2, y + dy/2)`` (half-open, so each point belongs to one cell). A
      release of N nodes thus becomes about ``N (dx/dp)^2`` particles covering
      the same area. If the cell holds no valid point, tent weights (below) of
      half-width dx are used.
    * ``dp >= ndx`` (coarser or equal lattice): tent (bilinear hat) weights of
      half-width dp centred on the node: the cloud-in-cell weights read
      backwards. An aligned lattice of the grid's spacing maps node to point one
      to one (offsets within 1e-9 spacings snap).

    Each node's weights sum to one, so totals are conserved to round-off.

    Returns
    -------
    int
        ``-1`` on success, else the flat index of the first node whose quantity
        could not be placed (no valid lattice point near it).
    """
    ny, nx = node_q.shape
    for j in range(ny):
        for i in range(nx):
            qv = node_q[j, i]
            if qv == 0.0:
                continue
            px = nx0 + i * ndx
            py = ny0 + j * ndy
            if dp < ndx * (1.0 - 1e-9):
                if _cell(qv, px, py, ndx, ndy, lx0, ly0, dp, lattice_ok, out) > 0:
                    continue
                h = _tent(qv, px, py, ndx, ndy, lx0, ly0, dp, lattice_ok, out, True)
            else:
                h = _tent(qv, px, py, dp, dp, lx0, ly0, dp, lattice_ok, out, True)
            if h <= 0.0:
                return j * nx + i
    return -1
