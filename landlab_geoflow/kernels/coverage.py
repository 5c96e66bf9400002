"""The gap a particle's kernel support must span: nearest neighbours by quadrant, numba.

For particle ``i`` and each quadrant of directions around it (centred on +x, +y, -x,
-y), the distance to the nearest listed neighbour in that quadrant; for each axis
pair of opposite quadrants the nearer of the two, and the **coverage distance**
``d_i`` the larger of the two pairs' values (pairs with no neighbour on either side
are left out; 0 if both are). On a square lattice of spacing ``dx``, ``d = dx`` in
every orientation but one: with the lattice's axes on the quadrants' edges (45 deg)
rounding may put both neighbours of an axis into the other quadrants, and ``d`` reads
the diagonal, ``sqrt(2) dx``; on a lattice stretched ``s``-fold along one direction,
``d = s dx`` wherever the stretch exceeds the spacing across, at the last column too
(its empty side is left out). A compact or isotropically spread set gives about its
mean spacing, so a length law ``l >= kappa_c d`` with ``kappa_c`` below the
isotropic law's ``kappa`` acts only where particles are stretched in one direction
(docs/flow.md, Fronts).
"""

import math

import numpy as np
from numba import njit, prange

from .neighbours import min_image


@njit(cache=True, parallel=True)  # no fastmath: empty quadrants are infinite
def coverage_distance(start, index, x, y, px, py, counts):
    """Coverage distance ``d_i`` of every target of a same-set pair list (m).

    Parameters
    ----------
    start, index : pair list of a particle set with itself (a particle may list itself)
    x, y : positions
    px, py : periods (0 = not periodic)
    counts : bool, the particles that take part: the others are no one's neighbours
        and get 0

    Examples
    --------
    >>> import numpy as np
    >>> xx, yy = np.meshgrid(np.arange(5.0) * 3.0, np.arange(5.0))  # 3 m along x, 1 m across
    >>> x, y = xx.ravel(), yy.ravel()
    >>> n = x.size
    >>> start = np.arange(n + 1) * n
    >>> index = np.tile(np.arange(n, dtype=np.int32), n)
    >>> d = coverage_distance(start, index, x, y, 0.0, 0.0, np.ones(n, bool))
    >>> float(d[12]), float(d[4]), float(d[0])  # centre, last column, corner
    (3.0, 3.0, 3.0)
    >>> counts = np.ones(n, bool)
    >>> counts[[11, 13]] = False  # the centre's neighbours along x left out
    >>> d = coverage_distance(start, index, x, y, 0.0, 0.0, counts)
    >>> round(float(d[12]), 3), float(d[11])  # x now reads sqrt(3**2 + 1), 11 gets 0
    (3.162, 0.0)
    """
    n = start.shape[0] - 1
    out = np.zeros(n)
    inf = np.inf
    for i in prange(n):
        if not counts[i]:
            continue
        # squared distance of the nearest neighbour in the quadrant centred on +x, +y, -x, -y
        n0 = n1 = n2 = n3 = inf
        for q in range(start[i], start[i + 1]):
            j = index[q]
            dx = min_image(x[j] - x[i], px)
            dy = min_image(y[j] - y[i], py)
            r2 = dx * dx + dy * dy
            if j == i or r2 <= 0.0 or not counts[j]:
                continue
            if abs(dx) >= abs(dy):
                if dx > 0.0:
                    n0 = min(n0, r2)
                else:
                    n2 = min(n2, r2)
            elif dy > 0.0:
                n1 = min(n1, r2)
            else:
                n3 = min(n3, r2)
        d2 = 0.0
        for m2 in (min(n0, n2), min(n1, n3)):  # an axis with no neighbour on either side
            if m2 < inf and m2 > d2:  # is left out
                d2 = m2
        out[i] = math.sqrt(d2)
    return out
