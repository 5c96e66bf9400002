"""Neighbour search with cell lists (linear in the number of particles), numba.

Sources are binned into cells, on reach levels so that a few long smoothing
lengths do not make every target scan many rings (:func:`build_pairs`); a target
skips the cells whose rectangle lies beyond every pair reach of their sources; a pair
list in compressed-row form (``start``, ``index``) is then built by one parallel
scan per target into a scratch buffer (branch-free: every candidate is written,
only pairs advance the count), rows longer than the buffer's ``_ROW_CAP`` being
scanned again. Each row lists, in a fixed order, every particle ``j`` of the
*source* set within ``radius_scale * max(ell_i, ell_j) + d_i + d_j`` of target
particle ``i`` (the cubic spline's support, plus per-particle displacement
allowances ``d`` that keep the list valid while particles move), so results never
depend on the number of threads. :func:`compact_pairs` keeps the pairs within the
supports at a stage's lengths; :func:`transpose_pairs` turns target rows into
source rows.

Periodic (looped) directions use the minimum-image convention: a domain length
``period_x > 0`` wraps x; 0 means not periodic.
"""

import math

import numpy as np
from numba import njit, prange


@njit(cache=True, inline="always")
def min_image(d, period):
    """Minimum-image displacement for a periodic length (no-op if period <= 0)."""
    if period > 0.0:
        d -= period * math.floor(d / period + 0.5)
    return d


@njit(cache=True, inline="always")
def _cell_of(xv, yv, xmin, ymin, cellx, celly, ncx, ncy, px, py):
    fx = (xv - xmin) / cellx
    fy = (yv - ymin) / celly
    # far beyond a bounded axis: its edge cell (the floor must not overflow an int64)
    if px <= 0.0 and fx == fx:
        fx = min(max(fx, -1.0), float(ncx))
    if py <= 0.0 and fy == fy:
        fy = min(max(fy, -1.0), float(ncy))
    cx = int(math.floor(fx)) if fx == fx else 0
    cy = int(math.floor(fy)) if fy == fy else 0
    if px > 0.0:
        cx %= ncx
    if py > 0.0:
        cy %= ncy
    cx = min(max(cx, 0), ncx - 1)
    cy = min(max(cy, 0), ncy - 1)
    return cx, cy


@njit(cache=True)
def _bin(x, y, ell, d, xmin, ymin, cellx, celly, ncx, ncy, px, py):
    """Sources by cell; per cell the largest ``ell`` (reach) and ``d`` (allowance)."""
    n = x.shape[0]
    cell_of = np.empty(n, dtype=np.int64)
    cellmax = np.zeros(ncx * ncy)
    celld = np.zeros(ncx * ncy)
    for k in range(n):
        cx, cy = _cell_of(x[k], y[k], xmin, ymin, cellx, celly, ncx, ncy, px, py)
        c = cy * ncx + cx
        cell_of[k] = c
        if ell[k] > cellmax[c]:
            cellmax[c] = ell[k]
        if d[k] > celld[c]:
            celld[c] = d[k]
    count = np.zeros(ncx * ncy + 1, dtype=np.int64)
    for k in range(n):
        count[cell_of[k] + 1] += 1
    for c in range(ncx * ncy):
        count[c + 1] += count[c]
    order = np.empty(n, dtype=np.int64)
    fill = count[:-1].copy()
    for k in range(n):  # stable: keeps index order within a cell
        c = cell_of[k]
        order[fill[c]] = k
        fill[c] += 1
    return count, order, cellmax, celld


