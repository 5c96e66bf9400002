"""Terrain sampling at particles: exact on planes, second-order on a smooth hill."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from landlab import NodeStatus, RasterModelGrid

from landlab_geoflow.bed_surface import FLAG_CLOSED, FLAG_OK, FLAG_OUTSIDE, BedSurface


def _grid(shape, dx, func, origin=(0.0, 0.0)):
    grid = RasterModelGrid(shape, xy_spacing=dx, xy_of_lower_left=origin)
    grid.add_field("topographic__elevation", func(grid.x_of_node, grid.y_of_node), at="node")
    return grid


@settings(max_examples=30, deadline=None)
@given(
    a=st.floats(-100, 100),
    b=st.floats(-2, 2),
    c=st.floats(-2, 2),
    seed=st.integers(0, 2**31 - 1),
)
def test_exact_on_planes(a, b, c, seed):
    grid = _grid((9, 12), 3.0, lambda x, y: a + b * x + c * y, origin=(10.0, -5.0))
    bed = BedSurface(grid)
    rng = np.random.default_rng(seed)
    x = rng.uniform(10.0, 10.0 + 33.0, 200)
    y = rng.uniform(-5.0, -5.0 + 24.0, 200)
    s = bed.sample(x, y)
    assert np.all(s.flag == FLAG_OK)
    tol = 1e-10 * (1 + abs(a) + 50 * (abs(b) + abs(c)))
    np.testing.assert_allclose(s.elevation, a + b * x + c * y, rtol=0, atol=tol)
    np.testing.assert_allclose(s.gradient_x, b, rtol=0, atol=1e-11)
    np.testing.assert_allclose(s.gradient_y, c, rtol=0, atol=1e-11)
    for h in (s.hessian_xx, s.hessian_xy, s.hessian_yy):
        np.testing.assert_allclose(h, 0.0, atol=1e-10)
    norm = np.sqrt(1 + b * b + c * c)
    np.testing.assert_allclose(
        s.normal, np.tile([-b / norm, -c / norm, 1 / norm], (200, 1)), atol=1e-14
    )
    np.testing.assert_allclose(s.gravity_factor, 1.0 / norm**2)


def test_quadratic_hessian_and_curvature_gravity():
    r = 50.0
    grid = _grid((21, 21), 1.0, lambda x, y: (x - 10.0) ** 2 / (2 * r) + 0.1 * x * y)
    bed = BedSurface(grid)
    x = np.array([10.0, 7.3, 12.9])
    y = np.array([10.0, 4.4, 15.2])
    s = bed.sample(x, y)
    np.testing.assert_allclose(s.hessian_xx, 1.0 / r, rtol=1e-12)
    np.testing.assert_allclose(s.hessian_xy, 0.1, rtol=1e-12)
    np.testing.assert_allclose(s.hessian_yy, 0.0, atol=1e-12)
    g = 9.81
    u = np.array([4.0, 0.0, 0.0])
    v = np.zeros(3)
    s = bed.sample(x[:1], y[:1] * 0 + 0.0, u[:1], v[:1], gravity=g)
    # at x = 10, y = 0: b_x = 0, b_y = 0.1 x = 1, so g_eff = (g + u^2 K_xx) / 2
    assert s.gravity_factor[0] * g == pytest.approx((g + 16.0 / r) / 2.0, rel=1e-12)


def _hill(x, y):
    return 30.0 * np.exp(-((x - 50.0) ** 2 + (y - 40.0) ** 2) / (2 * 15.0**2))


def _hill_grad(x, y):
    z = _hill(x, y)
    return -z * (x - 50.0) / 15.0**2, -z * (y - 40.0) / 15.0**2


def test_gaussian_hill_order():
    rng = np.random.default_rng(0)
    x = rng.uniform(5.0, 95.0, 2000)
    y = rng.uniform(5.0, 75.0, 2000)
    errs = []
    for dx in (4.0, 2.0, 1.0, 0.5):
        n = (int(round(80 / dx)) + 1, int(round(100 / dx)) + 1)
        bed = BedSurface(_grid(n, dx, _hill))
        s = bed.sample(x, y)
        gx, gy = _hill_grad(x, y)
        errs.append(
            (
                np.abs(s.elevation - _hill(x, y)).max(),
                max(np.abs(s.gradient_x - gx).max(), np.abs(s.gradient_y - gy).max()),
            )
        )
    errs = np.array(errs)
    orders = np.log2(errs[:-1] / errs[1:])
    # reported in the closing note; must be second order
    print("elevation orders", orders[:, 0], "gradient orders", orders[:, 1])
    assert np.all(orders[:, 0] >= 1.8)
    assert np.all(orders[:, 1] >= 1.8)


def test_flags_outside_and_closed_never_nan():
    grid = _grid((6, 6), 1.0, lambda x, y: x + y)
    grid.status_at_node[14] = NodeStatus.CLOSED  # node (row 2, col 2)
    grid.at_node["topographic__elevation"][14] = np.nan  # never read
    bed = BedSurface(grid)
    x = np.array([-1.0, 7.0, 2.5, 0.5, np.nan])
    y = np.array([2.0, 2.0, 2.5, 0.5, 1.0])
    s = bed.sample(x, y)
    assert s.flag.tolist() == [
        FLAG_OUTSIDE,
        FLAG_OUTSIDE,
        FLAG_CLOSED,
        FLAG_OK,
        FLAG_OUTSIDE,
    ]
    for arr in s[:-1]:
        assert np.all(np.isfinite(arr))
    # a point exactly on an open node next to a closed one is fine
    assert bed.sample(np.array([1.0]), np.array([2.0])).flag[0] == FLAG_OK
    # gradients at nodes next to the closed node are one-sided but still exact on a plane
    zx, zy = bed.nodal_gradient()
    open_ = grid.status_at_node != NodeStatus.CLOSED
    np.testing.assert_allclose(zx[open_], 1.0)
    np.testing.assert_allclose(zy[open_], 1.0)


def test_non_finite_open_nodes_rejected():
    grid = _grid((4, 4), 1.0, lambda x, y: x + 0.0)
    grid.at_node["topographic__elevation"][5] = np.inf
    with pytest.raises(ValueError, match="non-finite"):
        BedSurface(grid)


def test_refresh_after_boundary_change():
    grid = _grid((5, 5), 1.0, lambda x, y: x)
    bed = BedSurface(grid)
    assert bed.sample(np.array([2.0]), np.array([2.0])).flag[0] == FLAG_OK
    grid.status_at_node[12] = NodeStatus.CLOSED
    assert bed.sample(np.array([2.0]), np.array([2.0])).flag[0] == FLAG_CLOSED
