"""Dewatering (docs/dewatering.md): the two-layer closure at nodes and particles, its switch
from the previous model, reversibility, the reported volumes, and the input checks.

Expected values are the closure's equations (paper eqs 6-12) worked by hand for uniform layers
on a flat periodic grid (particles on the nodes, so node depths are the release depths):

    n_raw = h_w / (h_s + h_w) < n_min:  n = n_min, h = h_s / (1 - n_min),
    alpha = ((1 - n_min)/n_min * h_w/h_s - S_r) / (1 - S_r),  h_a = n_min (1 - S_r)(1 - alpha) h.
"""

import numpy as np
import pytest
from flow_cases import periodic_layer
from landlab import RasterModelGrid

from landlab_geoflow import Dewatering, SPHTwoPhaseFlow
from landlab_geoflow.kernels.closure import closure

N_MIN = 0.4
HS, HW = 0.6, 0.35  # n_raw = 0.35 / 0.95 = 0.368 < 0.4


def _expected(hs, hw, n_min, s_r):
    h = hs / (1.0 - n_min)
    alpha = ((1.0 - n_min) / n_min * hw / hs - s_r) / (1.0 - s_r)
    return h, alpha, n_min * (1.0 - s_r) * (1.0 - alpha) * h


def test_worked_example_by_hand():
    # h = 0.6 / 0.6 = 1 m; alpha = 1.5 * 0.35 / 0.6 = 0.875; h_a = 0.4 * 0.125 * 1 = 0.05 m
    assert _expected(HS, HW, N_MIN, 0.0) == pytest.approx((1.0, 0.875, 0.05), abs=1e-15)
    # S_r = 0.2: alpha = (0.875 - 0.2) / 0.8 = 0.84375; h_a = 0.4 * 0.8 * 0.15625 = 0.05 m
    assert _expected(HS, HW, N_MIN, 0.2) == pytest.approx((1.0, 0.84375, 0.05), abs=1e-15)


@pytest.mark.parametrize("s_r", [0.0, 0.2])
def test_node_fields_are_the_closure_of_the_node_depths(s_r):
    grid, flow = periodic_layer(HS, HW)
    dew = Dewatering(grid, flow=flow, min_porosity=N_MIN, upper_layer_saturation=s_r)
    h, alpha, ha = _expected(HS, HW, N_MIN, s_r)
    at = grid.at_node
    np.testing.assert_allclose(at["debris_flow__saturated_fraction"], alpha, rtol=1e-12)
    np.testing.assert_allclose(at["debris_flow__air_depth"], ha, rtol=1e-12)
    # the air is what the closure's height adds to the partial depths: h - h_s - h_w = 0.05 m
    np.testing.assert_allclose(ha, h - HS - HW, rtol=1e-12)
    assert dew.air_volume == pytest.approx(grid.number_of_nodes * ha * grid.dx**2, rel=1e-12)
    assert dew.free_water_volume == 0.0
    assert dew.min_porosity == N_MIN and dew.upper_layer_saturation == s_r


def test_particles_switch_from_previous_model_to_two_layer():
    """Without the component: alpha = 1, n = n_raw; with it: n = n_min, alpha = 0.875.

    n and alpha depend on the height ratio only, so the SPH heights' lattice error
    (2.4e-4) cancels; h is compared with h_s^SPH / (1 - n_min)."""
    grid, flow = periodic_layer(HS, HW)
    st = flow.solid_state
    np.testing.assert_allclose(st["n"], HW / (HS + HW), rtol=1e-12)
    assert np.all(st["alpha"] == 1.0)
    Dewatering(grid, flow=flow, min_porosity=N_MIN)
    st = flow.solid_state
    np.testing.assert_allclose(st["n"], N_MIN, rtol=1e-12)
    np.testing.assert_allclose(st["alpha"], 0.875, rtol=1e-12)
    np.testing.assert_allclose(st["h"], st["hs"] / (1.0 - N_MIN), rtol=1e-12)
    np.testing.assert_allclose(st["h"], 1.0, rtol=5e-4)
    # layer densities (eqs 27-30): rho_1 = 0.6*2400 + 0.4*1000 = 1840, rho_2 (S_r = 0) = 1440,
    # rho_bar = 0.875 * 1840 + 0.125 * 1440 = 1790, rho' = rho_bar - alpha rho_w = 915
    np.testing.assert_allclose(st["rho_1"], 1840.0, rtol=1e-12)
    np.testing.assert_allclose(st["rho_2"], 1440.0, rtol=1e-12)
    np.testing.assert_allclose(st["rho_bar"], 1790.0, rtol=1e-12)
    np.testing.assert_allclose(st["rho_prime"], 915.0, rtol=1e-12)


def test_saturated_layer_keeps_alpha_one_and_no_air():
    grid, flow = periodic_layer(0.58, 0.42)  # n_raw = 0.42 >= n_min
    dew = Dewatering(grid, flow=flow, min_porosity=N_MIN)
    assert np.all(grid.at_node["debris_flow__saturated_fraction"] == 1.0)
    assert np.all(grid.at_node["debris_flow__air_depth"] == 0.0)
    assert dew.air_volume == 0.0
    np.testing.assert_allclose(flow.solid_state["n"], 0.42, rtol=1e-12)
    np.testing.assert_allclose(grid.at_node["debris_flow__porosity"], 0.42, rtol=1e-12)


