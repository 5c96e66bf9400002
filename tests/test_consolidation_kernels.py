"""Consolidation column kernels against the analytic series (model-spec V4).

H = alpha h = 1, c_v = 1, 21 nodes, r = c_v dt / dz^2 = 0.4 unless stated, T_v = t.
Each analytic solution is summed with 2000 terms (the series converge like 1/k^2 or
faster for T_v >= 0.05; the truncation is far below the tolerances).
"""

import math

import numpy as np
import pytest

from landlab_geoflow.kernels.consolidation import (
    _CHUNK,
    basal_gradient,
    ftcs_step,
    ftcs_substeps,
    implicit_step,
    initial_profile,
    source_increments,
    thomas_solve,
    trapezoidal_mean,
)

TV = (0.05, 0.1, 0.2, 0.5, 1.0)
K = np.arange(1, 2001)
M = (2 * K - 1) * np.pi / 2


def terzaghi(z, t):
    """Uniform u0 = 1, drained top (z = 1), impermeable base (z = 0)."""
    z = np.asarray(z)[:, None]
    return np.sum(2 / M * np.sin(M * (1 - z)) * np.exp(-(M**2) * t), axis=1)


def triangular(z, t):
    """Initial p_b (1 - z) with p_b = 1."""
    z = np.asarray(z)[:, None]
    return np.sum(2 / M**2 * np.cos(M * z) * np.exp(-(M**2) * t), axis=1)


def drained_base(z, t):
    """Initially 0, p(0) = -1 (= -gamma_w H), p(1) = 0."""
    z = np.asarray(z)[:, None]
    kp = K * np.pi
    return -(1 - z[:, 0]) + np.sum(2 / kp * np.sin(kp * z) * np.exp(-(kp**2) * t), axis=1)


def _zeros(m=1):
    return np.zeros(m), np.zeros(m)


def solve(case, n=21, r=0.4, t_out=TV, method="trbdf2"):
    """Run one column to the output times; returns z and {T_v: profile}."""
    dz = 1.0 / (n - 1)
    dt = r * dz * dz
    if case == "a":
        p = initial_profile(np.ones(1), np.zeros(1), np.ones(1), n)
    elif case == "b":
        p = initial_profile(np.ones(1), np.ones(1), np.zeros(1), n)
    else:
        p = np.zeros((1, n))
    drained = np.array([case == "c"])
    base = np.array([-1.0])
    a, b = _zeros()
    rr = np.full(1, r)
    out = {}
    steps = {int(round(t / dt)): t for t in t_out}
    for step in range(1, max(steps) + 1):
        if method == "ftcs":
            ftcs_step(p, rr, a, b, drained, base, 0.45)
        else:
            implicit_step(p, rr, a, b, drained, base, 0 if method == "be" else 1)
        if step in steps:
            out[steps[step]] = p[0].copy()
    return np.linspace(0.0, 1.0, n), out


EXACT = {"a": terzaghi, "b": triangular, "c": drained_base}


def test_series_reproduce_spec_tables():
    assert terzaghi([0.0], 0.2)[0] == pytest.approx(0.77231, abs=1e-5)
    assert terzaghi([0.0], 0.5)[0] == pytest.approx(0.37078, abs=1e-5)
    assert [round(triangular([0.0], t)[0], 5) for t in TV] == [
        0.74769, 0.64318, 0.49591, 0.23605, 0.06874,
    ]  # fmt: skip
    assert drained_base([0.25, 0.5, 0.75], 0.1) == pytest.approx(
        [-0.57606, -0.26276, -0.08834], abs=1e-5
    )


@pytest.mark.parametrize("method", ["trbdf2", "be", "ftcs"])
@pytest.mark.parametrize("case", ["a", "b", "c"])
def test_v4_max_nodal_error(case, method):
    z, out = solve(case, method=method)
    for t, prof in out.items():
        err = np.max(np.abs(prof - EXACT[case](z, t)))
        assert err <= 5e-3, (case, method, t, err)


def test_v4_recorded_errors_trbdf2():
    """The default scheme's errors as reported on the theory page (guards regressions)."""
    worst = {}
    for case in "abc":
        z, out = solve(case)
        worst[case] = max(np.max(np.abs(p - EXACT[case](z, t))) for t, p in out.items())
    assert worst["a"] < 8e-4 and worst["b"] < 9e-4 and worst["c"] < 2e-3


