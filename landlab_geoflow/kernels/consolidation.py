"""Consolidation column kernels (docs/pore_consolidation.md; paper eqs 5, 32, 38).

One finite-difference column per solid particle on the normalised coordinate
``zeta = x3 / (alpha h)`` in [0, 1], ``N`` equally spaced nodes, node 0 at the
bed and node ``N - 1`` at the water table. Arrays are 2-D ``p[column, node]``
(C-contiguous, Pa). Per step and column the equation

    dp/dt = c_v / (alpha h)^2 d2p/dzeta2 + S(zeta)

is advanced with the dimensionless diffusion number ``r = c_v dt / (alpha h dzeta)^2``
and the source *increment over the step* ``S dt = a + b (1 - zeta)`` (loading
and porosity terms, integrated exactly by the caller). Boundary conditions:
``p = 0`` at the top (drained water table); at the base either impermeable
(``dp/dzeta = 0`` by a ghost node, second order) or drained (Dirichlet value
``base_value``).

Schemes:

* :func:`implicit_step` with ``method=0``: backward Euler (L-stable, first order
  in time);
* ``method=1`` (default of the component): TR-BDF2 with ``gamma = 2 - sqrt(2)``
  (a trapezoidal stage then a BDF2 stage, same tridiagonal matrix): second order,
  L-stable (no Crank-Nicolson ringing when the step is far above the explicit
  limit), exact for the source terms alone;
* :func:`ftcs_step`: the paper's explicit scheme, sub-cycled to ``r <= r_max``.

Examples
--------
Terzaghi's uniform initial pressure, 21 nodes, ``r = 0.4``, to ``T_v = 0.2``:

>>> import numpy as np
>>> p = initial_profile(np.array([1.0]), np.array([0.0]), np.array([1.0]), 21)
>>> float(p[0, -1]), float(p[0, 0])
(0.0, 1.0)
>>> zero = np.zeros(1)
>>> imp = np.zeros(1, dtype=np.bool_)
>>> for _ in range(200):  # dt = 0.4 dzeta^2 = 1e-3
...     implicit_step(p, np.full(1, 0.4), zero, zero, imp, zero, 1)
>>> round(float(p[0, 0]), 3)  # analytic u_b/u0 = 0.77231
0.772
>>> p = initial_profile(np.array([1.0]), np.array([1.0]), np.array([0.0]), 21)
>>> n_sub = ftcs_step(p, np.full(1, 4.0), zero, zero, imp, zero, 0.45)
>>> int(n_sub[0])
9
"""

import math

import numpy as np
from numba import njit, prange

__all__ = [
    "TRBDF2_GAMMA",
    "basal_gradient",
    "ftcs_step",
    "ftcs_substeps",
    "implicit_step",
    "initial_profile",
    "source_increments",
    "thomas_solve",
    "trapezoidal_mean",
]

#: Stage fraction of TR-BDF2 (2 - sqrt(2)): both stages then share one matrix.
TRBDF2_GAMMA = 2.0 - math.sqrt(2.0)


@njit(cache=True)
def thomas_solve(lower, diag, upper, rhs, cp, x):
    """Solve a tridiagonal system in place of ``x`` (Thomas algorithm, no pivoting).

    ``lower[i]`` multiplies ``x[i-1]`` (``lower[0]`` unused), ``upper[i]``
    multiplies ``x[i+1]`` (``upper[-1]`` unused); ``cp`` is scratch of the same
    length. Stable for the diagonally dominant matrices used here.

    Examples
    --------
    >>> import numpy as np
    >>> a = np.array([0.0, -1.0, -1.0]); b = np.array([2.0, 2.0, 2.0])
    >>> c = np.array([-1.0, -1.0, 0.0]); d = np.array([1.0, 0.0, 1.0])
    >>> x = np.empty(3); thomas_solve(a, b, c, d, np.empty(3), x)
    >>> [round(float(v), 12) for v in x]
    [1.0, 1.0, 1.0]
    """
    n = diag.shape[0]
    beta = diag[0]
    cp[0] = upper[0] / beta
    x[0] = rhs[0] / beta
    for i in range(1, n):
        beta = diag[i] - lower[i] * cp[i - 1]
        cp[i] = upper[i] / beta
        x[i] = (rhs[i] - lower[i] * x[i - 1]) / beta
    for i in range(n - 2, -1, -1):
        x[i] -= cp[i] * x[i + 1]


@njit(cache=True, inline="always")
def _fill_matrix(k, drained, lower, diag, upper):
    """``I - k D2`` with the column's boundary rows (top Dirichlet, base Neumann/Dirichlet)."""
    n = diag.shape[0]
    for j in range(1, n - 1):
        lower[j] = -k
        diag[j] = 1.0 + 2.0 * k
        upper[j] = -k
    if drained:
        diag[0] = 1.0
        upper[0] = 0.0
    else:  # ghost node p[-1] = p[1]
        diag[0] = 1.0 + 2.0 * k
        upper[0] = -2.0 * k
    lower[0] = 0.0
    lower[n - 1] = 0.0
    diag[n - 1] = 1.0
    upper[n - 1] = 0.0


