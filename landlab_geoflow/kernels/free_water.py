"""Free water beyond the skeleton's loosest packing (docs/free_water.md).

A skeleton of solid height ``h_s`` holds at most ``h_c = n_max h_s / (1 - n_max)`` of
pore water. Water beyond it, ``h_f = h_w - min(h_w, h_c)``, is free water: it feels
no porous drag. With one water velocity per particle, the water column is split
quasi-steadily into its pore part ``h_p`` (porous drag ``C_p``, the drag law at
``n_max``) and its free part ``h_f`` (a laminar film drag and Manning's resistance
against the skeleton surface and the uncovered bed, ``C_f``), both driven by the same
acceleration, so
that the column's mean relative velocity feels

    C_eff = h_w^2 / (h_p^2 / C_p + h_f^2 / C_f)

and the pore and free layers move relative to the skeleton at ``beta_p u`` and
``beta_f u`` (``beta_p = h_p h_w / (C_p D)``, ``beta_f = h_f h_w / (C_f D)``,
``D = h_p^2 / C_p + h_f^2 / C_f``; ``h_p beta_p + h_f beta_f = h_w``). Manning's
resistance against the bed acts on the pore water (the mixture's own term, scaled
by ``h_p / h_w``) and on the free water over the fraction ``1 - phi`` of the bed
that the skeleton does not cover, ``phi = h_k / (h_k + h_f)`` (``h_k = h_s + h_p``,
the skeleton's height), each at its own layer velocity. In the local two-body solve
(:func:`~landlab_geoflow.kernels.interaction.local_step`) this gives the drag
coefficient on the solid ``C_s = C_eff - k_b beta_f`` (the bed's share of the free
layer is not on the solid), a water damping rate ``k`` and a water-only relative rate
``b_w`` (the velocity of the skeleton in the bed terms).

Without free water (``h_f = 0``) the coefficients are exactly the mixture's.

Examples
--------
>>> c, bw, k = free_water_point(0.6, 0.4, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 1.0, 3000.0,
...                             0.01, 0.4, 0.05, 1000.0, 9.81, 1e-3)
>>> c, bw, k  # within the packing: the mixture's drag and Manning, unchanged
(3000.0, 0.0, 0.01)
>>> c, bw, k = free_water_point(0.6, 0.6, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 1.0, 3000.0,
...                             0.01, 0.4, 0.05, 1000.0, 9.81, 1e-3)
>>> round(c, 3), round(bw, 6), round(k, 6)  # 0.2 m of free water: the drag falls
(461.862, 0.023058, 0.022935)
"""

import math

import numpy as np
from numba import njit, prange

#: dynamic viscosity of water (Pa s) in the free layer's laminar film drag
WATER_VISCOSITY = 1.0e-3


@njit(cache=True, inline="always")
def _speed(vx, vy, bx, by):
    """Speed along the bed of a horizontal velocity (the bed's slope ``bx``, ``by``)."""
    return math.sqrt(vx * vx + vy * vy + (bx * vx + by * vy) ** 2)


_ITERATIONS = 4  # of the free layer's share of the relative motion


@njit(cache=True, inline="always")
def _share(hp, hf, hw, cp, cf):
    """beta_f: the free layer's relative speed per unit mean relative speed."""
    return hf * hw / (cf * (hp * hp / cp + hf * hf / cf))


@njit(cache=True, inline="always")
def _resistance(laminar, manning, phi, beta_f, u, vsx, vsy, ux, uy, bx, by):
    """C_f: laminar film plus Manning against the skeleton surface (share phi, relative
    speed ``beta_f u``) and against the uncovered bed (absolute speed)."""
    vf = _speed(vsx + beta_f * ux, vsy + beta_f * uy, bx, by)
    return laminar + manning * (phi * beta_f * u + (1.0 - phi) * vf)


@njit(cache=True)
def _split(hs, hw, vsx, vsy, vwx, vwy, bx, by, sf, c, km, n_max, n_m, rho_w, g, mu):
    """``(C_s, b_w, k, beta_p, beta_f)`` at one point: :func:`free_water_point`'s
    coefficients and the layers' shares of the relative motion (both 1 where there
    is no free water, and without drag, ``c <= 0``: the layers move as the water)."""
    if hs <= 0.0 or hw <= 0.0 or n_max >= 1.0 or c <= 0.0:
        return c, 0.0, km, 1.0, 1.0
    hc = n_max * hs / (1.0 - n_max)
    if hw <= hc:
        return c, 0.0, km, 1.0, 1.0
    hp = hc
    hf = hw - hc
    mw = rho_w * hw
    hfn = hf / sf
    ux, uy = vwx - vsx, vwy - vsy
    u = _speed(ux, uy, bx, by)
    hk = hs + hp
    phi = hk / (hk + hf)
    # per unit horizontal area (the masses are): the bed-area stress times sf
    manning = rho_w * g * n_m * n_m * sf / hfn ** (1.0 / 3.0)
    laminar = 3.0 * mu * sf / hfn
    # the free layer's share of the relative motion, beta_f, and its resistance C_f depend
    # on each other (Manning's coefficient grows with the layer's speed): start from the
    # laminar film alone (the largest share) and iterate with geometric means
    beta_f = _share(hp, hf, hw, c, laminar)
    for _ in range(_ITERATIONS):
        cf = _resistance(laminar, manning, phi, beta_f, u, vsx, vsy, ux, uy, bx, by)
        beta_f = math.sqrt(beta_f * _share(hp, hf, hw, c, cf))
    cf = _resistance(laminar, manning, phi, beta_f, u, vsx, vsy, ux, uy, bx, by)
    vf = _speed(vsx + beta_f * ux, vsy + beta_f * uy, bx, by)
    k_b = (1.0 - phi) * manning * vf  # against the uncovered bed (absolute velocity)
    d = hp * hp / c + hf * hf / cf
    beta_p = hp * hw / (c * d)
    c_eff = hw * hw / d
    beta_f = hf * hw / (cf * d)
    c_solid = c_eff - k_b * beta_f  # the bed's share of the free layer is not on the solid
    kp = hp / hw * km  # the mixture's bed Manning, on the pore water
    kbed = k_b / mw
    bw = (c_eff - c_solid) / mw - kbed - kp * (1.0 - beta_p)
    if c_solid / mw + bw < 0.0:  # keep the relative rate non-negative
        bw = -c_solid / mw
    return c_solid, bw, kp + kbed, beta_p, beta_f