@pytest.mark.parametrize("method", ["trbdf2", "be", "ftcs"])
@pytest.mark.parametrize("case", ["a", "b", "c"])
def test_v4_spatial_order(case, method):
    errs = []
    for n in (11, 21, 41, 81):
        z, out = solve(case, n=n, t_out=(0.2,), method=method)
        errs.append(np.max(np.abs(out[0.2] - EXACT[case](z, 0.2))))
    order = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((order >= 1.8) & (order <= 2.2)), (errs, order)


def test_v4_ftcs_blows_up_at_r_06_without_subcycling():
    n = 21
    p = initial_profile(np.ones(1), np.zeros(1), np.ones(1), n)
    a, b = _zeros()
    for _ in range(500):
        ftcs_step(p, np.full(1, 0.6), a, b, np.zeros(1, dtype=bool), a, np.inf)
    assert not np.all(np.abs(p) < 10.0)  # grows like |1 - 4 r|^k = 1.4^k


def test_v4_ftcs_subcycles_to_stability():
    assert list(ftcs_substeps(np.array([0.3, 0.6, 4.5]), 0.45)) == [1, 2, 10]
    p = initial_profile(np.ones(1), np.zeros(1), np.ones(1), 21)
    a, b = _zeros()
    r = 4.0  # T_v = 0.2 in 20 calls of r = 4 (dt = 4 dz^2), each sub-cycled 9 times
    for _ in range(20):
        n_sub = ftcs_step(p, np.full(1, r), a, b, np.zeros(1, dtype=bool), a, 0.45)
    assert n_sub[0] == math.ceil(r / 0.45)
    assert np.max(np.abs(p[0] - terzaghi(np.linspace(0, 1, 21), 0.2))) < 5e-3


@pytest.mark.parametrize("case", ["a", "b", "c"])
def test_v4_implicit_stable_and_accurate_at_r_10(case):
    z, out = solve(case, r=10.0)
    for t, prof in out.items():
        err = np.max(np.abs(prof - EXACT[case](z, t)))
        # two steps cannot resolve the corner of the discontinuous data (a: uniform
        # profile against the drained top, c: base jumping to -1) at T_v = 0.05
        if case in "ac" and t < 0.1:
            assert err < 0.02
        else:
            assert err <= 0.01, (case, t, err)


def test_implicit_monotone_decay_at_huge_r():
    """L-stability: no sign-alternating ringing at r = 1e4 (Crank-Nicolson would ring)."""
    p = initial_profile(np.ones(1), np.zeros(1), np.ones(1), 21)
    a, b = _zeros()
    implicit_step(p, np.full(1, 1e4), a, b, np.zeros(1, dtype=bool), a, 1)
    # one smooth decayed mode, no node-to-node sign alternation
    assert np.all(np.abs(p) < 0.1)
    assert np.all(np.diff(p[0]) >= 0.0) or np.all(np.diff(p[0]) <= 0.0)


def test_v4d_loading_exact_any_scheme():
    rho_s, rho_w, n, g = 2400.0, 1000.0, 0.42, 9.81
    rho1 = (1 - n) * rho_s + n * rho_w
    rho1p = rho1 - rho_w
    z = np.linspace(0, 1, 21)
    hs = 1.0 + np.cumsum([0.0, 0.03, 0.01, 0.04, 0.02])  # total dh = 0.1 in unequal steps
    for method in ("be", "trbdf2", "ftcs"):
        p = np.zeros((1, 21))
        for h0, h1 in zip(hs[:-1], hs[1:], strict=True):
            one = np.ones(1)
            a, b = source_increments(one * h0, one * h1, one * n, one * n, one, one * 1234.0,
                                     one * rho1p, one * g, 1e7, -1.0)  # fmt: skip
            args = (p, np.zeros(1), a, b, np.zeros(1, dtype=bool), np.zeros(1))
            if method == "ftcs":
                ftcs_step(*args, 0.45)
            else:
                implicit_step(*args, 0 if method == "be" else 1)
        exact = g * 0.1 * rho1p * (1 - z)
        assert exact[0] == pytest.approx(796.6, abs=0.05)
        np.testing.assert_allclose(p[0], exact, rtol=1e-10, atol=1e-10 * exact[0])


