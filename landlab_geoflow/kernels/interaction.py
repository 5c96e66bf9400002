"""Solid-water interaction (drag, paper eq 35) integrated exactly, with Coulomb stopping.

Drag per unit base area ``F = C (v_w - v_s)`` with
``C = (h_w / n) D``, ``D = n (1 - n) (rho_s - rho_w) g / (V_T n^m)`` (docs/flow.md, Drag).

The local two-body problem of a solid and a water column (masses per area
``m_s = rho_s h_s``, ``m_w = rho_w h_w``) with the other forces frozen at their
step-mean explicit accelerations ``a_s``, ``a_w`` and the solid's basal
friction ``f`` (opposing its motion)::

    dv_s/dt = a_s - f e + (C / m_s)(v_w - v_s)
    dv_w/dt = a_w       - (C / m_w)(v_w - v_s) - k_M v_w

is solved in closed form. Without the water's own resistance (``k_M = 0``) the
mixture velocity ``V`` moves with the mean force and the relative velocity
``u = v_w - v_s`` relaxes exponentially at rate ``lambda = C (m_s + m_w) / (m_s m_w)``
toward ``a_rel / lambda``. With Manning's resistance of the water linearised at the
step's start, ``k_M = g n_m^2 |V_w| / h^(4/3)``, the 2x2 system is solved through
its eigen-decomposition (two decay rates ``mu_1 > mu_2 > 0``, ``mu_1 mu_2 = k_M C / m_s``),
so locked phases feel the water's resistance together and do not separate. Both
are exact for any ``lambda dt`` (no stiffness limit) and reproduce Darcy seepage
through a held skeleton. A solid at rest stays exactly at rest while friction can hold
the net force on it (drag included); a moving solid that friction would reverse
within the step stops (Coulomb projection; docs/flow.md, Drag).

Examples
--------
>>> import math
>>> # relative-velocity decay (V6): v_s(0) = 0, v_w(0) = 1, lambda = 4.9377 1/s
>>> ms, mw = 2400 * 5.8, 1000 * 4.2
>>> C = drag_coefficient_point(0.42, 4.2, 2400.0, 1000.0, 9.81, 5.0, 1.0)
>>> out = local_step(ms, mw, C, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 0.0)
>>> round(out[0], 6), round(out[2], 6)
(0.090323, 0.700644)
"""

import math

import numpy as np
from numba import njit, prange


@njit(cache=True, inline="always")
def drag_coefficient_point(n, hw, rho_s, rho_w, g, vt, m_exp):
    """C (kg m^-2 s^-1) at one point; 0 without water or solid."""
    if hw <= 0.0 or n <= 0.0 or n >= 1.0:
        return 0.0
    d = n * (1.0 - n) * (rho_s - rho_w) * g / (vt * n**m_exp)
    return hw / n * d


@njit(cache=True, parallel=True)
def drag_coefficient(n, hw, rho_s, rho_w, g, vt, m_exp):
    """Vectorised :func:`drag_coefficient_point` (``vt`` per point)."""
    m = n.shape[0]
    out = np.empty(m)
    for i in prange(m):
        out[i] = drag_coefficient_point(n[i], hw[i], rho_s, rho_w, g, vt[i], m_exp)
    return out


@njit(cache=True, inline="always")
def _g1h1(x):
    """g1 = (1 - e^-x) / x and h1 = (1 - g1) / x, accurate for small x."""
    if x < 1e-6:
        return 1.0 - 0.5 * x + x * x / 6.0, 0.5 - x / 6.0 + x * x / 24.0
    g1 = -math.expm1(-x) / x
    return g1, (1.0 - g1) / x


@njit(cache=True, inline="always")
def _relax(v, a, k, dt):
    """``dv/dt = a - k v`` over ``dt`` (k >= 0): end and mean velocity."""
    if k <= 0.0:
        return v + a * dt, v + 0.5 * a * dt
    g1, h1 = _g1h1(k * dt)
    return v * (1.0 - k * dt * g1) + a * dt * g1, v * g1 + a * dt * h1


