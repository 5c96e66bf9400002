"""The other phase's values at each particle, in one pass over two pair lists, numba.

At a particle ``i`` of one phase (own phase ``a``, other phase ``b``) the other
phase's value is ``f_b(i) = f_i + (<f>_b(x_i) - <f>_a(x_i))``: the particle's own
value plus the difference of the two phases' Shepard interpolants at its position
(both with the particle's kernel, so smoothing errors cancel and phases moving
together see no relative velocity). Where a co-located partner ``k`` of the other
phase exists the result is blended with the partner's value,
``phi f_k + (1 - phi) f_b(i)``. Columns of the other phase's values beyond the own
phase's are interpolated only (``<f>_b(x_i)``, blended with the partner's value).

The sums run over each row in the pair list's order in strict IEEE arithmetic (no
fast-math reordering or contraction), so results do not depend on the number of
threads and equal values in both phases cancel exactly.
"""

import numpy as np
from numba import njit, prange


@njit(cache=True, parallel=True)
def other_phase_values(
    own_start, own_index, own_wts, cross_start, cross_index, cross_wts, own_vals, other_vals,
    partner, phi,
):  # fmt: skip
    """The other phase's values at every particle of the own phase.

    Parameters
    ----------
    own_start, own_index, own_wts : ndarray
        The own phase's pair list (targets: own particles, sources: own particles)
        and its normalised Shepard weights.
    cross_start, cross_index, cross_wts : ndarray
        The pair list from own particles to the other phase's particles and its weights.
    own_vals : ndarray, shape (n_own, q)
    other_vals : ndarray, shape (n_other, q_other), ``q_other >= q``
    partner : ndarray of int64, shape (n_own,)
        Index of the co-located partner of the other phase, or -1.
    phi : ndarray, shape (n_own,)
        The partner's blending weight.

    Returns
    -------
    out : ndarray, shape (n_own, q_other)

    Examples
    --------
    >>> import numpy as np
    >>> start = np.array([0, 1], dtype=np.int64)
    >>> index = np.array([0], dtype=np.int32)
    >>> one = np.ones(1)
    >>> own, other = np.array([[1.0]]), np.array([[3.0, 7.0]])
    >>> other_phase_values(start, index, one, start, index, one, own, other,
    ...                    np.array([-1]), np.zeros(1)).tolist()
    [[3.0, 7.0]]
    """
    n = own_start.shape[0] - 1
    q = own_vals.shape[1]
    qo = other_vals.shape[1]
    out = np.zeros((n, qo))
    own_sum = np.zeros((n, q))
    for i in prange(n):
        _row_sum(i, cross_start, cross_index, cross_wts, other_vals, out)
        _row_sum(i, own_start, own_index, own_wts, own_vals, own_sum)
        _combine(i, out, own_sum, own_vals, other_vals, partner, phi)
    return out


@njit(cache=True)
def _row_sum(i, start, index, wts, vals, out):
    """``out[i] += sum_p wts[p] vals[index[p]]`` over row i (one code for both
    interpolants, so that equal values give equal sums)."""
    for p in range(start[i], start[i + 1]):
        w = wts[p]
        if w != 0.0:
            k = index[p]
            for c in range(vals.shape[1]):
                out[i, c] += w * vals[k, c]


@njit(cache=True)
def _combine(i, out, own_sum, own_vals, other_vals, partner, phi):
    """Own value plus the difference of the interpolants, then the partner blend."""
    q = own_vals.shape[1]
    for c in range(q):
        out[i, c] = own_vals[i, c] + (out[i, c] - own_sum[i, c])
    k = partner[i]
    if k >= 0:
        f = phi[i]
        g = 1.0 - f
        for c in range(out.shape[1]):
            out[i, c] = f * other_vals[k, c] + g * out[i, c]
