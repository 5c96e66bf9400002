"""PoreConsolidation coupled to SPHTwoPhaseFlow (model-spec §5, V4 through the API, V5)."""

import math

import numpy as np
import pytest
from landlab import RasterModelGrid

from landlab_geoflow import PoreConsolidation, SPHTwoPhaseFlow
from landlab_geoflow.contract import check_component

G = 9.81
M = (2 * np.arange(1, 2001) - 1) * np.pi / 2


def triangular_base(tv):
    """Basal value of the triangular (liquefied) profile over its initial value (spec V4 b)."""
    return float(np.sum(2 / M**2 * np.exp(-(M**2) * tv)))


def layer(hs=0.6, hw=0.4, n=6, **kw):
    """Uniform periodic layer at rest; phases locked (tiny V_T) unless told otherwise."""
    grid = RasterModelGrid((n, n), xy_spacing=1.0)
    grid.set_looped_boundaries(True, True)
    grid.add_zeros("topographic__elevation", at="node")
    grid.add_full("debris_flow__release_solid_thickness", float(hs), at="node")
    grid.add_full("debris_flow__release_water_thickness", float(hw), at="node")
    kw.setdefault("terminal_velocity", 1e-6)
    return grid, SPHTwoPhaseFlow(grid, **kw)


# ------------------------------------------------------------------ errors
@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"flow": None}, "flow"),
        ({"oedometric_modulus": 0.0}, "oedometric_modulus"),
        ({"oedometric_modulus": -1e7}, "oedometric_modulus"),
        ({"n_levels": 2}, "n_levels"),
        ({"n_levels": 10.5}, "n_levels"),
        ({"initial_pore_pressure_ratio": 1.2}, "initial_pore_pressure_ratio"),
        ({"initial_pore_pressure_ratio": -0.1}, "initial_pore_pressure_ratio"),
        ({"initial_pore_pressure_ratio": "no_such_field"}, "initial_pore_pressure_ratio"),
        ({"consolidation_coefficient": -1.0}, "consolidation_coefficient"),
        ({"permeability": 0.0}, "permeability"),
        ({"permeability": 1e-3, "consolidation_coefficient": 1.0}, "permeability"),
        ({"scheme": "leapfrog"}, "scheme"),
    ],
)
def test_invalid_parameters_raise_naming_them(kwargs, name):
    grid, flow = layer()
    kw = {"flow": flow}
    kw.update(kwargs)
    with pytest.raises(ValueError, match=name):
        PoreConsolidation(grid, **kw)


def test_contract_and_zero_particles():
    assert check_component(PoreConsolidation) == []
    grid = RasterModelGrid((10, 10))
    grid.add_zeros("topographic__elevation", at="node")
    flow = SPHTwoPhaseFlow(grid)
    pore = PoreConsolidation(grid, flow=flow)
    assert pore.run_one_step(0.1) == 0.1
    assert pore.basal_excess.size == 0 and pore.column_profiles.shape == (0, 21)
    assert np.all(grid.at_node["debris_flow__basal_excess_pore_pressure"] == 0.0)


# --------------------------------------------------------- initial state
def test_initial_profile_and_node_fields():
    grid, flow = layer()
    pore = PoreConsolidation(grid, flow=flow, initial_pore_pressure_ratio=0.5,
                             consolidation_coefficient=0.1)  # fmt: skip
    st = flow.solid_state
    z = np.linspace(0, 1, 21)
    expect = 0.5 * st["g_n"][:, None] * st["h"][:, None] * st["rho_prime"][:, None] * (1 - z)
    np.testing.assert_allclose(pore.column_profiles, expect, rtol=1e-12)
    np.testing.assert_allclose(flow.basal_excess_pore_pressure, pore.basal_excess)
    np.testing.assert_allclose(pore.mean_excess, 0.5 * expect[:, 0], rtol=1e-12)
    # ratio: total basal pore pressure over total normal stress, at nodes
    sigma = st["g_n"] * st["h"] * st["rho_bar"]
    ratio = (1000.0 * st["g_n"] * st["h"] + pore.basal_excess) / sigma
    np.testing.assert_allclose(grid.at_node["debris_flow__pore_pressure_ratio"], ratio[0])
    np.testing.assert_allclose(
        grid.at_node["debris_flow__basal_pore_pressure"],
        1000.0 * st["g_n"][0] * st["h"][0] + pore.basal_excess[0],
    )
    liquefied = PoreConsolidation(grid, flow=flow, initial_pore_pressure_ratio=1.0)
    np.testing.assert_allclose(grid.at_node["debris_flow__pore_pressure_ratio"], 1.0)
    assert liquefied.basal_excess[0] == pytest.approx(st["rho_prime"][0] * G * st["h"][0])