@njit(cache=True, inline="always")
def _coupled(vs, vw, r_s, r_w, a, b, k, dt):
    """One component of ``dv_s/dt = r_s + a (v_w - v_s)``,
    ``dv_w/dt = r_w - b (v_w - v_s) - k v_w`` over ``dt`` (a > 0, b > 0, k >= 0): end and mean
    velocities ``(s1, w1, sb, wb)`` from the eigen-decomposition of the 2x2 matrix
    (eigenvalues ``-mu1 < -mu2 < 0``)."""
    ws = a * (vw - vs) + r_s  # initial rates A v0 + r
    ww = b * (vs - vw) - k * vw + r_w
    aws = -a * ws + a * ww  # A applied to them
    aww = b * ws - (b + k) * ww
    tot = a + b + k
    sq = math.sqrt(max(tot * tot - 4.0 * a * k, 0.0))
    mu1 = 0.5 * (tot + sq)
    mu2 = 2.0 * a * k / (tot + sq)
    g1a, h1a = _g1h1(mu1 * dt)
    g1b, h1b = _g1h1(mu2 * dt)
    p1s, p1w = -(aws + mu2 * ws) / sq, -(aww + mu2 * ww) / sq  # projections on the modes
    p2s, p2w = (aws + mu1 * ws) / sq, (aww + mu1 * ww) / sq
    s1 = vs + dt * (g1a * p1s + g1b * p2s)
    w1 = vw + dt * (g1a * p1w + g1b * p2w)
    sb = vs + dt * (h1a * p1s + h1b * p2s)
    wb = vw + dt * (h1a * p1w + h1b * p2w)
    return s1, w1, sb, wb


@njit(cache=True)
def local_step(
    ms, mw, c, vsx, vsy, vwx, vwy, asx, asy, awx, awy, f, bx, by, dt, eps, km=0.0, bw=0.0
):  # fmt: skip
    """One step of the local two-body problem (see module docstring).

    ``km`` (1/s, >= 0) is a linear damping of the water velocity inside the solve
    (Manning's resistance, linearised at the step's start: ``g n_m^2 |V| / h^(4/3)``);
    with it the system is solved through the eigen-decomposition of its 2x2 matrix.
    ``bw`` (1/s, ``c / mw + bw >= 0``) is a rate of the relative velocity on the water
    alone (free water's bed resistances at the skeleton's velocity;
    :mod:`~landlab_geoflow.kernels.free_water`): the water's equation reads
    ``dv_w/dt = a_w - (C / m_w + b_w)(v_w - v_s) - k_M v_w``.

    Returns
    -------
    tuple
        ``(vs1x, vs1y, vw1x, vw1y, vsbx, vsby, vwbx, vwby, held)``: velocities at
        the end of the step, mean velocities over the step, and 1.0 if the solid
        is at rest at the end of the step (else 0.0).
    """
    if ms <= 0.0:  # no solid: the water moves on its own
        w1x, wbx = _relax(vwx, awx, km, dt)
        w1y, wby = _relax(vwy, awy, km, dt)
        return (vwx, vwy, w1x, w1y, vwx, vwy, wbx, wby, 0.0)
    drag = mw > 0.0 and c > 0.0
    # water with the solid held at rest for the whole step
    kw = c / mw + bw + km if drag else km
    hwx, hbx = _relax(vwx, awx, kw, dt)
    hwy, hby = _relax(vwy, awy, kw, dt)
    sp0 = math.sqrt(vsx * vsx + vsy * vsy)
    if sp0 <= eps:
        nx = asx + (c / ms) * hbx if drag else asx
        ny = asy + (c / ms) * hby if drag else asy
        nm = math.sqrt(nx * nx + ny * ny)
        if nm <= 0.0:
            return (0.0, 0.0, hwx, hwy, 0.0, 0.0, hbx, hby, 1.0)
        ex, ey = nx / nm, ny / nm
        q = math.sqrt(1.0 + (bx * ex + by * ey) ** 2)
        if nm * q <= f:
            return (0.0, 0.0, hwx, hwy, 0.0, 0.0, hbx, hby, 1.0)
    else:
        ex, ey = vsx / sp0, vsy / sp0
        q = math.sqrt(1.0 + (bx * ex + by * ey) ** 2)
    fh = f / q
    aex = asx - fh * ex
    aey = asy - fh * ey
    if drag and (km > 0.0 or bw != 0.0):
        a, b = c / ms, c / mw + bw
        if bw != 0.0:  # the free-water rate may cancel the drag's: keep the modes apart
            b = max(b, 1e-9 * (a + km))
        s1x, w1x, sbx, wbx = _coupled(vsx, vwx, aex, awx, a, b, km, dt)
        s1y, w1y, sby, wby = _coupled(vsy, vwy, aey, awy, a, b, km, dt)
    elif drag:
        mt = ms + mw
        v0x = (ms * vsx + mw * vwx) / mt
        v0y = (ms * vsy + mw * vwy) / mt
        avx = (ms * aex + mw * awx) / mt
        avy = (ms * aey + mw * awy) / mt
        lam = c * mt / (ms * mw)
        g1, h1 = _g1h1(lam * dt)
        e = 1.0 - lam * dt * g1
        u0x, u0y = vwx - vsx, vwy - vsy
        arx, ary = awx - aex, awy - aey
        u1x = u0x * e + arx * dt * g1
        u1y = u0y * e + ary * dt * g1
        ubx = u0x * g1 + arx * dt * h1
        uby = u0y * g1 + ary * dt * h1
        V1x, V1y = v0x + avx * dt, v0y + avy * dt
        Vbx, Vby = v0x + 0.5 * avx * dt, v0y + 0.5 * avy * dt
        rs, rw = mw / mt, ms / mt
        s1x, s1y = V1x - rs * u1x, V1y - rs * u1y
        w1x, w1y = V1x + rw * u1x, V1y + rw * u1y
        sbx, sby = Vbx - rs * ubx, Vby - rs * uby
        wbx, wby = Vbx + rw * ubx, Vby + rw * uby
    else:
        s1x, s1y = vsx + aex * dt, vsy + aey * dt
        sbx, sby = vsx + 0.5 * aex * dt, vsy + 0.5 * aey * dt
        w1x, w1y, wbx, wby = hwx, hwy, hbx, hby
    if f > 0.0 and s1x * ex + s1y * ey <= 0.0:
        # friction stops the solid within the step (Coulomb projection)
        p0 = sp0 if sp0 > eps else 0.0
        p1 = s1x * ex + s1y * ey
        theta = p0 / (p0 - p1) if p0 - p1 > 0.0 else 0.0
        return (0.0, 0.0, hwx, hwy, 0.5 * theta * vsx, 0.5 * theta * vsy, hbx, hby, 1.0)
    return (s1x, s1y, w1x, w1y, sbx, sby, wbx, wby, 0.0)


