"""Basal resistance (docs/flow.md, Basal resistance): Coulomb friction with pore pressure
and Voellmy turbulence, per unit mass of the solid (Manning's law of the water is part of
the exact two-body solve, :mod:`landlab_geoflow.kernels.interaction`).

``slope_factor`` is ``sqrt(1 + |grad b|^2)`` (bed area per horizontal area) in
DEM mode and 1 in bed-fitted mode; heights are vertical in DEM mode.

Examples
--------
>>> import numpy as np, math
>>> # dry block on flat ground: f = g tan(phi)
>>> f = coulomb_deceleration(np.array([math.tan(math.radians(20.0))]), np.array([1500.0]),
...     np.array([9.81]), np.array([1.0]), np.array([0.0]), np.array([1.0]), 2500.0,
...     np.array([0.6]))
>>> round(float(f[0]), 10), round(9.81 * math.tan(math.radians(20.0)), 10)
(3.5705479982, 3.5705479982)
"""

import numpy as np
from numba import njit, prange


@njit(cache=True, parallel=True)
def coulomb_deceleration(tan_phi, rho_prime, g_n, h, dp_b, slope_factor, rho_s, hs):
    """Friction deceleration magnitude of the solid (m/s^2), along the bed.

    ``f = tan(phi) max(0, rho' g_n h - dp_b) * slope_factor / (rho_s h_s)``:
    the basal effective normal stress carried by the solid skeleton, with the
    excess basal pore pressure ``dp_b`` (paper eq 33 with g_n; docs/flow.md, Corrections
    to the paper).
    """
    m = hs.shape[0]
    out = np.zeros(m)
    for i in prange(m):
        if hs[i] <= 0.0:
            continue
        sigma = rho_prime[i] * g_n[i] * h[i] - dp_b[i]
        if sigma > 0.0:
            out[i] = tan_phi[i] * sigma * slope_factor[i] / (rho_s * hs[i])
    return out


@njit(cache=True, parallel=True)
def voellmy_acceleration(vx, vy, speed3, rho_bar, xi, g, slope_factor, rho_s, hs):
    """Explicit Voellmy turbulent term of the solid: ``-rho_bar g |V|^2 / xi`` per bed area,
    as a horizontal acceleration ``-(...) w / |V|`` per unit solid mass (``xi`` per
    particle)."""
    m = hs.shape[0]
    ax = np.zeros(m)
    ay = np.zeros(m)
    for i in prange(m):
        if hs[i] <= 0.0 or speed3[i] <= 0.0:
            continue
        tau = rho_bar[i] * g * speed3[i] * speed3[i] / xi[i]
        a = tau * slope_factor[i] / (rho_s * hs[i]) / speed3[i]
        ax[i] = -a * vx[i]
        ay[i] = -a * vy[i]
    return ax, ay
