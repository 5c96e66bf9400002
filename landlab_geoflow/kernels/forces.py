"""Momentum terms of the two phases (docs/flow.md, Momentum and Terrain).

Per unit base area, with compressive-positive magnitudes::

    Pi_w = 1/2 rho_w g_n alpha^2 h^2 + alpha h dp_mean          (pore pressure integral)
    T    = 1/2 g_n h^2 [rho_2 (1 - alpha^2) + rho_1 alpha^2]     (total stress integral)
    P_s  = (T - n Pi_w) / rho_s,  F_s = Pi_w / rho_s
    P_w  = n Pi_w / rho_w,        F_w = Pi_w / rho_w
    dv_s/dt = -(1/h_s) grad P_s - (F_s/h_s) grad n + ...
    dv_w/dt = -(1/h_w) grad P_w + (F_w/h_w) grad n + ...

discretised as (h_a: the phase's own SPH height)::

    a_i = - sum_j m_j [P_i/(O_i h_i^2) grad_i W(r, l_i) + P_j/(O_j h_j^2) grad_i W(r, l_j)]
          -/+ (F_i/h_i) sum_j (m_j/h_j)(n_j - n_i) grad_i W(r, lbar)
          - sum_j m_j Pi^AV_ij grad_i W(r, lbar)

where O is the grad-h factor of the variable smoothing length, and with the
Lax-Friedrichs artificial viscosity of Ata & Soulaimani (as in PySPH's
shallow-water scheme) between approaching particles of the same phase only.
"""

import math

import numpy as np
from numba import njit, prange

from .closure import densities
from .neighbours import min_image
from .sph_kernel import dwdr_cubic_inv


@njit(cache=True, parallel=True, fastmath=True)
def pressure_coefficients(is_solid, n, alpha, h, g_n, dp_mean, rho_s, rho_w, s_r):
    """P and F (m^3/s^2) of one phase at its particles (see module docstring)."""
    m = n.shape[0]
    p_out = np.empty(m)
    f_out = np.empty(m)
    for i in prange(m):
        rho1, rho2, _, _ = densities(n[i], alpha[i], rho_s, rho_w, s_r)
        a = alpha[i]
        hh = h[i]
        pi_w = 0.5 * rho_w * g_n[i] * a * a * hh * hh + a * hh * dp_mean[i]
        if is_solid:
            t = 0.5 * g_n[i] * hh * hh * (rho2 * (1.0 - a * a) + rho1 * a * a)
            p_out[i] = (t - n[i] * pi_w) / rho_s
            f_out[i] = pi_w / rho_s
        else:
            p_out[i] = n[i] * pi_w / rho_w
            f_out[i] = pi_w / rho_w
    return p_out, f_out


