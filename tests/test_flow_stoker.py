"""Stoker wet-bed dam break with artificial viscosity (model-spec V1, bores)."""

import math

import numpy as np
import pytest
from flow_cases import G, stoker_exact, stoker_state
from landlab import RasterModelGrid

from landlab_geoflow.flow import SPHTwoPhaseFlow


def test_stoker_reference_numbers():
    hm, um, s = stoker_state(1.0, 0.1)
    assert (hm, um, s) == pytest.approx((0.39617, 2.3214, 3.1051), abs=1e-4)
    hm, um, s = stoker_state(1.0, 0.5)
    assert (hm, um, s) == pytest.approx((0.72692, 0.92336, 2.95792), abs=1e-4)


@pytest.mark.parametrize("hr", [0.1, 0.5])
def test_stoker_with_artificial_viscosity(hr):
    dx, t = 0.1, 2.0
    grid = RasterModelGrid((3, int(60 / dx)), xy_spacing=dx, xy_of_lower_left=(-30 + dx / 2, 0))
    grid.set_looped_boundaries(True, False)
    grid.add_zeros("topographic__elevation", at="node")
    hw = grid.add_zeros("debris_flow__release_water_thickness", at="node")
    x = grid.x_of_node
    hw[(x > -15) & (x < 0)] = 1.0
    hw[(x > 0) & (x < 20)] = hr
    flow = SPHTwoPhaseFlow(grid, dimension=1, basal_friction_angle=0.0, artificial_viscosity=1.0)
    flow.run_one_step(t)
    hm, um, s = stoker_state(1.0, hr)
    xs = np.arange(-6.0, 10.0, dx / 4)
    h = flow.sample(xs, np.full(xs.size, dx), "water")[0]
    tail = (um - math.sqrt(G * hm)) * t
    plateau = (xs > tail + 0.3) & (xs < s * t - 0.3)
    assert h[plateau].mean() == pytest.approx(hm, rel=0.03)
    shock = xs[np.flatnonzero(h >= 0.5 * (hm + hr))[-1]]
    assert shock == pytest.approx(s * t, rel=0.03)
    he = stoker_exact(xs, t, 1.0, hr)
    assert np.sum(np.abs(h - he)) / np.sum(he) <= 0.05