def test_v4d_loading_upper_layer_and_porosity_exact():
    alpha, rho2, rho1p, g, em = 0.6, 1500.0, 900.0, 9.81, 1e7
    z = np.linspace(0, 1, 21)
    ns = [0.42, 0.418, 0.414, 0.41]
    p = np.zeros((1, 21))
    one = np.ones(1)
    h = 1.0
    for n0, n1 in zip(ns[:-1], ns[1:], strict=True):
        a, b = source_increments(one * h, one * h * 1.05, one * n0, one * n1, one * alpha,
                                 one * rho2, one * rho1p, one * g, em, -1.0)  # fmt: skip
        implicit_step(p, np.zeros(1), a, b, np.zeros(1, dtype=bool), np.zeros(1), 1)
        h *= 1.05
    dpn = em * math.log(0.59 / 0.58)
    assert dpn == pytest.approx(170944, abs=1)
    dh = 1.05**3 - 1.0
    exact = dpn + g * dh * ((1 - alpha) * rho2 + alpha * rho1p * (1 - z))
    exact[-1] = 0.0  # drained water table
    np.testing.assert_allclose(p[0], exact, rtol=1e-10)


def test_porosity_term_inactive_at_floor():
    one = np.ones(1)
    a, _ = source_increments(one, one, one * 0.3, one * 0.25, one, one, one, one, 1e7, 0.3)
    assert a[0] == 0.0  # both at or below the floor 0.3: clamped, no porosity change
    a, _ = source_increments(one, one, one * 0.32, one * 0.25, one, one, one, one, 1e7, 0.3)
    assert a[0] == pytest.approx(1e7 * math.log(0.7 / 0.68), rel=1e-12)  # down to the floor


def test_thomas_against_numpy():
    rng = np.random.default_rng(1)
    n = 9
    lo, up = -rng.random(n), -rng.random(n)
    di = 3.0 + rng.random(n)
    d = rng.random(n)
    x = np.empty(n)
    thomas_solve(lo, di, up, d, np.empty(n), x)
    full = np.diag(di) + np.diag(lo[1:], -1) + np.diag(up[:-1], 1)
    np.testing.assert_allclose(full @ x, d, rtol=1e-12)


def test_mean_and_gradient():
    z = np.linspace(0, 1, 21)
    p = np.array([(1 - z) ** 2, -(1 - z)])
    mean = trapezoidal_mean(p)
    assert mean[0] == pytest.approx(1 / 3, abs=1e-3) and mean[1] == pytest.approx(-0.5)
    g = basal_gradient(p, np.array([2.0, 2.0]), np.array([True, True]))
    # d/dx3 of (1 - x3/2)^2 at 0 is -1 (second order, exact for a parabola)
    assert g[0] == pytest.approx(-1.0, rel=1e-12) and g[1] == pytest.approx(0.5)
    assert basal_gradient(p, np.array([2.0, 2.0]), np.array([False, False]))[0] == 0.0


@pytest.mark.parametrize("method", [0, 1])
def test_many_columns_independent(method):
    """Columns with different r and BCs in one call agree with one-at-a-time calls,
    over more columns than three parallel chunks hold (and not a multiple of one)."""
    n, k = 21, _CHUNK + 3
    p = np.vstack([initial_profile(np.ones(1), np.ones(1), np.zeros(1), n)] * (3 * k))
    r = np.tile([0.4, 2.0, 30.0], k) * np.linspace(0.5, 2.0, 3 * k)
    dr = np.tile([False, True, False], k)
    base = np.tile([0.0, -5.0, 0.0], k)
    a = np.tile([0.1, 0.0, -0.2], k)
    b = np.tile([0.0, 0.3, 0.1], k)
    ref = p.copy()
    implicit_step(p, r, a, b, dr, base, method)
    for i in range(3 * k):
        q = ref[i : i + 1].copy()
        implicit_step(q, r[i : i + 1], a[i : i + 1], b[i : i + 1], dr[i : i + 1],
                      base[i : i + 1], method)  # fmt: skip
        np.testing.assert_array_equal(p[i], q[0])
    assert p[1, 0] == -5.0 and np.all(p[:, -1] == 0.0)