@njit(cache=True, parallel=True, fastmath=True)
def momentum_sum(start, index, x, y, vx, vy, m, hp, ell, om, p, f, n, sign_n, c, av, px, py, dim):
    """SPH pressure, porosity-gradient and viscous accelerations of one phase.

    Parameters
    ----------
    start, index : pair list of the phase with itself
    x, y, vx, vy, m, hp, ell : particle arrays (hp: the phase's SPH height)
    om : grad-h factors Omega (from the height iteration; 1 = plain form)
    p, f : pressure coefficients from :func:`pressure_coefficients`
    n : porosity at the particles
    sign_n : -1.0 for the solid, +1.0 for the water
    c : wave speed sqrt(g_n h) at the particles (for the viscosity)
    av : artificial viscosity coefficient (0 switches it off)
    px, py : periods (0 = not periodic)
    dim : 1 or 2 (kernel dimension)

    Returns
    -------
    ax, ay : ndarray
    umax : ndarray
        The time step's compression term (m/s): the largest normal relative speed
        ``|(v_i - v_j) . r_ij| / r_ij`` over the neighbours, each scaled by
        ``l_i / L_ij`` where ``L_ij`` is the shortest of ``l_i``, ``(l_i + l_j)/2``
        and ``max(l_i, l_j)`` whose support ``2 L`` holds ``r_ij`` (the length over
        which the pair's terms change), so ``l_i / umax`` is the pair's shortest time.
    """
    nn = x.shape[0]
    ax = np.zeros(nn)
    ay = np.zeros(nn)
    umax = np.zeros(nn)
    # per-particle factors of the pair terms (no divisions in the pair loop)
    ph2 = np.zeros(nn)
    mh = np.zeros(nn)
    il = np.empty(nn)
    for i in prange(nn):
        il[i] = 1.0 / ell[i]
        if hp[i] > 0.0:
            ph2[i] = p[i] / (om[i] * hp[i] * hp[i])
            mh[i] = m[i] / hp[i]
    for i in prange(nn):
        if hp[i] <= 0.0:
            continue
        pi_h2 = ph2[i]
        sx = 0.0
        sy = 0.0
        gx = 0.0
        gy = 0.0
        uij = 0.0
        for q in range(start[i], start[i + 1]):
            j = index[q]
            if j == i or hp[j] <= 0.0:
                continue
            dx = min_image(x[i] - x[j], px)
            dy = min_image(y[i] - y[j], py)
            r2 = dx * dx + dy * dy
            lmax = ell[i] if ell[i] > ell[j] else ell[j]
            if r2 <= 0.0 or r2 >= 4.0 * lmax * lmax:
                continue  # outside both supports (the list has a Verlet skin)
            r = math.sqrt(r2)
            inv_r = 1.0 / r
            lbar = 0.5 * (ell[i] + ell[j])
            gi = dwdr_cubic_inv(r, il[i], dim) * inv_r
            gj = dwdr_cubic_inv(r, il[j], dim) * inv_r
            gb = dwdr_cubic_inv(r, 1.0 / lbar, dim) * inv_r
            coef = m[j] * (pi_h2 * gi + ph2[j] * gj)
            dn = mh[j] * (n[j] - n[i]) * gb
            visc = 0.0
            vdotx = (vx[i] - vx[j]) * dx + (vy[i] - vy[j]) * dy
            # the pair's terms change over the shortest smoothing length whose support
            # holds r: the approach speed counts in units of l_i per that length
            lact = ell[i] if r2 < 4.0 * ell[i] * ell[i] else (lbar if r < 2.0 * lbar else lmax)
            un = abs(vdotx) * inv_r * ell[i] / lact
            if un > uij:
                uij = un
            if av > 0.0:
                if vdotx < 0.0:
                    mu = lbar * vdotx / (r2 + 0.01 * lbar * lbar)
                    visc = -av * 0.5 * (c[i] + c[j]) * mu / (0.5 * (hp[i] + hp[j]))
            tot = coef + m[j] * visc * gb
            sx += tot * dx
            sy += tot * dy
            gx += dn * dx
            gy += dn * dy
        fi = f[i] / hp[i]
        ax[i] = -sx + sign_n * fi * gx
        ay[i] = -sy + sign_n * fi * gy
        umax[i] = uij
    return ax, ay, umax


@njit(cache=True, parallel=True, fastmath=True)
def terrain_acceleration(fx, fy, bx, by, bxx, bxy, byy, vx, vy, g):
    """Add gravity with the bed constraint in DEM mode (docs/flow.md, Terrain).

    For a particle moving on ``z = b(x, y)`` with horizontal in-plane force
    ``f`` (per unit mass), the horizontal acceleration is
    ``a = f - [(g + w.K.w + grad b . f) / (1 + |grad b|^2)] grad b``.

    Returns
    -------
    ax, ay : ndarray
    """
    m = fx.shape[0]
    ax = np.empty(m)
    ay = np.empty(m)
    for i in prange(m):
        s2 = 1.0 + bx[i] * bx[i] + by[i] * by[i]
        curv = vx[i] * vx[i] * bxx[i] + 2.0 * vx[i] * vy[i] * bxy[i] + vy[i] * vy[i] * byy[i]
        lam = (g + curv + bx[i] * fx[i] + by[i] * fy[i]) / s2
        ax[i] = fx[i] - lam * bx[i]
        ay[i] = fy[i] - lam * by[i]
    return ax, ay