def test_closure_is_reversible():
    """With h_s fixed, adding water raises alpha linearly (slope (1-n_min)/(n_min h_s)) to 1 at
    h_w = n_min/(1-n_min) h_s = 0.4 m, then n exceeds n_min with alpha = 1 and no air."""
    hs = np.full(7, 0.6)
    hw = np.array([0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    n, alpha, h, ha = closure(hs, hw, True, N_MIN, 0.0)
    np.testing.assert_allclose(alpha, np.minimum(1.0, 1.5 * hw / 0.6), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(n, np.maximum(N_MIN, hw / (hs + hw)), rtol=1e-12)
    np.testing.assert_allclose(h, np.maximum(1.0, hs + hw), rtol=1e-12)
    np.testing.assert_allclose(ha, h - hs - hw, atol=1e-12)
    # and back down: the same states in reverse (no history in the closure)
    back = closure(hs[::-1].copy(), hw[::-1].copy(), True, N_MIN, 0.0)
    for a, b in zip(back, (n, alpha, h, ha), strict=True):
        np.testing.assert_array_equal(a, b[::-1])


def test_free_water_volume_counts_water_outside_the_skeleton():
    """Solid in half of a periodic grid, water everywhere: nodes without solid hold free water."""
    grid = RasterModelGrid((8, 8), xy_spacing=1.0)
    grid.set_looped_boundaries(True, True)
    grid.add_zeros("topographic__elevation", at="node")
    hs = grid.add_zeros("debris_flow__release_solid_thickness", at="node")
    grid.add_full("debris_flow__release_water_thickness", 0.3, at="node")
    hs[grid.x_of_node < 4.0] = 0.6
    flow = SPHTwoPhaseFlow(grid)
    dew = Dewatering(grid, flow=flow, min_porosity=N_MIN)
    # 32 water-only nodes of 1 m2 with 0.3 m: 9.6 m3 (particles sit on the nodes at t = 0)
    assert dew.free_water_volume == pytest.approx(32 * 0.3, rel=1e-12)
    free = grid.at_node["debris_flow__free_water_depth"]
    assert np.all(free[grid.x_of_node < 4.0] == 0.0)
    # the mixed half: n_raw = 1/3 < 0.4, alpha = 1.5 * 0.3 / 0.6 = 0.75, h_a = 0.4*0.25*1 = 0.1
    mixed = grid.x_of_node < 4.0
    np.testing.assert_allclose(grid.at_node["debris_flow__saturated_fraction"][mixed], 0.75)
    np.testing.assert_allclose(grid.at_node["debris_flow__air_depth"][mixed], 0.1)
    assert dew.air_volume == pytest.approx(32 * 0.1, rel=1e-12)
    # water-only nodes: pure water, alpha = 1, no air
    assert np.all(grid.at_node["debris_flow__saturated_fraction"][~mixed] == 1.0)
    assert np.all(grid.at_node["debris_flow__air_depth"][~mixed] == 0.0)


def test_fields_follow_the_flow_and_volumes_are_kept():
    """A dewatered column slumps for 1 s: the fields are the closure of the current depths,
    and the floor n_min holds at every particle."""
    grid = RasterModelGrid((3, 60), xy_spacing=0.5, xy_of_lower_left=(-20.0, 0.0))
    grid.set_looped_boundaries(True, False)
    grid.add_zeros("topographic__elevation", at="node")
    hs = grid.add_zeros("debris_flow__release_solid_thickness", at="node")
    hw = grid.add_zeros("debris_flow__release_water_thickness", at="node")
    col = (grid.x_of_node > -5.0) & (grid.x_of_node < 0.0)
    hs[col], hw[col] = 2.9, 2.1  # n0 = 0.42
    flow = SPHTwoPhaseFlow(grid, dimension=1, terminal_velocity=5.0)
    dew = Dewatering(grid, flow=flow, min_porosity=N_MIN)
    vs0, vw0 = flow.solid_volume, flow.water_volume
    while flow.elapsed_time < 1.0 - 1e-12:
        dt = min(flow.calc_time_step(), 1.0 - flow.elapsed_time)
        flow.run_one_step(dt)
        dew.run_one_step(dt)
    assert flow.solid_volume == pytest.approx(vs0, rel=1e-13)
    assert flow.water_volume == pytest.approx(vw0, rel=1e-13)
    assert flow.solid_state["n"].min() >= N_MIN - 1e-12
    at = grid.at_node
    n, alpha, h, ha = closure(at["debris_flow__solid_depth"].copy(),
                              at["debris_flow__water_depth"].copy(), True, N_MIN, 0.0)  # fmt: skip
    wet = (at["debris_flow__solid_depth"] > 0) | (at["debris_flow__water_depth"] > 0)
    np.testing.assert_allclose(at["debris_flow__saturated_fraction"][wet], alpha[wet], atol=1e-12)
    np.testing.assert_allclose(at["debris_flow__air_depth"][wet], ha[wet], atol=1e-12)
    assert np.all(at["debris_flow__saturated_fraction"][~wet] == 0.0)
    assert dew.run_one_step(0.0) == 0.0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"min_porosity": 0.0}, "min_porosity"),
        ({"min_porosity": 1.0}, "min_porosity"),
        ({"upper_layer_saturation": 1.0}, "upper_layer_saturation"),
        ({"upper_layer_saturation": -0.1}, "upper_layer_saturation"),
    ],
)
def test_bad_parameters_raise(kwargs, match):
    grid, flow = periodic_layer(HS, HW)
    with pytest.raises(ValueError, match=match):
        Dewatering(grid, flow=flow, **kwargs)


def test_needs_its_flow():
    grid, flow = periodic_layer(HS, HW)
    with pytest.raises(ValueError, match="flow"):
        Dewatering(grid)
    other, _ = periodic_layer(HS, HW)
    with pytest.raises(ValueError, match="another grid"):
        Dewatering(other, flow=flow)
    dew = Dewatering(grid, flow=flow)
    with pytest.raises(ValueError, match="dt"):
        dew.run_one_step(np.nan)
