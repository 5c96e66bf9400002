"""SPH summations over pair lists: heights with variable smoothing length, cross-phase
interpolation and Shepard-normalised interpolation (model-spec §7.1-7.2).

All loops gather over a compressed-row pair list (``start``, ``index``) from
:func:`~landlab_geoflow.kernels.neighbours.build_pairs`, in a fixed order, so the
results are independent of the thread count.
"""

import math

import numpy as np
from numba import njit, prange

from .neighbours import min_image
from .sph_kernel import dwdr_cubic, w_cubic


@njit(cache=True, parallel=True)
def height_newton(start, index, x, y, m, h, kappa, ell_lo, ell_hi, px, py, iters, tol):
    """Heights h_i = sum_j m_j W(r_ij, l_i) with l_i = kappa (m_i / h_i)^(1/2).

    Rodriguez-Paz & Bonet (2005) Newton iteration on the coupled height and
    smoothing length, starting from ``h`` (the previous values), at most
    ``iters`` iterations per particle, stopping when ``|R| / h < tol``. The
    smoothing length of particle i is kept in ``[ell_lo[i], ell_hi[i]]`` (the
    pair list must hold every neighbour within ``2 ell_hi``); a particle whose
    length hits a bound keeps the plain summation height for that length.

    Returns
    -------
    h, ell : ndarray
    """
    n = x.shape[0]
    h_out = np.empty(n)
    ell_out = np.empty(n)
    for i in prange(n):
        lo = ell_lo[i]
        hi_l = ell_hi[i]
        hi = h[i] if h[i] > 0.0 else m[i] / (lo * lo)
        li = min(max(kappa * math.sqrt(m[i] / hi), lo), hi_l)
        for _ in range(iters):
            s = 0.0
            a = 0.0
            for p in range(start[i], start[i + 1]):
                j = index[p]
                dx = min_image(x[i] - x[j], px)
                dy = min_image(y[i] - y[j], py)
                r = math.sqrt(dx * dx + dy * dy)
                s += m[j] * w_cubic(r, li)
                a -= m[j] * r * dwdr_cubic(r, li)
            res = hi - s
            clamped = li <= lo or li >= hi_l
            if clamped:
                hi = s
            else:
                den = 2.0 * res + a
                if den > 0.0:
                    hi = hi * (1.0 - 2.0 * res / den)
                else:
                    hi = s
            li_new = min(max(kappa * math.sqrt(m[i] / hi), lo), hi_l)
            done = abs(res) < tol * hi
            li = li_new
            if done:
                break
        # final consistent summation with the final length
        s = 0.0
        for p in range(start[i], start[i + 1]):
            j = index[p]
            dx = min_image(x[i] - x[j], px)
            dy = min_image(y[i] - y[j], py)
            s += m[j] * w_cubic(math.sqrt(dx * dx + dy * dy), li)
        h_out[i] = s
        ell_out[i] = li
    return h_out, ell_out


@njit(cache=True, parallel=True)
def cross_height(start, index, xt, yt, ellt, xs, ys, ms, ells, px, py):
    """Height of the source phase at target points: sum_k m_k W(r_ik, (l_i + l_k) / 2)."""
    n = xt.shape[0]
    out = np.zeros(n)
    for i in prange(n):
        s = 0.0
        for p in range(start[i], start[i + 1]):
            k = index[p]
            dx = min_image(xt[i] - xs[k], px)
            dy = min_image(yt[i] - ys[k], py)
            s += ms[k] * w_cubic(math.sqrt(dx * dx + dy * dy), 0.5 * (ellt[i] + ells[k]))
        out[i] = s
    return out


@njit(cache=True, parallel=True)
def shepard(start, index, xt, yt, ellt, xs, ys, ms, hs, ells, values, px, py):
    """Shepard-normalised interpolation of source values to target points.

    ``<f>(x_i) = sum_k A_k f_k W_ik / sum_k A_k W_ik`` with particle areas
    ``A_k = m_k / h_k`` and ``W_ik = W(r_ik, (l_i + l_k) / 2)``.

    Parameters
    ----------
    values : ndarray, shape (n_source, q)

    Returns
    -------
    out : ndarray, shape (n_target, q)
        Zero where no source particle is within reach.
    weight : ndarray, shape (n_target,)
        ``sum_k A_k W_ik`` (the Shepard denominator, ~1 inside the source phase).
    """
    n = xt.shape[0]
    q = values.shape[1]
    out = np.zeros((n, q))
    weight = np.zeros(n)
    for i in prange(n):
        wsum = 0.0
        for p in range(start[i], start[i + 1]):
            k = index[p]
            if hs[k] <= 0.0:
                continue
            dx = min_image(xt[i] - xs[k], px)
            dy = min_image(yt[i] - ys[k], py)
            w = ms[k] / hs[k] * w_cubic(math.sqrt(dx * dx + dy * dy), 0.5 * (ellt[i] + ells[k]))
            wsum += w
            for c in range(q):
                out[i, c] += w * values[k, c]
        weight[i] = wsum
        if wsum > 0.0:
            for c in range(q):
                out[i, c] /= wsum
    return out, weight
