"""The finite-volume shallow-water reference used as a peer in the UCL test is itself verified.

Checked against Stoker's wet-bed dam break (analytic) and a lake at rest over the UCL flume's
banks, dam and building (exactly at rest), with mass conserved to round-off.
"""

import numpy as np
import pytest
from flow_cases import stoker_exact, stoker_state
from landlab import NodeStatus
from swe_finite_volume import ShallowWaterFV, sample_bilinear

from landlab_geoflow.cases.ucl_obstacle import ucl_obstacle_grid


def _strip(dx, hl, hr):
    nc = int(round(20.0 / dx)) + 1
    x = -10.0 + dx * np.arange(nc)
    h = np.tile(np.where(x < 0.0, hl, hr), (3, 1))
    closed = np.zeros((3, nc), dtype=bool)
    closed[0] = closed[2] = True
    return x, ShallowWaterFV(np.zeros((3, nc)), h, closed, np.zeros_like(closed), dx)


def test_stoker_bore_and_plateau():
    hl, hr = 0.40, 0.02  # the UCL depths
    hm, _, speed = stoker_state(hl, hr)
    x, fv = _strip(0.02, hl, hr)
    v0 = fv.volume()
    fv.run_until(2.0)
    h = fv.h[1]
    front = x[np.flatnonzero(h > 0.5 * (hm + hr))[-1]]
    assert front == pytest.approx(speed * 2.0, abs=0.05)
    plateau = h[(x > 0.35 * speed * 2.0) & (x < 0.85 * speed * 2.0)]
    assert np.max(np.abs(plateau - hm)) < 0.03 * hm
    assert fv.volume() == pytest.approx(v0, rel=1e-13)


def test_dam_break_converges():
    hl, hr = 0.40, 0.02
    errors = []
    for dx in (0.04, 0.02, 0.01):
        x, fv = _strip(dx, hl, hr)
        fv.run_until(1.0)
        errors.append(np.mean(np.abs(fv.h[1] - stoker_exact(x, 1.0, hl, hr))))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 0.6), (errors, orders)


def test_lake_at_rest_over_the_flume_geometry():
    grid = ucl_obstacle_grid(dx=0.1)
    shape = grid.shape
    z = grid.at_node["topographic__elevation"].reshape(shape)
    closed = (grid.status_at_node == NodeStatus.CLOSED).reshape(shape)
    h = np.where(closed, 0.0, np.maximum(0.1 - z, 0.0))  # wet banks and dry bank tops
    fv = ShallowWaterFV(z, h, closed, np.zeros_like(closed), 0.1, manning_n=0.01)
    v0 = fv.volume()
    fv.run_until(2.0)
    u, v = fv.velocities()
    assert np.max(np.abs(u)) < 1e-12 and np.max(np.abs(v)) < 1e-12
    assert np.max(np.abs(fv.h - h)) < 1e-12
    assert fv.volume() == pytest.approx(v0, rel=1e-13)


def test_sample_bilinear_is_exact_for_planes():
    f = 2.0 + 3.0 * np.arange(5)[None, :] - 0.5 * np.arange(4)[:, None]
    x, y = np.array([-0.9, 0.2, 0.99]), np.array([1.1, 2.0, 2.45])
    got = sample_bilinear(f, -1.0, 1.0, 0.5, x, y)
    expect = 2.0 + 3.0 * (x + 1.0) / 0.5 - 0.5 * (y - 1.0) / 0.5
    assert np.allclose(got, expect, rtol=0, atol=1e-12)