def test_ratio_from_node_field():
    grid, flow = layer()
    ru = grid.add_field("ru0", np.where(grid.x_of_node < 3.0, 0.0, 1.0), at="node")
    pore = PoreConsolidation(grid, flow=flow, initial_pore_pressure_ratio="ru0")
    s = flow.solid_particles
    st = flow.solid_state
    expect = np.where(s.x < 3.0, 0.0, 1.0) * st["rho_prime"] * G * st["h"]
    np.testing.assert_allclose(pore.basal_excess, expect, rtol=1e-12)
    assert ru.max() == 1.0


# ----------------------------------------------------- coefficients, Peclet
def test_coefficient_sources_and_peclet():
    grid, flow = layer(terminal_velocity=0.015)
    p1 = PoreConsolidation(grid, flow=flow, consolidation_coefficient=0.3)
    assert p1.coefficient_source == "consolidation_coefficient"
    np.testing.assert_allclose(p1.consolidation_coefficient_at_particles, 0.3)
    p2 = PoreConsolidation(grid, flow=flow, permeability=1e-3, oedometric_modulus=2e7)
    assert p2.coefficient_source == "permeability"
    np.testing.assert_allclose(p2.consolidation_coefficient_at_particles, 1e-3 * 2e7 / (1e3 * G))
    p3 = PoreConsolidation(grid, flow=flow)
    assert p3.coefficient_source == "terminal_velocity"
    n = flow.solid_state["n"]
    k = n**2 * 1000.0 * 0.015 / ((1 - n) * 1400.0)
    np.testing.assert_allclose(p3.consolidation_coefficient_at_particles, k * 1e7 / (1e3 * G))
    h = flow.solid_state["h"]
    np.testing.assert_allclose(p3.peclet_number, h * 0.015 / (k * 1e7 / (1e3 * G)))
    np.testing.assert_allclose(grid.at_node["debris_flow__peclet_number"], p3.peclet_number[0])
    # spec §5.1: n = 2/7, V_T = 0.015, E_m = 1e7, h = 1 gives c_v = 1.25 and Pe = 1.2e-2
    nn = 2 / 7
    kk = nn**2 * 1000 * 0.015 / ((1 - nn) * 1400)
    assert kk * 1e7 / (1e3 * G) == pytest.approx(1.25, rel=1e-2)
    frozen = PoreConsolidation(grid, flow=flow, consolidation_coefficient=0.0)
    assert np.all(np.isinf(frozen.peclet_number))


# -------------------------------------------------- V4 through the public API
@pytest.mark.parametrize("scheme", ["implicit", "backward_euler", "ftcs"])
def test_static_liquefied_layer_dissipates_as_triangular_series(scheme):
    cv, dt = 0.1, 0.05
    grid, flow = layer()
    pore = PoreConsolidation(grid, flow=flow, consolidation_coefficient=cv,
                             initial_pore_pressure_ratio=1.0, scheme=scheme)  # fmt: skip
    p0 = pore.basal_excess.copy()
    height = pore.column_height
    t, errors = 0.0, {}
    targets = [0.1, 0.2, 0.5]
    while targets:
        flow.run_one_step(dt)
        pore.run_one_step(dt)
        t += dt
        tv = cv * t / height**2
        if tv[0] >= targets[0] - 1e-9:
            exact = np.array([triangular_base(v) for v in tv])
            errors[targets.pop(0)] = float(np.max(np.abs(pore.basal_excess / p0 - exact) / exact))
    assert all(e <= 0.02 for e in errors.values()), errors
    assert np.all(flow.solid_particles.vx == 0.0)


def test_drained_base_dirichlet_and_gradient():
    grid, flow = layer()
    pore = PoreConsolidation(grid, flow=flow, consolidation_coefficient=0.1)
    with pytest.raises(ValueError, match="mask"):
        pore.set_drained_base(np.ones(3, dtype=bool))
    ns = flow.solid_particles.size
    mask = np.arange(ns) % 2 == 0
    pore.set_drained_base(mask)
    np.testing.assert_array_equal(pore.drained_base, mask)
    for _ in range(4):
        flow.run_one_step(0.05)
        pore.run_one_step(0.05)
    st = flow.solid_state
    hyd = 1000.0 * st["g_n"] * st["alpha"] * st["h"]
    np.testing.assert_allclose(pore.basal_excess[mask], -hyd[mask], rtol=1e-12)
    # drained neighbours do not matter (0-D columns): the undrained ones stay at their
    # initial zero excess up to the round-off of the resting layer's heights
    assert np.all(np.abs(pore.basal_excess[~mask]) <= 1e-9 * hyd[~mask])
    grad = pore.basal_gradient
    assert np.all(grad[mask] > 0.0) and np.all(grad[~mask] == 0.0)
    # T_v = 0.02 after the switch: d p/d x3 at the base ~ gamma_w / sqrt(pi T_v) (early times)
    tv = 0.1 * 0.2 / pore.column_height[mask] ** 2
    approx = 1000.0 * G / np.sqrt(np.pi * tv)
    np.testing.assert_allclose(grad[mask], approx, rtol=0.1)


