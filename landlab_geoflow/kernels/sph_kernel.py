"""SPH smoothing kernel (cubic B-spline, Monaghan & Lattanzio 1985), support 2l, in 1-D or 2-D.

``W(r, l) = sigma [1 - 1.5 q^2 + 0.75 q^3]`` for ``0 <= q < 1``,
``sigma 0.25 (2 - q)^3`` for ``1 <= q < 2`` and 0 beyond, with ``q = r / l``,
``sigma_1 = 2 / (3 l)`` and ``sigma_2 = 10 / (7 pi l^2)`` (docs/flow.md, Heights and
smoothing length).

Examples
--------
>>> import math
>>> round(w_cubic(0.0, 1.0, 2) * 7 * math.pi / 10, 12), round(w_cubic(0.0, 1.0, 1) * 1.5, 12)
(1.0, 1.0)
>>> w_cubic(2.0, 1.0, 2), dwdr_cubic(0.0, 1.0, 2)
(0.0, 0.0)
"""

import math

from numba import njit

_SIG2 = 10.0 / (7.0 * math.pi)
_SIG1 = 2.0 / 3.0


@njit(cache=True, inline="always")
def w_cubic(r, ell, dim):
    """Kernel value W(r, l) (1/m^dim)."""
    return w_cubic_inv(r, 1.0 / ell, dim)


@njit(cache=True, inline="always")
def dwdr_cubic(r, ell, dim):
    """Radial derivative dW/dr (1/m^(dim+1)); zero at r = 0."""
    return dwdr_cubic_inv(r, 1.0 / ell, dim)


@njit(cache=True, inline="always")
def dwdr_cubic_inv(r, inv_ell, dim):
    """:func:`dwdr_cubic` from the inverse smoothing length (no division; hot loops).

    Branch-free: with ``t = max(2 - q, 0)`` and ``u = max(1 - q, 0)``,
    ``dW/dr = sigma/l (3 u^2 - 0.75 t^2)`` on the whole support and 0 beyond.
    """
    q = r * inv_ell
    s = (_SIG1 if dim == 1 else _SIG2 * inv_ell) * inv_ell * inv_ell
    t = max(2.0 - q, 0.0)
    u = max(1.0 - q, 0.0)
    return s * (3.0 * u * u - 0.75 * t * t)


@njit(cache=True, inline="always")
def w_and_rdwdr_cubic(r, inv_ell, dim):
    """``(W(r, l), r dW/dr)`` together from the inverse smoothing length (hot loops)."""
    return w_cubic_inv(r, inv_ell, dim), r * dwdr_cubic_inv(r, inv_ell, dim)


@njit(cache=True, inline="always")
def w_cubic_inv(r, inv_ell, dim):
    """:func:`w_cubic` from the inverse smoothing length (no division; hot loops).

    Branch-free: ``W = sigma (t^3 / 4 - u^3)`` with ``t``, ``u`` as in
    :func:`dwdr_cubic_inv`.
    """
    q = r * inv_ell
    s = (_SIG1 if dim == 1 else _SIG2 * inv_ell) * inv_ell
    t = max(2.0 - q, 0.0)
    u = max(1.0 - q, 0.0)
    return s * (0.25 * t * t * t - u * u * u)