@njit(cache=True, inline="always")
def _laplacian(p, j, n, drained):
    """Second difference ``p[j-1] - 2 p[j] + p[j+1]`` with the ghost node at the base."""
    if j == 0:
        return 0.0 if drained else 2.0 * (p[1] - p[0])
    if j == n - 1:
        return 0.0
    return p[j - 1] - 2.0 * p[j] + p[j + 1]


_CHUNK = 64  # columns per parallel chunk of the column solvers


@njit(cache=True, parallel=True)
def implicit_step(p, r, src_const, src_slope, drained, base_value, method):
    """Advance every column one implicit step in place.

    Parameters
    ----------
    p : ndarray of float, shape (m, N)
        Excess pore pressure at the nodes (Pa), updated in place.
    r : ndarray of float, shape (m,)
        Diffusion number ``c_v dt / (alpha h dzeta)^2`` of each column (>= 0).
    src_const, src_slope : ndarray of float, shape (m,)
        Source increment over the step, ``a + b (1 - zeta)`` (Pa).
    drained : ndarray of bool, shape (m,)
        Drained (Dirichlet) base instead of the impermeable one.
    base_value : ndarray of float, shape (m,)
        Basal Dirichlet value (Pa), used where drained: it is imposed on the
        column from the start of the step (a base that has just become drained
        jumps to it at once, as in the analytic problem) to its end.
    method : int
        0 backward Euler, 1 TR-BDF2.
    """
    m, n = p.shape
    g = 2.0 - math.sqrt(2.0)
    a2 = 1.0 / (g * (2.0 - g))
    b2 = (1.0 - g) ** 2 / (g * (2.0 - g))
    c2 = (1.0 - g) / (2.0 - g)
    dz = 1.0 / (n - 1)
    # columns in chunks, each with its own scratch: one allocation per chunk and no
    # array views per column (their reference counts are atomic, contended between
    # threads); every column is solved alone, so the chunks do not change the result
    n_chunk = (m + _CHUNK - 1) // _CHUNK
    for c in prange(n_chunk):
        work = np.empty((7, n))
        lower, diag, upper, rhs, cp, x, col = (work[0], work[1], work[2], work[3], work[4],
                                               work[5], work[6])  # fmt: skip
        for i in range(c * _CHUNK, min((c + 1) * _CHUNK, m)):
            for j in range(n):
                col[j] = p[i, j]
            dr = drained[i]
            if dr:  # the drained base holds its value from the start of the step
                col[0] = base_value[i]
            if method == 0:
                _fill_matrix(r[i], dr, lower, diag, upper)
                for j in range(n):
                    rhs[j] = col[j] + src_const[i] + src_slope[i] * (1.0 - j * dz)
            else:
                k = 0.5 * g * r[i]  # trapezoidal stage to t + gamma dt
                _fill_matrix(k, dr, lower, diag, upper)
                for j in range(n):
                    rhs[j] = (
                        col[j]
                        + k * _laplacian(col, j, n, dr)
                        + g * (src_const[i] + src_slope[i] * (1.0 - j * dz))
                    )
                rhs[n - 1] = 0.0
                if dr:
                    rhs[0] = base_value[i]
                thomas_solve(lower, diag, upper, rhs, cp, x)
                for j in range(n):  # BDF2 stage: same matrix since c2 = gamma / 2
                    rhs[j] = (
                        a2 * x[j]
                        - b2 * col[j]
                        + c2 * (src_const[i] + src_slope[i] * (1.0 - j * dz))
                    )
            rhs[n - 1] = 0.0
            if dr:
                rhs[0] = base_value[i]
            thomas_solve(lower, diag, upper, rhs, cp, x)
            for j in range(n):
                p[i, j] = x[j]


@njit(cache=True)
def ftcs_substeps(r, r_max):
    """Sub-steps ``ceil(r / r_max)`` (at least 1) that keep FTCS at ``r <= r_max``.

    >>> import numpy as np
    >>> [int(v) for v in ftcs_substeps(np.array([0.0, 0.45, 0.46, 10.0]), 0.45)]
    [1, 1, 2, 23]
    """
    m = r.shape[0]
    out = np.ones(m, dtype=np.int64)
    for i in range(m):
        if r[i] > r_max:
            out[i] = int(math.ceil(r[i] / r_max * (1.0 - 1e-12)))
    return out


