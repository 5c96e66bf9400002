"""Dry granular verification: Mangeney dam break on an incline (V2), its convergence,
Coulomb arrest, and bed-fitted vs DEM-mode equivalence on a tilted plane (V14)."""

import math

import numpy as np
import pytest
from flow_cases import mangeney_exact, mangeney_strip, periodic_layer
from landlab import RasterModelGrid

from landlab_geoflow.flow import SPHTwoPhaseFlow


def _errors(flow, dx, t=15.0):
    _, _, xf = mangeney_exact(np.zeros(1), t)
    x = np.arange(-24.6, 0.95 * xf, dx / 2)
    he, ue, _ = mangeney_exact(x, t)
    h, u, _ = flow.sample(x, np.full(x.size, dx), "solid")
    e1 = np.sum(np.abs(h - he)) / np.sum(he)
    e1hu = np.sum(np.abs(h * u - he * ue)) / np.sum(he * ue)
    xx = np.arange(60.0, 130.0, 0.01)
    hh = flow.sample(xx, np.full(xx.size, dx), "solid")[0]
    return e1, e1hu, xx[np.flatnonzero(hh >= 0.01)[-1]]


def test_mangeney_constants():
    _, _, xf = mangeney_exact(np.zeros(1), 15.0)
    assert xf == pytest.approx(111.11, abs=0.01)
    h, _, _ = mangeney_exact(np.array([0.0, 0.0, 0.0]), np.array([5.0, 10.0, 15.0]))
    np.testing.assert_allclose(h, [0.515, 0.590, 0.670], atol=1e-3)


@pytest.fixture(scope="module")
def mangeney_025():
    grid, flow = mangeney_strip(0.25)
    flow.run_one_step(15.0)
    return flow


def test_v2_mangeney_dam_break(mangeney_025):
    e1, e1hu, front = _errors(mangeney_025, 0.25)
    assert e1 <= 0.05
    assert e1hu <= 0.08
    # The h = 0.01 m contour lies 13.57 m behind x_f (h ~ (x_f - x)^2 near the tip:
    # x_f - x = t sqrt(9 g cos(theta) 0.01)), i.e. at 97.54 m, not 0.3 m as the spec says.
    contour = 111.108 - 15.0 * math.sqrt(9 * 9.81 * math.cos(math.radians(22.0)) * 0.01)
    assert contour == pytest.approx(97.54, abs=0.01)
    assert abs(front - contour) / contour <= 0.03


def test_v2_convergence_reported(capsys, mangeney_025):
    errs = []
    for dx in (1.0, 0.5):
        grid, flow = mangeney_strip(dx)
        flow.run_one_step(15.0)
        errs.append(_errors(flow, dx)[0])
    errs.append(_errors(mangeney_025, 0.25)[0])
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    with capsys.disabled():
        print(f"\nV2 Mangeney E1(h) {errs} observed orders {orders}")
    assert np.all(orders >= 0.6)


def test_v2_nothing_moves_when_friction_exceeds_slope():
    grid, flow = periodic_layer(1.0, 0.0, bed_slope_angle=22.0, basal_friction_angle=25.0)
    x0 = flow.solid_particles.x.copy()
    flow.run_one_step(20.0)
    s = flow.solid_particles  # particles may be re-ordered: match them by id
    assert np.max(np.abs(s.x[np.argsort(s.ids)] - x0)) < 1e-3 * 1.0
    assert np.all(flow.solid_particles.vx == 0.0)


def test_v14_bed_fitted_and_dem_modes_agree():
    th = 22.0
    c = math.cos(math.radians(th))
    ds = 0.5
    _, bed_fitted = mangeney_strip(ds)
    bed_fitted.run_one_step(15.0)
    dxh = ds * c
    ncols = int(round(270.0 * c / dxh))
    grid = RasterModelGrid((3, ncols), xy_spacing=dxh, xy_of_lower_left=(-140.0 * c + dxh / 2, 0))
    grid.set_looped_boundaries(True, False)
    grid.add_field("topographic__elevation", -grid.x_of_node * math.tan(math.radians(th)),
                   at="node")  # fmt: skip
    hs = grid.add_zeros("debris_flow__release_solid_thickness", at="node")
    hs[(grid.x_of_node > -120.0 * c) & (grid.x_of_node < 0.0)] = 1.0 / c  # vertical
    dem = SPHTwoPhaseFlow(grid, dimension=1, basal_friction_angle=21.0)
    dem.run_one_step(15.0)
    s = np.arange(-24.6, 100.0, 0.25)
    h_fit = bed_fitted.sample(s, np.full(s.size, ds), "solid")[0]
    h_dem = dem.sample(s * c, np.full(s.size, dxh), "solid")[0] * c  # h_n = h_v cos(theta)
    assert np.sum(np.abs(h_fit - h_dem)) / np.sum(h_fit) <= 0.02
