"""Two-layer closure (model-spec §3) at single points: branches, limits, reversibility."""

import numpy as np
import pytest

from landlab_geoflow.kernels.closure import closure, densities


def _c(hs, hw, two_layer=True, n_min=0.4, s_r=0.0):
    n, a, h, ha = closure(np.array([hs]), np.array([hw]), two_layer, n_min, s_r)
    return float(n[0]), float(a[0]), float(h[0]), float(ha[0])


def test_saturated_branch():
    assert _c(5.8, 4.2) == pytest.approx((0.42, 1.0, 10.0, 0.0))


def test_desaturated_branch_conserves_water():
    n, a, h, ha = _c(6.0, 3.0)
    assert n == 0.4 and h == pytest.approx(10.0)
    assert n * (a + 0.0 * (1 - a)) * h == pytest.approx(3.0)  # h_w = n (alpha + S_r(1-alpha)) h
    assert h - (6.0 + 3.0) == pytest.approx(ha)


def test_upper_layer_saturation():
    s_r = 0.2
    n, a, h, ha = _c(6.0, 3.0, s_r=s_r)
    assert n * (a + s_r * (1 - a)) * h == pytest.approx(3.0)
    assert ha == pytest.approx(h - 9.0)


@pytest.mark.parametrize("two_layer, n_min", [(True, 0.4), (True, 0.0), (False, 0.0)])
def test_dry_mass_has_no_water_table(two_layer, n_min):
    n, a, h, ha = _c(6.0, 0.0, two_layer, n_min)
    assert a == 0.0
    assert h == pytest.approx(6.0 / (1 - n_min) if two_layer else 6.0)
    rho1, rho2, rhob, rhop = densities(n, a, 2400.0, 1000.0, 0.0)
    assert rhop == rhob  # no buoyancy without water


def test_pure_water_and_previous_model():
    assert _c(0.0, 2.0) == (1.0, 1.0, 2.0, 0.0)
    n, a, h, ha = _c(6.0, 3.0, two_layer=False)
    assert (a, h, ha) == (1.0, 9.0, 0.0) and n == pytest.approx(1 / 3)


def test_reversible_when_water_returns():
    hs = 6.0
    for hw in (3.0, 4.0, 4.5, 5.0):
        n, a, h, ha = _c(hs, hw)
        if hw / (hs + hw) >= 0.4:
            assert a == 1.0 and ha == 0.0 and n == pytest.approx(hw / (hs + hw))
        else:
            assert 0.0 < a < 1.0 and n == 0.4
