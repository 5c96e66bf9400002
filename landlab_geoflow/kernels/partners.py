"""Co-located solid/water partners, found from the particles' positions, numba.

A solid particle ``i`` and a water particle ``j`` are partners when each is the
other's nearest particle of the other phase and they are closer than
``r_ij = radius * (l_i + l_j) / 2``; their blending weight is
``phi = (1 - (d / r_ij)^2)^2`` (1 when co-located, 0 at the radius). The nearest
particle is searched in the pair lists between the phases, so every pair within
the radius is seen. Ties go to the first particle of the list's row (a fixed
order), so the result does not depend on the number of threads.
"""

import numpy as np
from numba import njit, prange

from .neighbours import min_image


@njit(cache=True)
def _nearest(i, start, index, xt, yt, lt, xs, ys, ls, px, py, radius):
    """The nearest source of target i within the radius and its (d / r)^2 (-1, 1 if none)."""
    best, bq = -1, 1.0
    for p in range(start[i], start[i + 1]):
        k = index[p]
        dx = min_image(xt[i] - xs[k], px)
        dy = min_image(yt[i] - ys[k], py)
        r = radius * 0.5 * (lt[i] + ls[k])
        q = (dx * dx + dy * dy) / (r * r)
        if q < bq:
            best, bq = k, q
    return best, bq


@njit(cache=True, parallel=True)
def nearest_partners(sw_start, sw_index, ws_start, ws_index, xs, ys, ls, xw, yw, lw, px, py,
                     radius):  # fmt: skip
    """Mutually nearest solid/water particles within the co-location radius.

    Parameters
    ----------
    sw_start, sw_index : ndarray
        Pair list from the solids to the water particles near them.
    ws_start, ws_index : ndarray
        Its transpose (water particles to solids).
    xs, ys, ls, xw, yw, lw : ndarray
        Positions and smoothing lengths of the solids and the water particles.
    px, py : float
        Periods (0: not periodic).
    radius : float
        Co-location radius in mean smoothing lengths of the pair.

    Returns
    -------
    i, j : ndarray of int64
        Indices of the partner solids and water particles, by increasing ``i``.
    phi : ndarray
        Their blending weights.

    Examples
    --------
    >>> import numpy as np
    >>> start = np.array([0, 2, 4], dtype=np.int64)
    >>> index = np.array([0, 1, 0, 1], dtype=np.int32)  # every solid near every water
    >>> xs, xw = np.array([0.0, 1.0]), np.array([1.02, 0.5])
    >>> z, one = np.zeros(2), np.ones(2)
    >>> i, j, phi = nearest_partners(start, index, start, index, xs, z, one, xw, z, one,
    ...                              0.0, 0.0, 0.1)
    >>> i.tolist(), j.tolist(), [round(float(f), 4) for f in phi]
    ([1], [0], [0.9216])
    """
    ns = sw_start.shape[0] - 1
    nw = ws_start.shape[0] - 1
    best_w = np.empty(ns, dtype=np.int64)
    q_s = np.empty(ns)
    for i in prange(ns):
        best_w[i], q_s[i] = _nearest(i, sw_start, sw_index, xs, ys, ls, xw, yw, lw, px, py,
                                     radius)  # fmt: skip
    best_s = np.empty(nw, dtype=np.int64)
    for j in prange(nw):
        best_s[j], _ = _nearest(j, ws_start, ws_index, xw, yw, lw, xs, ys, ls, px, py, radius)
    n = 0
    for i in range(ns):
        j = best_w[i]
        if j >= 0 and best_s[j] == i:
            n += 1
    pi = np.empty(n, dtype=np.int64)
    pj = np.empty(n, dtype=np.int64)
    phi = np.empty(n)
    k = 0
    for i in range(ns):
        j = best_w[i]
        if j >= 0 and best_s[j] == i:
            pi[k], pj[k] = i, j
            phi[k] = (1.0 - q_s[i]) ** 2
            k += 1
    return pi, pj, phi
