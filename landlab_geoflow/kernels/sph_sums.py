"""SPH summations over pair lists: heights with variable smoothing length, cross-phase
interpolation and Shepard-normalised interpolation (docs/flow.md, Heights and smoothing
length).

All loops gather over a compressed-row pair list (``start``, ``index``) from
:func:`~landlab_geoflow.kernels.neighbours.build_pairs`, in a fixed order, so the
results are independent of the thread count.
"""

import math

import numpy as np
from numba import njit, prange

from .neighbours import min_image
from .sph_kernel import w_and_rdwdr_cubic, w_cubic, w_cubic_inv


@njit(cache=True, fastmath=True, inline="always")
def _height_sums(i, start, index, x, y, m, li, px, py, dim, gamma, aghost):
    """Wall-corrected height sum and grad-h sum alpha of particle i for length li."""
    s = 0.0
    a = 0.0
    lim2 = 4.0 * li * li
    inv_l = 1.0 / li
    for p in range(start[i], start[i + 1]):
        j = index[p]
        dx = min_image(x[i] - x[j], px)
        dy = min_image(y[i] - y[j], py)
        r2 = dx * dx + dy * dy
        if r2 >= lim2:
            continue
        w, rdw = w_and_rdwdr_cubic(math.sqrt(r2), inv_l, dim)
        s += m[j] * w
        a -= m[j] * rdw
    s /= gamma[i]
    return s, a + s * aghost[i]


@njit(cache=True, inline="always")
def _length(m, h, kappa, dim, a0, s0, gam):
    """Smoothing length of a particle of mass m at height h, and the exponent p of
    ``l ~ h^-p`` at that height.

    Isotropic law ``l = kappa (m / h)^(1/dim)`` (p = 1/dim), unless ``gam > 1/dim``
    and the particle's area ``A = m / h`` exceeds ``s0`` seeding areas ``a0``: then
    ``l = kappa (a0 s0)^(1/2) (A / (a0 s0))^gam`` (p = gam; continuous at the onset).
    """
    if gam * dim > 1.0:
        s = m / (h * a0)
        if s > s0:
            return kappa * math.sqrt(a0 * s0) * (s / s0) ** gam, gam
    return kappa * (m / h) ** (1.0 / dim), 1.0 / dim


