"""Neighbour search kernel against brute force (kernels/neighbours.py)."""

import numpy as np
import pytest

from landlab_geoflow.kernels.neighbours import _ROW_CAP, build_pairs, min_image, transpose_pairs


def _brute(tx, ty, tl, td, sx, sy, sl, sd, px, py, rs):
    rows = []
    for i in range(tx.size):
        dx = np.array([min_image(v, px) for v in tx[i] - sx])
        dy = np.array([min_image(v, py) for v in ty[i] - sy])
        lim = rs * np.maximum(tl[i], sl) + td[i] + sd
        rows.append(set(np.flatnonzero(dx * dx + dy * dy < lim * lim).tolist()))
    return rows


@pytest.mark.parametrize("periodic", [False, True])
def test_pairs_match_brute_force_with_allowances_and_long_rows(periodic):
    rng = np.random.default_rng(3)
    n, side = 600, 20.0
    x, y = rng.uniform(0, side, n), rng.uniform(0, side, n)
    ell = rng.uniform(0.8, 1.2, n)
    ell[:5] = 6.0  # a few long smoothing lengths (thin front): rows beyond the scratch cap
    d = rng.uniform(0.0, 0.3, n)
    d[5] = 2.0  # one fast particle with a large allowance
    px = py = side if periodic else 0.0
    cell = 1.1
    nc = int(side / cell) if periodic else int(side / cell) + 1
    cellx = side / nc if periodic else cell
    st, ix = build_pairs(x, y, ell, x, y, ell, 0.0, 0.0, cellx, cellx, nc, nc, px, py, 2.0, d, d)
    ref = _brute(x, y, ell, d, x, y, ell, d, px, py, 2.0)
    rows = [set(ix[st[i] : st[i + 1]].tolist()) for i in range(n)]
    assert rows == ref
    assert max(len(r) for r in rows) > _ROW_CAP  # the long-row path ran
    assert all(len(r) == st[i + 1] - st[i] for i, r in enumerate(rows))  # no duplicates
    # transposing a symmetric list gives the same rows
    ts, ti = transpose_pairs(st, ix, n)
    assert [set(ti[ts[i] : ts[i + 1]].tolist()) for i in range(n)] == ref


def test_pairs_are_deterministic_and_in_cell_order():
    rng = np.random.default_rng(5)
    x, y = rng.uniform(0, 10, 200), rng.uniform(0, 10, 200)
    ell, d = np.ones(200), np.zeros(200)
    a = build_pairs(x, y, ell, x, y, ell, 0.0, 0.0, 1.0, 1.0, 11, 11, 0.0, 0.0, 2.0, d, d)
    b = build_pairs(x, y, ell, x, y, ell, 0.0, 0.0, 1.0, 1.0, 11, 11, 0.0, 0.0, 2.0, d, d)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


@pytest.mark.parametrize("periodic_x", [False, True])
def test_cross_pairs_with_long_sources_and_targets_match_brute_force(periodic_x):
    """Targets and sources differ; long reaches on both sides (the coarse-grid path)."""
    rng = np.random.default_rng(11)
    nt, ns, side = 300, 400, 24.0
    tx, ty = rng.uniform(0, side, nt), rng.uniform(0, side, nt)
    sx, sy = rng.uniform(0, side, ns), rng.uniform(0, side, ns)
    tl, sl = rng.uniform(0.8, 1.2, nt), rng.uniform(0.8, 1.2, ns)
    sl[:8] = rng.uniform(3.0, 9.0, 8)  # long sources: reach beyond three cells
    tl[:4] = 7.0  # long targets
    td, sd = rng.uniform(0.0, 0.2, nt), rng.uniform(0.0, 0.2, ns)
    px = side if periodic_x else 0.0
    cell = 1.2
    ncx = int(side / cell) if periodic_x else int(side / cell) + 1
    cellx = side / ncx if periodic_x else cell
    ncy = int(side / cell) + 1
    st, ix = build_pairs(tx, ty, tl, sx, sy, sl, 0.0, 0.0, cellx, cell, ncx, ncy, px, 0.0, 2.0,
                         td, sd)  # fmt: skip
    ref = _brute(tx, ty, tl, td, sx, sy, sl, sd, px, 0.0, 2.0)
    rows = [set(ix[st[i] : st[i + 1]].tolist()) for i in range(nt)]
    assert rows == ref
    assert all(len(r) == st[i + 1] - st[i] for i, r in enumerate(rows))


@pytest.mark.parametrize("periodic", [False, True])
def test_pairs_on_cell_edges_and_beyond_the_grid_match_brute_force(periodic):
    """Lattice particles exactly on cell edges (seeded particles sit there), a few long
    supports (the coarser reach levels) and, on bounded axes, particles beyond the cell
    grid, two of them so far beyond it that their cell index would overflow: the
    per-cell distance bounds that skip cells must never skip a pair."""
    h = 0.5
    g = np.arange(0.0, 12.0, h)
    x, y = (a.ravel().copy() for a in np.meshgrid(g, g))
    # supports reach just past the lattice points two spacings away, and cells of that
    # reach put lattice points on every cell edge in x (and on every other one in y on
    # the bounded grid): a bound that rounds up skips those pairs
    ell = np.full(x.size, h * (1.0 + 1e-13))
    ell[::7] = 0.9 * h  # shorter supports: pairs at max(l_i, l_j) only
    ell[::53] = 4.0 * h  # beyond three cells: the coarser levels
    rs = 2.0
    cell = 2.0 * h
    if periodic:
        px = py = 12.0
        nc = int(12.0 // cell)
        cx = cy = 12.0 / nc
        x0 = y0 = 0.0
        ncx = ncy = nc
    else:
        px = py = 0.0
        x0, y0 = 2.0, 1.0  # points below x0 and y0 lie beyond the grid's first cells
        cx, cy = cell, 0.75 * cell  # cells need not be square
        ncx, ncy = int((8.0 - x0) // cx) + 1, int((9.0 - y0) // cy) + 1  # and above
        x, y = np.append(x, [1e25, 1e25]), np.append(y, [5.0, 5.0])  # a pair far away
        ell = np.append(ell, [h, h])
    d = np.zeros(x.size)
    st, ix = build_pairs(x, y, ell, x, y, ell, x0, y0, cx, cy, ncx, ncy, px, py, rs, d, d)
    ref = _brute(x, y, ell, d, x, y, ell, d, px, py, rs)
    rows = [set(ix[st[i] : st[i + 1]].tolist()) for i in range(x.size)]
    assert rows == ref
    assert all(len(r) == st[i + 1] - st[i] for i, r in enumerate(rows))
    if not periodic:
        assert rows[-1] == {x.size - 2, x.size - 1}