@njit(cache=True, inline="always")
def _cell_gap(a, c, nc, periodic, u, cell, span):
    """Lower bound of the distance along one axis from a target at offset ``u`` from
    the start of its cell ``c`` to any source binned in cell ``a``.

    On a periodic axis: the whole cells between the two (minimum image). Otherwise the
    distance to the cell's slab, the edge cells open outwards (sources beyond the grid
    are binned there), less a margin that rounding cannot reach: 1e-9 of a cell plus
    1e-12 of the coordinates' magnitude (``span``: |origin| + the grid's length).
    """
    if periodic:
        d = abs(a - c) % nc
        return max(min(d, nc - d) - 1, 0) * cell
    k = a - c
    lo = k * cell - u if a > 0 else -math.inf  # target below the cell
    hi = u - (k + 1) * cell if a < nc - 1 else -math.inf  # target above it
    return max(max(lo, hi) - 1e-9 * cell - 1e-12 * (span + abs(u)), 0.0)


@njit(cache=True)
def _cell_range(c, nc, periodic, rings):
    """Range of neighbour cells along one axis, each cell once (wrap with % nc)."""
    if periodic:
        if 2 * rings + 1 >= nc:
            return 0, nc
        return c - rings, c + rings + 1
    return max(c - rings, 0), min(c + rings, nc - 1) + 1


@njit(cache=True)
def _reach(cellmax, cell, ncx, ncy, perx, pery, extra):
    """Rings each cell must scan to see every source whose support reaches into it.

    A source cell whose largest reach R_c (``radius_scale l + d`` of its sources)
    needs R = ceil((R_c + extra) / cell) rings lifts the requirement of every cell
    within R rings of it to R (``extra``: the largest target allowance).
    """
    need = np.ones(ncx * ncy, dtype=np.int64)
    for cy in range(ncy):
        for cx in range(ncx):
            lc = cellmax[cy * ncx + cx]
            r = int(math.ceil((lc + extra) / cell)) if lc > 0.0 else 1
            if r <= 1:
                continue
            ax0, ax1 = _cell_range(cx, ncx, perx, r)
            ay0, ay1 = _cell_range(cy, ncy, pery, r)
            for ay in range(ay0, ay1):
                cyy = ay % ncy if pery else ay
                for ax in range(ax0, ax1):
                    cxx = ax % ncx if perx else ax
                    c = cyy * ncx + cxx
                    if need[c] < r:
                        need[c] = r
    return need


_ROW_CAP = 48  # pairs per target kept in the scratch buffer of the single scan
_LONG_CELLS = 3.0  # sources reaching farther than this many cells go to coarser levels


