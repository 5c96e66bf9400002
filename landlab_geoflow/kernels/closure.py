"""Two-layer closure (docs/flow.md, Closure; paper eqs 6-12, 26-30), per particle or node.

Given the partial heights h_s and h_w at a point, return porosity n, the
relative height alpha of the saturated layer, the total height h and the air
height h_a; and the layer densities. ``two_layer = False`` gives the paper's
"previous model": alpha = 1 and n = h_w / (h_s + h_w) unclamped (a mass with
no water at all has alpha = 0 in both models: no water table, no buoyancy).

Examples
--------
>>> import numpy as np
>>> n, a, h, ha = closure(np.array([6.0]), np.array([3.0]), True, 0.4, 0.0)
>>> float(n[0]), round(float(a[0]), 12), float(h[0]), round(float(ha[0]), 12)
(0.4, 0.75, 10.0, 1.0)
>>> n, a, h, ha = closure(np.array([6.0]), np.array([3.0]), False, 0.4, 0.0)
>>> round(float(n[0]), 12), float(a[0]), float(h[0]), float(ha[0])
(0.333333333333, 1.0, 9.0, 0.0)
"""

import numpy as np
from numba import njit, prange


@njit(cache=True, inline="always")
def closure_point(hs, hw, two_layer, n_min, s_r):
    """Closure at one point: returns (n, alpha, h, h_air)."""
    if hs <= 0.0:
        return 1.0, 1.0, max(hw, 0.0), 0.0
    if hw <= 0.0:  # dry mass: no water table (alpha = 0), no buoyancy
        if not two_layer:
            return 0.0, 0.0, hs, 0.0
        h = hs / (1.0 - n_min)
        return n_min, 0.0, h, n_min * h
    n_raw = hw / (hs + hw)
    if not two_layer or n_raw >= n_min:
        return n_raw, 1.0, hs + hw, 0.0
    ratio = (1.0 - n_min) / n_min * hw / hs
    alpha = (ratio - s_r) / (1.0 - s_r)
    if alpha < 0.0:
        alpha = 0.0
        s_eff = ratio
    else:
        s_eff = s_r
    if alpha > 1.0:
        alpha = 1.0
    h = hs / (1.0 - n_min)
    ha = n_min * (1.0 - s_eff) * (1.0 - alpha) * h
    return n_min, alpha, h, ha


@njit(cache=True, parallel=True)
def closure(hs, hw, two_layer, n_min, s_r):
    """Vectorised :func:`closure_point`; returns arrays n, alpha, h, h_air."""
    m = hs.shape[0]
    n = np.empty(m)
    alpha = np.empty(m)
    h = np.empty(m)
    ha = np.empty(m)
    for i in prange(m):
        n[i], alpha[i], h[i], ha[i] = closure_point(hs[i], hw[i], two_layer, n_min, s_r)
    return n, alpha, h, ha


@njit(cache=True, inline="always")
def densities(n, alpha, rho_s, rho_w, s_r):
    """Layer densities (paper eqs 27-30): rho_1, rho_2, rho_bar, rho_bar - alpha rho_w."""
    rho1 = (1.0 - n) * rho_s + n * rho_w
    rho2 = (1.0 - n) * rho_s + n * s_r * rho_w
    rhob = alpha * rho1 + (1.0 - alpha) * rho2
    return rho1, rho2, rhob, rhob - alpha * rho_w
