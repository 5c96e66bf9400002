"""Node values at points: the bilinear interpolation of a raster node array.

Used for parameters given as node fields (friction, roughness, drag maps): each
point takes the bilinear interpolation of its cell's four corner nodes, with
closed corners left out and the other weights renormalised
(:func:`~landlab_geoflow.kernels.terrain.cell_weights`), so a value at a closed
node (nodata) is never read and the result stays within the range of the open
corners. It is evaluated as one open corner's value plus the weighted differences
to the others, so a uniform map gives exactly its value (bit for bit the scalar).

Examples
--------
>>> import numpy as np
>>> v = np.array([[0.0, 1.0], [2.0, 3.0]])
>>> closed = np.zeros((2, 2), dtype=np.bool_)
>>> out = bilinear_at_points(v, np.array([0.5, 1.0]), np.array([0.5, 0.0]), 0.0, 0.0,
...                          1.0, 1.0, closed, False, False)
>>> out.tolist()
[1.5, 1.0]
>>> closed[1, 1] = True
>>> v[1, 1] = np.nan  # nodata under a closed node is never read
>>> float(bilinear_at_points(v, np.array([0.5]), np.array([0.5]), 0.0, 0.0, 1.0, 1.0,
...                          closed, False, False)[0])
1.0
"""

import numpy as np
from numba import njit, prange

from .terrain import cell_weights


@njit(cache=True, parallel=True)
def bilinear_at_points(values, px, py, x0, y0, dx, dy, closed, perx, pery):
    """Bilinear interpolation of ``values`` (nrows, ncols) at points ``px``, ``py``.

    Points outside the nodes' span take the value at the nearest boundary point
    (periodic axes wrap); a point whose four corners are all closed gets 0.
    """
    n = px.shape[0]
    ny, nx = values.shape
    out = np.empty(n)
    for k in prange(n):
        j, i, j1, i1, _, _, w00, w10, w01, w11, _ = cell_weights(
            px[k], py[k], x0, y0, dx, dy, ny, nx, closed, perx, pery
        )
        # as the value of one open corner plus the weighted differences to the others:
        # the same interpolant (the weights sum to one), and exact where they agree
        if w00 > 0.0:
            ref = values[j, i]
        elif w10 > 0.0:
            ref = values[j, i1]
        elif w01 > 0.0:
            ref = values[j1, i]
        elif w11 > 0.0:
            ref = values[j1, i1]
        else:
            out[k] = 0.0
            continue
        v = ref
        if w00 > 0.0:
            v += w00 * (values[j, i] - ref)
        if w10 > 0.0:
            v += w10 * (values[j, i1] - ref)
        if w01 > 0.0:
            v += w01 * (values[j1, i] - ref)
        if w11 > 0.0:
            v += w11 * (values[j1, i1] - ref)
        out[k] = v
    return out


@njit(cache=True)
def scatter_bilinear(px, py, q, x0, y0, dx, dy, closed, perx, pery, out):
    """Add ``q[k]`` of each point to its cell's corners with the weights of
    :func:`bilinear_at_points` (in place; the adjoint of that interpolation, so
    ``sum(out * f) == sum(q * bilinear_at_points(f))`` for any node values ``f``).

    >>> import numpy as np
    >>> out = np.zeros((2, 2))
    >>> closed = np.zeros((2, 2), dtype=np.bool_)
    >>> scatter_bilinear(np.array([0.25]), np.array([0.0]), np.array([4.0]), 0.0, 0.0,
    ...                  1.0, 1.0, closed, False, False, out)
    >>> out.tolist()
    [[3.0, 1.0], [0.0, 0.0]]
    """
    ny, nx = out.shape
    for k in range(px.shape[0]):
        j, i, j1, i1, _, _, w00, w10, w01, w11, _ = cell_weights(
            px[k], py[k], x0, y0, dx, dy, ny, nx, closed, perx, pery
        )
        if w00 > 0.0:
            out[j, i] += w00 * q[k]
        if w10 > 0.0:
            out[j, i1] += w10 * q[k]
        if w01 > 0.0:
            out[j1, i] += w01 * q[k]
        if w11 > 0.0:
            out[j1, i1] += w11 * q[k]