@njit(cache=True, parallel=True, fastmath=True)
def height_newton(
    start, index, x, y, m, h, kappa, ell_lo, ell_hi, px, py, iters, tol, dim, gamma, aghost,
    a0=1.0, s0=1.0, gam=0.0,
):  # fmt: skip
    """Heights h_i = sum_j m_j W(r_ij, l_i) with l_i = kappa (m_i / h_i)^(1/dim).

    Rodriguez-Paz & Bonet (2005) Newton iteration on the coupled height and
    smoothing length, starting from ``h`` (the previous values), at most
    ``iters`` iterations per particle, stopping when ``|R| / h < tol``. The
    smoothing length of particle i is kept in ``[ell_lo[i], ell_hi[i]]`` (the
    pair list must hold every neighbour within ``2 ell_hi``); a particle whose
    length hits a bound keeps the plain summation height for that length.
    ``gamma`` (1 away from walls) is the open fraction of each kernel: height sums
    are divided by it, so walls do not lower the heights (kernel truncation);
    ``aghost`` is the wall ghosts' share of alpha per unit height (0 away from walls).

    ``a0``, ``s0``, ``gam``: the stretched law of :func:`_length` (default off): a
    particle whose area exceeds ``s0`` seeding areas ``a0`` gets ``l ~ A^gam``; the
    Newton step is then the one of ``l = C h^-gam``,
    ``h <- h - R h / (h (1 - gam dim) + gam dim R + gam alpha)``.

    Returns
    -------
    h, ell, omega : ndarray
        Heights, smoothing lengths and the grad-h factor
        ``Omega_i = alpha_i / (dim h_i)`` with ``alpha_i = -sum_j m_j r_ij dW/dr``
        (1 for a uniform lattice with constant smoothing length).
    """
    n = x.shape[0]
    h_out = np.empty(n)
    ell_out = np.empty(n)
    om_out = np.empty(n)
    for i in prange(n):
        lo = ell_lo[i]
        hi_l = ell_hi[i]
        hi = h[i] if h[i] > 0.0 else m[i] / lo**dim
        li = min(max(_length(m[i], hi, kappa, dim, a0, s0, gam)[0], lo), hi_l)
        for _ in range(iters):
            s, a = _height_sums(i, start, index, x, y, m, li, px, py, dim, gamma, aghost)
            res = hi - s
            clamped = li <= lo or li >= hi_l
            if clamped or s <= 0.0:
                hi = s if s > 0.0 else m[i] / hi_l**dim
            else:
                p = _length(m[i], hi, kappa, dim, a0, s0, gam)[1]
                if p * dim == 1.0:
                    den = dim * res + a
                    if den > 0.0:
                        hi = hi * (1.0 - dim * res / den)
                    else:
                        hi = s
                else:
                    den = hi * (1.0 - p * dim) + p * dim * res + p * a
                    step = hi - res * hi / den if den > 0.0 else s
                    hi = step if step > 0.0 else s  # a step past zero: the summation
            li_new = min(max(_length(m[i], hi, kappa, dim, a0, s0, gam)[0], lo), hi_l)
            done = abs(res) < tol * hi
            li = li_new
            if done:
                break
        # final consistent summation with the final length
        s, a = _height_sums(i, start, index, x, y, m, li, px, py, dim, gamma, aghost)
        h_out[i] = s
        ell_out[i] = li
        om = a / (dim * s) if s > 0.0 else 1.0
        clamped = li <= lo or li >= hi_l
        om_out[i] = 1.0 if clamped else min(max(om, 0.2), 5.0)
    return h_out, ell_out, om_out


@njit(cache=True, parallel=True, fastmath=True)
def cross_height(start, index, xt, yt, ellt, xs, ys, ms, ells, px, py, dim):
    """Height of the source phase at target points: sum_k m_k W(r_ik, l_i).

    Gather form with the *target's* smoothing length (not the pair mean
    (l_i + l_k)/2): phases that occupy the same positions then see identical
    kernels, so a uniform porosity stays uniform (docs/flow.md, Heights and
    smoothing length).
    ``ells`` is accepted for symmetry of the signature and not used.
    """
    n = xt.shape[0]
    out = np.zeros(n)
    for i in prange(n):
        s = 0.0
        lim2 = 4.0 * ellt[i] * ellt[i]
        inv_l = 1.0 / ellt[i]
        for p in range(start[i], start[i + 1]):
            k = index[p]
            dx = min_image(xt[i] - xs[k], px)
            dy = min_image(yt[i] - ys[k], py)
            r2 = dx * dx + dy * dy
            if r2 < lim2:
                s += ms[k] * w_cubic_inv(math.sqrt(r2), inv_l, dim)
        out[i] = s
    return out


@njit(cache=True, parallel=True, fastmath=True)
def _areas(ms, hs):
    """Particle areas ``m / h`` (0 where the height is not positive)."""
    area = np.zeros(ms.shape[0])
    for k in prange(ms.shape[0]):
        if hs[k] > 0.0:
            area[k] = ms[k] / hs[k]
    return area


