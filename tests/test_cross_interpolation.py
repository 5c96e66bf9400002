"""The other phase's values at each particle (kernels.cross_interpolation)."""

import numpy as np

from landlab_geoflow.kernels.cross_interpolation import other_phase_values


def _random_list(rng, n_target, n_source, per_row):
    counts = rng.integers(0, per_row + 1, n_target)
    start = np.concatenate(([0], np.cumsum(counts))).astype(np.int64)
    index = rng.integers(0, n_source, start[-1]).astype(np.int32)
    wts = rng.random(start[-1])
    wts[rng.random(start[-1]) < 0.2] = 0.0  # pairs outside the support
    return start, index, wts


def test_other_phase_values_match_the_definition():
    rng = np.random.default_rng(7)
    na, nb, q = 40, 30, 3
    own = _random_list(rng, na, na, 6)
    cross = _random_list(rng, na, nb, 6)
    own_vals = rng.normal(size=(na, q))
    other_vals = rng.normal(size=(nb, q + 1))  # one interpolated-only column
    partner = np.where(rng.random(na) < 0.5, rng.integers(0, nb, na), -1)
    phi = rng.random(na)
    out = other_phase_values(*own, *cross, own_vals, other_vals, partner, phi)
    for i in range(na):
        sl_o, sl_a = slice(*cross[0][i : i + 2]), slice(*own[0][i : i + 2])
        interp_o = cross[2][sl_o] @ other_vals[cross[1][sl_o]]
        interp_a = own[2][sl_a] @ own_vals[own[1][sl_a]]
        expect = interp_o.copy()
        expect[:q] = own_vals[i] + (interp_o[:q] - interp_a)
        if partner[i] >= 0:
            expect = phi[i] * other_vals[partner[i]] + (1.0 - phi[i]) * expect
        np.testing.assert_allclose(out[i], expect, rtol=1e-12, atol=1e-14)


def test_phases_moving_together_see_their_own_value():
    """Equal values in both phases: the smoothing errors cancel exactly."""
    rng = np.random.default_rng(3)
    n = 25
    own = _random_list(rng, n, n, 5)
    cross = (own[0], own[1], own[2].copy())
    vals = np.repeat(rng.normal(size=(1, 2)), n, axis=0)
    out = other_phase_values(*own, *cross, vals, vals, np.full(n, -1), np.zeros(n))
    np.testing.assert_array_equal(out, vals)