@njit(cache=True, parallel=True)
def interaction_update(own_is_solid, ms, mw, c, sv, wv, f, bx, by, dt, eps, km, bw):
    """:func:`local_step` for every particle of one phase.

    The other phase's values at the particle come interpolated from its
    particles, so the solid and the water solve the same local problem.

    Parameters
    ----------
    own_is_solid : bool
    ms, mw, c, f, bx, by : ndarray (n,)
    sv, wv : ndarray (n, 4)
        The solid's and the water's velocity and mean explicit acceleration at
        each particle, ``(vx, vy, ax, ay)``.
    km : ndarray (n,)
        Linear damping rate of the water velocity (Manning), 1/s.
    bw : ndarray (n,)
        Water-only rate of the relative velocity (free water), 1/s; zeros without.

    Returns
    -------
    v1 : ndarray (n, 2)
        The phase's velocity at the end of the step.
    vbar : ndarray (n, 2)
        Its mean velocity over the step.
    held : ndarray of bool (n,)
        Solid at rest at the end of the step.
    """
    n = ms.shape[0]
    v1 = np.empty((n, 2))
    vb = np.empty((n, 2))
    held = np.zeros(n, dtype=np.bool_)
    for i in prange(n):
        r = local_step(
            ms[i],
            mw[i],
            c[i],
            sv[i, 0],
            sv[i, 1],
            wv[i, 0],
            wv[i, 1],
            sv[i, 2],
            sv[i, 3],
            wv[i, 2],
            wv[i, 3],
            f[i],
            bx[i],
            by[i],
            dt,
            eps,
            km[i],
            bw[i],
        )
        if own_is_solid:
            v1[i, 0], v1[i, 1], vb[i, 0], vb[i, 1] = r[0], r[1], r[4], r[5]
        else:
            v1[i, 0], v1[i, 1], vb[i, 0], vb[i, 1] = r[2], r[3], r[6], r[7]
        held[i] = r[8] > 0.5
    return v1, vb, held