@njit(cache=True)
def free_water_point(hs, hw, vsx, vsy, vwx, vwy, bx, by, sf, c, km, n_max, n_m, rho_w, g, mu):
    """``(C_s, b_w, k)`` at one point (see the module docstring): the drag coefficient
    on the solid, the water-only relative rate and the water's damping rate.

    ``hs``, ``hw``: partial heights (vertical); ``c``: the drag coefficient of the
    pore column (the mixture's within the packing, else the drag law's at ``n_max``
    for the pore water ``h_c``; :func:`pore_drag_heights`; without drag, ``c <= 0``,
    the phases are not coupled and the mixture's values are returned); ``km``: the
    mixture's Manning damping rate; ``sf``: the bed's area factor (bed-normal height =
    height / sf; stresses per bed area are ``sf`` times smaller than per horizontal
    area); ``n_m``: Manning's n.
    """
    c_s, bw, k, _, _ = _split(hs, hw, vsx, vsy, vwx, vwy, bx, by, sf, c, km, n_max, n_m,
                              rho_w, g, mu)  # fmt: skip
    return c_s, bw, k


@njit(cache=True, parallel=True)
def free_water_shares(hs, hw, vs, vw, bx, by, sf, cp, km, n_max, n_m, rho_w, g, mu):
    """The pore and free layers' shares ``beta_p``, ``beta_f`` of the relative motion
    at every point (the arguments of :func:`free_water_coefficients`): the layers move
    at ``v_s + beta (v_w - v_s)``; both 1 where there is no free water."""
    n = hs.shape[0]
    bp = np.empty(n)
    bf = np.empty(n)
    for i in prange(n):
        _, _, _, bp[i], bf[i] = _split(
            hs[i], hw[i], vs[i, 0], vs[i, 1], vw[i, 0], vw[i, 1], bx[i], by[i], sf[i], cp[i],
            km[i], n_max, n_m[i], rho_w, g, mu,
        )  # fmt: skip
    return bp, bf


@njit(cache=True, parallel=True)
def free_water_coefficients(hs, hw, vs, vw, bx, by, sf, cp, km, n_max, n_m, rho_w, g, mu):
    """:func:`free_water_point` at every particle of one phase.

    ``vs``, ``vw``: (n, >=2) velocities of the solid and the water at the particles;
    ``cp``: the drag coefficient of each point's pore column
    (:func:`pore_drag_heights` gives its heights); ``km``, ``n_m``: per particle.
    Returns arrays ``C_s``, ``b_w``, ``k``.
    """
    n = hs.shape[0]
    c_out = np.empty(n)
    b_out = np.empty(n)
    k_out = np.empty(n)
    for i in prange(n):
        c_out[i], b_out[i], k_out[i] = free_water_point(
            hs[i], hw[i], vs[i, 0], vs[i, 1], vw[i, 0], vw[i, 1], bx[i], by[i], sf[i], cp[i],
            km[i], n_max, n_m[i], rho_w, g, mu,
        )  # fmt: skip
    return c_out, b_out, k_out


@njit(cache=True, parallel=True)
def pore_drag_heights(hs, hw, n_max):
    """Porosity and water height of each point's pore column for the drag law:
    ``(n, h)`` = the mixture's ``(hw / (hs + hw), hw)`` within the packing, else
    ``(n_max, h_c)``; and the free water height ``h_f``."""
    m = hs.shape[0]
    n = np.empty(m)
    h = np.empty(m)
    hf = np.zeros(m)
    for i in prange(m):
        tot = hs[i] + hw[i]
        n[i] = hw[i] / tot if tot > 0.0 else 0.0
        h[i] = hw[i]
        if hs[i] > 0.0 and n_max < 1.0:
            hc = n_max * hs[i] / (1.0 - n_max)
            if hw[i] > hc:
                n[i], h[i], hf[i] = n_max, hc, hw[i] - hc
    return n, h, hf