@njit(cache=True, parallel=True)
def ftcs_step(p, r, src_const, src_slope, drained, base_value, r_max):
    """Advance every column with the explicit FTCS scheme, sub-cycled to ``r <= r_max``.

    Same arguments as :func:`implicit_step`; the source increment is spread
    evenly over the sub-steps and a drained base is held at ``base_value``.
    FTCS is stable only for ``r <= 1/2``: pass ``r_max = np.inf`` to take one
    step whatever ``r`` (used by the negative test). Returns the sub-step
    counts (int64, shape (m,)).
    """
    m, n = p.shape
    n_sub = ftcs_substeps(r, r_max)
    dz = 1.0 / (n - 1)
    for i in prange(m):
        col = p[i]
        new = np.empty(n)
        ns = n_sub[i]
        rs = r[i] / ns
        a = src_const[i] / ns
        b = src_slope[i] / ns
        dr = drained[i]
        if dr:
            col[0] = base_value[i]
        for _ in range(ns):
            for j in range(n):
                new[j] = col[j] + rs * _laplacian(col, j, n, dr) + a + b * (1.0 - j * dz)
            new[n - 1] = 0.0
            if dr:
                new[0] = base_value[i]
            for j in range(n):
                col[j] = new[j]
    return n_sub


@njit(cache=True, parallel=True)
def source_increments(h_old, h_new, n_old, n_new, alpha, rho_2, rho_1p, g_n, modulus, n_floor):
    """Source increments over one step, ``S dt = a + b (1 - zeta)`` (Pa), per column.

    Loading (paper eq 38; docs/pore_consolidation.md, Equation):
    ``g_n (h_new - h_old) [(1 - alpha) rho_2 +
    alpha rho'_1 (1 - zeta)]``, with the closure values at the end of the step.
    Porosity: the exact integral of ``-E_m / (1 - n) dn/dt``,
    ``E_m ln[(1 - n_new') / (1 - n_old')]`` with ``n' = max(n, n_floor)``: the
    term is inactive while n sits at the floor of the two-layer closure (pass
    ``n_floor = -1`` for no floor). Returns ``(a, b)``.

    >>> import numpy as np
    >>> one = np.ones(1)
    >>> a, b = source_increments(one, one, np.array([0.42]), np.array([0.41]), one,
    ...                          one, one, one, 1e7, -1.0)
    >>> round(float(a[0]), 1), float(b[0])
    (170944.3, 0.0)
    """
    m = h_old.shape[0]
    a = np.empty(m)
    b = np.empty(m)
    top = 1.0 - 1e-12
    for i in prange(m):
        dh = h_new[i] - h_old[i]
        n0 = min(max(n_old[i], n_floor, 0.0), top)
        n1 = min(max(n_new[i], n_floor, 0.0), top)
        a[i] = g_n[i] * dh * (1.0 - alpha[i]) * rho_2[i] + modulus * (
            math.log(1.0 - n1) - math.log(1.0 - n0)
        )
        b[i] = g_n[i] * dh * alpha[i] * rho_1p[i]
    return a, b


@njit(cache=True, parallel=True)
def initial_profile(scale, slope_weight, const_weight, n):
    """Initial excess pressure ``scale (const_weight + slope_weight (1 - zeta))``, top = 0.

    With ``scale = r_u0 g_n h``, ``const_weight = (1 - alpha) rho_2`` and
    ``slope_weight = alpha rho'_1`` this is the initial condition of
    docs/pore_consolidation.md, Initial condition (a fraction
    ``r_u0`` of the effective overburden); the top node is the drained water
    table and is set to 0. Returns shape ``(m, n)``.
    """
    m = scale.shape[0]
    p = np.empty((m, n))
    dz = 1.0 / (n - 1)
    for i in prange(m):
        for j in range(n - 1):
            p[i, j] = scale[i] * (const_weight[i] + slope_weight[i] * (1.0 - j * dz))
        p[i, n - 1] = 0.0
    return p


@njit(cache=True, parallel=True)
def trapezoidal_mean(p):
    """Depth average over zeta in [0, 1] by the trapezoidal rule, per column.

    >>> import numpy as np
    >>> float(trapezoidal_mean(np.array([[1.0, 0.5, 0.0]]))[0])
    0.5
    """
    m, n = p.shape
    out = np.empty(m)
    for i in prange(m):
        s = 0.5 * (p[i, 0] + p[i, n - 1])
        for j in range(1, n - 1):
            s += p[i, j]
        out[i] = s / (n - 1)
    return out


@njit(cache=True, parallel=True)
def basal_gradient(p, column_height, drained):
    """``d p / d x3`` at the base (Pa/m), positive when pressure increases upward.

    Second-order one-sided difference ``(-3 p0 + 4 p1 - p2) / (2 dx3)`` with
    ``dx3 = column_height / (N - 1)`` on drained bases; exactly 0 on impermeable
    bases (the boundary condition) and on dry columns (``column_height <= 0``).

    >>> import numpy as np
    >>> p = np.array([[-2.0, -1.0, 0.0]])
    >>> float(basal_gradient(p, np.array([1.0]), np.array([True]))[0])
    2.0
    """
    m, n = p.shape
    out = np.zeros(m)
    for i in prange(m):
        if drained[i] and column_height[i] > 0.0:
            dx3 = column_height[i] / (n - 1)
            out[i] = (-3.0 * p[i, 0] + 4.0 * p[i, 1] - p[i, 2]) / (2.0 * dx3)
    return out