@njit(cache=True, inline="always", fastmath=True)
def _row_weights(i, start, index, xt, yt, ellt, xs, ys, num, den, px, py, dim, wts):
    """Shepard weights ``A_k W(r_ik, l_i)``, ``A_k = num_k / den_k``, of row i of a pair
    list into ``wts`` (0 where ``den_k <= 0`` and for pairs outside the target's support);
    returns their sum."""
    wsum = 0.0
    lim2 = 4.0 * ellt[i] * ellt[i]
    inv_l = 1.0 / ellt[i]
    for p in range(start[i], start[i + 1]):
        k = index[p]
        w = 0.0
        if den[k] > 0.0:
            dx = min_image(xt[i] - xs[k], px)
            dy = min_image(yt[i] - ys[k], py)
            r2 = dx * dx + dy * dy
            if r2 < lim2:
                w = num[k] / den[k] * w_cubic_inv(math.sqrt(r2), inv_l, dim)
        wts[p] = w
        wsum += w
    return wsum


@njit(cache=True, parallel=True, fastmath=True)
def shepard(start, index, xt, yt, ellt, xs, ys, ms, hs, ells, values, px, py, dim):
    """Shepard-normalised interpolation of source values to target points.

    ``<f>(x_i) = sum_k A_k f_k W_ik / sum_k A_k W_ik`` with particle areas
    ``A_k = m_k / h_k`` and ``W_ik = W(r_ik, l_i)`` (target's length, as in
    :func:`cross_height`).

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
    area = _areas(ms, hs)
    one = np.ones(xs.shape[0])
    wts = np.empty(index.shape[0])
    for i in prange(n):
        wsum = _row_weights(i, start, index, xt, yt, ellt, xs, ys, area, one, px, py, dim, wts)
        weight[i] = wsum
        for p in range(start[i], start[i + 1]):
            w = wts[p]
            if w != 0.0:
                k = index[p]
                for c in range(q):
                    out[i, c] += w * values[k, c]
        if wsum > 0.0:
            for c in range(q):
                out[i, c] /= wsum
    return out, weight


@njit(cache=True, parallel=True, fastmath=True)
def point_interpolate(start, index, xt, yt, xs, ys, ms, hs, ells, values, px, py, dim):
    """SPH height and Shepard-mean values of a particle set at arbitrary points.

    Scatter form with each source particle's own smoothing length:
    ``h(x) = sum_k m_k W(r_k, l_k)``, ``<f>(x) = sum_k A_k f_k W / sum_k A_k W``.

    Returns
    -------
    h : ndarray (n_target,)
    mean : ndarray (n_target, q)
        Zero where no particle reaches the point.
    """
    n = xt.shape[0]
    q = values.shape[1]
    h = np.zeros(n)
    out = np.zeros((n, q))
    for i in prange(n):
        s = 0.0
        wsum = 0.0
        for p in range(start[i], start[i + 1]):
            k = index[p]
            dx = min_image(xt[i] - xs[k], px)
            dy = min_image(yt[i] - ys[k], py)
            w = w_cubic(math.sqrt(dx * dx + dy * dy), ells[k], dim)
            s += ms[k] * w
            if hs[k] > 0.0:
                a = ms[k] / hs[k] * w
                wsum += a
                for c in range(q):
                    out[i, c] += a * values[k, c]
        h[i] = s
        if wsum > 0.0:
            for c in range(q):
                out[i, c] /= wsum
    return h, out


@njit(cache=True, parallel=True, fastmath=True)
def shepard_weights(start, index, xt, yt, ellt, xs, ys, ms, hs, px, py, dim):
    """The normalised weights of :func:`shepard`, one per pair of the list.

    ``weights[p] = A_k W_ik / sum_k A_k W_ik`` for pair ``p = (i, k)`` (0 for pairs
    outside the support and for empty rows): applying them with
    :func:`landlab_geoflow.kernels.cross_interpolation.other_phase_values` gives
    :func:`shepard`'s interpolant of any values without
    evaluating the kernel again.
    """
    n = xt.shape[0]
    wts = np.empty(index.shape[0])
    for i in prange(n):
        wsum = _row_weights(i, start, index, xt, yt, ellt, xs, ys, ms, hs, px, py, dim, wts)
        if wsum > 0.0:
            inv = 1.0 / wsum
            for p in range(start[i], start[i + 1]):
                wts[p] *= inv
    return wts