@njit(cache=True, parallel=True)
def build_pairs(
    tx, ty, tell, sx, sy, sell, xmin, ymin, cellx, celly, ncx, ncy, px, py, radius_scale, tdel, sdel
):
    """Pair list from target particles (tx, ty, tell) to source particles.

    Parameters
    ----------
    tx, ty, tell : ndarray
        Target positions and smoothing lengths.
    sx, sy, sell : ndarray
        Source positions and smoothing lengths (may be the target arrays).
    xmin, ymin, cellx, celly : float
        Cell grid origin and cell sides. Any cell size works: each target scans
        as many rings of cells as the largest smoothing length nearby needs, so
        cells of the typical support keep the search linear even when a few
        front particles have long smoothing lengths.
    ncx, ncy : int
        Number of cells per axis (for a periodic axis, ``ncx * cellx`` is the period).
    px, py : float
        Periods (0 = not periodic).
    radius_scale : float
        Pairs are kept where ``r < radius_scale * max(ell_i, ell_j) + d_i + d_j``.
    tdel, sdel : ndarray
        Displacement allowances ``d`` of targets and sources (zeros: none).

    Returns
    -------
    start : ndarray of int64, shape (n_target + 1,)
    index : ndarray of int32
        Source indices (int32 halves the memory traffic of the pair loops); row i
        is ``index[start[i]:start[i+1]]``, in cell order.
    """
    nt = tx.shape[0]
    sreach = radius_scale * sell + sdel
    cell = min(cellx, celly)
    tmax = tdel.max() if nt else 0.0
    smax = sdel.max() if sdel.shape[0] else 0.0
    # level 0: sources reaching at most _LONG_CELLS cells, on the given grid; level k >= 1:
    # reaches in (R 2^(k-1), R 2^k] (R = _LONG_CELLS cells; thin fronts with long
    # smoothing lengths) on a grid of cells at least that reach, so that a few long
    # reaches never make the targets near them scan many rings of a fine grid
    base = _LONG_CELLS * cell
    rmax = sreach.max() if sreach.shape[0] else 0.0
    nlev = 1
    while base * 2.0 ** (nlev - 1) < rmax:
        nlev += 1
    level = np.zeros(sreach.shape[0], dtype=np.int64)
    for k in range(sreach.shape[0]):
        lv = 0
        while lv < nlev - 1 and sreach[k] > base * 2.0**lv:
            lv += 1
        level[k] = lv
    ext_x, ext_y = ncx * cellx, ncy * celly
    # per level: grid, bins (concatenated, with offsets)
    gcx = np.empty(nlev)
    gcy = np.empty(nlev)
    gnx = np.empty(nlev, dtype=np.int64)
    gny = np.empty(nlev, dtype=np.int64)
    off_c = np.zeros(nlev + 1, dtype=np.int64)  # cell offsets (cellmax, celld, need)
    off_s = np.zeros(nlev + 1, dtype=np.int64)  # start offsets (one more entry per level)
    for lv in range(nlev):
        if lv == 0:
            cx_, cy_, nx_, ny_ = cellx, celly, ncx, ncy
        else:
            side = max(base * 2.0**lv + tmax, cell)
            nx_ = max(1, int(ext_x // side)) if px > 0.0 else int(ext_x // side) + 1
            ny_ = max(1, int(ext_y // side)) if py > 0.0 else int(ext_y // side) + 1
            cx_ = ext_x / nx_ if px > 0.0 else side
            cy_ = ext_y / ny_ if py > 0.0 else side
        gcx[lv], gcy[lv], gnx[lv], gny[lv] = cx_, cy_, nx_, ny_
        off_c[lv + 1] = off_c[lv] + nx_ * ny_
        off_s[lv + 1] = off_s[lv] + nx_ * ny_ + 1
    start_all = np.empty(off_s[nlev], dtype=np.int64)
    order_all = np.empty(sreach.shape[0], dtype=np.int64)
    cmax_all = np.empty(off_c[nlev])
    cd_all = np.empty(off_c[nlev])
    need_all = np.empty(off_c[nlev], dtype=np.int64)
    off_o = np.zeros(nlev + 1, dtype=np.int64)
    for lv in range(nlev):
        idx = np.flatnonzero(level == lv)
        st_, od_, cm_, cd_ = _bin(sx[idx], sy[idx], sreach[idx], sdel[idx], xmin, ymin,
                                  gcx[lv], gcy[lv], gnx[lv], gny[lv], px, py)  # fmt: skip
        off_o[lv + 1] = off_o[lv] + idx.shape[0]
        start_all[off_s[lv] : off_s[lv + 1]] = st_ + off_o[lv]
        order_all[off_o[lv] : off_o[lv + 1]] = idx[od_]
        cmax_all[off_c[lv] : off_c[lv + 1]] = cm_
        cd_all[off_c[lv] : off_c[lv + 1]] = cd_
        need_all[off_c[lv] : off_c[lv + 1]] = _reach(cm_, min(gcx[lv], gcy[lv]), gnx[lv],
                                                     gny[lv], px > 0.0, py > 0.0, tmax)  # fmt: skip
    # the sources' coordinates in bin order: the scans read them contiguously
    bx, by, bl, bd = sx[order_all], sy[order_all], sell[order_all], sdel[order_all]
    counts = np.zeros(nt + 1, dtype=np.int64)
    # one scan per target: rows of up to _ROW_CAP pairs go to a scratch buffer and are
    # copied; only longer rows (thin fronts with long smoothing lengths) are scanned twice
    cap = _ROW_CAP
    scratch = np.empty(nt * (cap + 1), dtype=np.int32)  # cap slots and a spare per target
    levels = (nlev, gcx, gcy, gnx, gny, off_c, off_s, off_o)
    for i in prange(nt):
        counts[i + 1] = _scan_levels(i, tx, ty, tell, xmin, ymin, px, py, radius_scale, tdel,
                                     smax, levels, cmax_all, cd_all, start_all, order_all,
                                     need_all, bx, by, bl, bd, scratch, i * (cap + 1),
                                     cap)  # fmt: skip
    for i in range(nt):
        counts[i + 1] += counts[i]
    index = np.empty(counts[nt], dtype=np.int32)
    for i in prange(nt):
        k = counts[i + 1] - counts[i]
        o = counts[i]
        if k <= cap:
            b = i * (cap + 1)
            for q in range(k):
                index[o + q] = scratch[b + q]
        else:  # a long row: scanned again into a buffer of its own (k slots and a spare)
            row = np.empty(k + 1, dtype=np.int32)
            _scan_levels(i, tx, ty, tell, xmin, ymin, px, py, radius_scale, tdel, smax, levels,
                         cmax_all, cd_all, start_all, order_all, need_all, bx, by, bl, bd,
                         row, 0, k)  # fmt: skip
            for q in range(k):
                index[o + q] = row[q]
    return counts, index


@njit(cache=True)
def _scan_levels(i, tx, ty, tell, xmin, ymin, px, py, radius_scale, tdel, smax, levels,
                 cmax_all, cd_all, start_all, order_all, need_all, bx, by, bl, bd, out,
                 offset, cap):  # fmt: skip
    """Sources of target i on every reach level: the first ``cap`` of them into
    ``out[offset : offset + cap]`` (slot ``offset + cap`` is a spare that takes
    the writes beyond them); returns how many there are."""
    nlev, gcx, gcy, gnx, gny, off_c, off_s, off_o = levels
    k = 0
    for lv in range(nlev):
        if off_o[lv + 1] > off_o[lv]:
            # the level's cells by offset into the concatenated arrays: slices here would
            # count references atomically, contended between the threads
            k += _scan(
                i, tx, ty, tell, bx, by, bl, xmin, ymin, gcx[lv], gcy[lv], gnx[lv], gny[lv],
                px, py, radius_scale, tdel, bd, smax, cmax_all, cd_all, off_c[lv], start_all,
                off_s[lv], order_all, need_all, min(gcx[lv], gcy[lv]), out, offset + k, cap - k,
            )  # fmt: skip
    return k


@njit(cache=True)
def _scan(
    i,
    tx,
    ty,
    tell,
    sx,
    sy,
    sell,
    xmin,
    ymin,
    cellx,
    celly,
    ncx,
    ncy,
    px,
    py,
    radius_scale,
    tdel,
    sdel,
    smax,
    creach,
    celld,
    c0,
    start_c,
    s0,
    order,
    need,
    cell,
    out,
    offset,
    cap,
):
    """Sources of target i on one level (``sx, sy, sell, sdel``: the sources'
    positions, lengths and allowances in bin order; the level's cells from offset ``c0``
    of ``creach``, ``celld`` and ``need``, its bin starts from ``s0`` of ``start_c``)
    into ``out`` (see :func:`_scan_levels`); returns how many there are."""
    xi, yi, li, di = tx[i], ty[i], tell[i], tdel[i]
    cx, cy = _cell_of(xi, yi, xmin, ymin, cellx, celly, ncx, ncy, px, py)
    perx, pery = px > 0.0, py > 0.0
    rings = max(int(math.ceil((radius_scale * li + di + smax) / cell)), need[c0 + cy * ncx + cx], 1)
    ax0, ax1 = _cell_range(cx, ncx, perx, rings)
    ay0, ay1 = _cell_range(cy, ncy, pery, rings)
    k = 0
    reach_i = radius_scale * li
    ux = xi - (xmin + cx * cellx)  # the target's offset from its cell's start
    uy = yi - (ymin + cy * celly)
    spx = abs(xmin) + ncx * cellx
    spy = abs(ymin) + ncy * celly
    for ay in range(ay0, ay1):
        cyy = ay % ncy if pery else ay
        gy = _cell_gap(ay, cy, ncy, pery, uy, celly, spy)  # lower bound of the distance
        for ax in range(ax0, ax1):
            cxx = ax % ncx if perx else ax
            c = c0 + cyy * ncx + cxx
            gx = _cell_gap(ax, cx, ncx, perx, ux, cellx, spx)
            # no source of this cell can pair: max(2 l_i, 2 l_j) + d_i + d_j bounded per cell
            bound = max(reach_i + celld[c], creach[c]) + di
            if gx * gx + gy * gy >= bound * bound:
                continue
            b = s0 + cyy * ncx + cxx
            for m in range(start_c[b], start_c[b + 1]):
                dx = min_image(xi - sx[m], px)
                dy = min_image(yi - sy[m], py)
                lim = radius_scale * max(li, sell[m]) + di + sdel[m]
                # branch-free: every candidate is written to the next free slot (slot
                # ``cap`` of ``out`` is spare), and only pairs advance the count
                out[offset + min(k, cap)] = order[m]
                k += dx * dx + dy * dy < lim * lim
    return k


@njit(cache=True, parallel=True)
def compact_pairs(start, index, tx, ty, tell, sx, sy, sell, radius_scale, px, py):
    """The pairs of a list within ``radius_scale * max(l_i, l_j)`` at the given lengths.

    Lists are built for the upper bounds of the smoothing lengths (and with
    displacement allowances); once the lengths of a stage are known, the pairs
    beyond both supports add nothing to any kernel sum, and dropping them spares
    every later pass over the list. Rows keep their order, so sums over the result
    equal the sums over the full list.

    Examples
    --------
    >>> import numpy as np
    >>> x, y, ell = np.array([0.0, 1.0, 3.0]), np.zeros(3), np.ones(3)
    >>> start = np.array([0, 3, 6, 9])
    >>> index = np.array([0, 1, 2, 0, 1, 2, 0, 1, 2], dtype=np.int32)
    >>> st, ix = compact_pairs(start, index, x, y, ell, x, y, ell, 2.0, 0.0, 0.0)
    >>> st.tolist(), ix.tolist()
    ([0, 2, 4, 5], [0, 1, 0, 1, 2])
    """
    n = start.shape[0] - 1
    keep = np.empty(index.shape[0], dtype=np.bool_)
    counts = np.zeros(n + 1, dtype=np.int64)
    for i in prange(n):
        k = 0
        for q in range(start[i], start[i + 1]):
            j = index[q]
            dx = min_image(tx[i] - sx[j], px)
            dy = min_image(ty[i] - sy[j], py)
            lim = radius_scale * max(tell[i], sell[j])
            ok = dx * dx + dy * dy < lim * lim
            keep[q] = ok
            k += ok
        counts[i + 1] = k
    for i in range(n):
        counts[i + 1] += counts[i]
    out = np.empty(counts[n], dtype=np.int32)
    for i in prange(n):
        o, end = counts[i], counts[i + 1]
        for q in range(start[i], start[i + 1]):
            if o == end:  # the row is full: no write may reach the next row
                break
            out[o] = index[q]
            o += keep[q]
    return counts, out


@njit(cache=True)
def transpose_pairs(start, index, n_source):
    """Transpose a pair list (targets -> sources) into (sources -> targets).

    Valid for symmetric criteria such as ``r < radius_scale * max(l_i, l_j) + d_i + d_j``.
    Rows of the result list their targets in increasing index order.
    """
    nt = start.shape[0] - 1
    counts = np.zeros(n_source + 1, dtype=np.int64)
    for p in range(index.shape[0]):
        counts[index[p] + 1] += 1
    for k in range(n_source):
        counts[k + 1] += counts[k]
    fill = counts[:-1].copy()
    out = np.empty(index.shape[0], dtype=np.int32)
    for i in range(nt):
        for p in range(start[i], start[i + 1]):
            k = index[p]
            out[fill[k]] = i
            fill[k] += 1
    return counts, out