# ---------------------------------------------------------------------- V5
@pytest.mark.parametrize("ratio", [0.0, 0.5, 1.0])
def test_v5_frozen_column_block_acceleration(ratio):
    th, phi = 20.0, 30.0
    grid, flow = layer(bed_slope_angle=th, basal_friction_angle=phi)
    pore = PoreConsolidation(grid, flow=flow, consolidation_coefficient=0.0,
                             initial_pore_pressure_ratio=ratio)  # fmt: skip
    st = flow.solid_state
    h, rhob, rhop = st["h"][0], st["rho_bar"][0], st["rho_prime"][0]
    gn = G * math.cos(math.radians(th))
    dpb = pore.basal_excess.copy()
    assert dpb[0] == pytest.approx(ratio * rhop * gn * h, rel=1e-12)
    for _ in range(10):
        flow.run_one_step(0.1)
        pore.run_one_step(0.1)
    # c_v = 0, uniform layer: only round-off changes of h and n (times E_m = 1e7) act
    np.testing.assert_allclose(pore.basal_excess, dpb, atol=1e-5 * rhop * gn * h)
    a = G * math.sin(math.radians(th)) - math.tan(math.radians(phi)) * (rhop * gn * h - dpb[0]) / (
        rhob * h
    )
    if a <= 0.0:
        assert np.all(flow.solid_particles.vx == 0.0)
    else:
        np.testing.assert_allclose(flow.solid_particles.vx, a * 1.0, rtol=1e-3)
    if ratio == 1.0:
        assert a == pytest.approx(G * math.sin(math.radians(th)), rel=1e-12)  # frictionless


# ------------------------------------------------ columns follow their particles
def test_columns_follow_ids_through_sorting():
    """1-D periodic strip translating uniformly: particles wrap, the flow re-sorts them
    every 50 steps; each column (r_u0 differs by row) must stay with its particle."""
    grid = RasterModelGrid((3, 16), xy_spacing=1.0)
    grid.set_looped_boundaries(True, True)
    grid.add_zeros("topographic__elevation", at="node")
    grid.add_full("debris_flow__release_solid_thickness", 0.6, at="node")
    grid.add_full("debris_flow__release_water_thickness", 0.4, at="node")
    ru = grid.add_field("ru0", 0.3 * (grid.y_of_node + 0.5), at="node")
    flow = SPHTwoPhaseFlow(grid, dimension=1, basal_friction_angle=0.0, terminal_velocity=1e-6)
    flow.set_particle_velocity("solid", 3.0, 0.0)
    flow.set_particle_velocity("water", 3.0, 0.0)
    # porosity term off: with E_m = 1e7 the SPH noise of n at the periodic seam (1e-7)
    # would load the columns by MPa through the explicit coupling (theory page)
    pore = PoreConsolidation(grid, flow=flow, consolidation_coefficient=0.0,
                             initial_pore_pressure_ratio="ru0", porosity_term=False)  # fmt: skip
    ids0 = flow.solid_particles.ids.copy()
    by_id = np.empty(ids0.size)
    by_id[ids0] = pore.basal_excess
    assert np.unique(np.round(by_id, 6)).size == 3 and ru.max() == 0.75
    for _ in range(70):
        flow.run_one_step(0.05)
        pore.run_one_step(0.05)
    assert flow.particle_steps > 0
    ids = flow.solid_particles.ids
    assert not np.array_equal(ids, ids0)  # the order did change
    np.testing.assert_allclose(pore.basal_excess, by_id[ids], rtol=1e-6)
    np.testing.assert_allclose(flow.basal_excess_pore_pressure, by_id[ids], rtol=1e-6)


# ------------------------------------------------------ liquefied runs farther
def _runout(ratio):
    dx = 0.5
    grid = RasterModelGrid((3, 140), xy_spacing=dx, xy_of_lower_left=(-5.0 + dx / 2, 0.0))
    grid.set_looped_boundaries(True, False)
    grid.add_zeros("topographic__elevation", at="node")
    hs = grid.add_zeros("debris_flow__release_solid_thickness", at="node")
    hw = grid.add_zeros("debris_flow__release_water_thickness", at="node")
    block = (grid.x_of_node > 0.0) & (grid.x_of_node < 5.0)
    hs[block], hw[block] = 0.6, 0.4
    flow = SPHTwoPhaseFlow(grid, dimension=1, bed_slope_angle=15.0, basal_friction_angle=25.0,
                           terminal_velocity=1e-6)  # fmt: skip
    # porosity term off (loading and consolidation only): see the theory page
    pore = PoreConsolidation(grid, flow=flow, consolidation_coefficient=0.02,
                             initial_pore_pressure_ratio=ratio, porosity_term=False)  # fmt: skip
    for _ in range(40):
        flow.run_one_step(0.1)
        pore.run_one_step(0.1)
    return float(flow.solid_particles.x.max())


def test_liquefied_release_runs_farther_monotonic_in_ratio():
    fronts = [_runout(r) for r in (0.0, 0.5, 1.0)]  # 14.2, 22.3, 30.8 m
    assert np.all(np.diff(fronts) > 0.0), fronts
    assert fronts[-1] > fronts[0] + 5.0, fronts
