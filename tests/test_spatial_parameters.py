"""Spatial parameters: friction, Voellmy, Manning and V_T as numbers, node fields or arrays."""

from __future__ import annotations

import math

import numpy as np
import pytest
from geoflow_fixtures import CONFIG, tiny_grid, write_config
from landlab import NodeStatus, RasterModelGrid

from landlab_geoflow import PoreConsolidation, SPHTwoPhaseFlow
from landlab_geoflow.config import ConfigError, load_config
from landlab_geoflow.model_setup import build_components, prepare_inputs
from landlab_geoflow.terrain_io import GeoReference, write_geotiff

PHI_FIELD = "debris_flow__basal_friction_angle"


def _friction_step_stop(phi1, phi2, dp, mapped=True, theta=30.0, xb=25.0):
    """A 4 m x 0.2 m dry block released at rest on a 30 deg bed-fitted plane whose
    friction angle steps from ``phi1`` to ``phi2`` at ``xb``; returns the start and stop
    positions of its centroid (1-D strip)."""
    dx = 2.0 * dp
    grid = RasterModelGrid((4, int(60.0 / dx)), xy_spacing=dx)
    grid.set_looped_boundaries(True, False)
    grid.add_zeros("topographic__elevation", at="node")
    hs = grid.add_zeros("debris_flow__release_solid_thickness", at="node")
    hs[(grid.x_of_node > 3.0) & (grid.x_of_node <= 7.0)] = 0.2
    grid.add_field(PHI_FIELD, np.where(grid.x_of_node < xb, phi1, phi2), at="node")
    flow = SPHTwoPhaseFlow(
        grid, dimension=1, bed_slope_angle=theta, particle_spacing=dp,
        basal_friction_angle=PHI_FIELD if mapped else phi1,
    )  # fmt: skip
    s = flow.solid_particles
    x0 = float(np.average(s.x, weights=s.volume))
    for _ in range(40):
        flow.run_one_step(0.5)
        if flow.solid_particles.size == 0 or np.abs(flow.solid_particles.vx).max() == 0.0:
            break
    s = flow.solid_particles
    assert s.size and np.abs(s.vx).max() == 0.0, "the block did not stop"
    return x0, float(np.average(s.x, weights=s.volume))


def _energy_line_stop(x0, phi1, phi2, theta=30.0, xb=25.0):
    """Where a rigid block starting at rest at ``x0`` stops: it gains
    ``g (sin - cos tan phi1)`` per metre to ``xb`` and loses ``g (cos tan phi2 - sin)``
    beyond (the step, smeared symmetrically over the block and one cell, does the
    same work as a sharp step at ``xb``)."""
    th = math.radians(theta)
    gain = (xb - x0) * (math.sin(th) - math.cos(th) * math.tan(math.radians(phi1)))
    return xb + gain / (math.cos(th) * math.tan(math.radians(phi2)) - math.sin(th))


def test_friction_step_stops_on_the_energy_line():
    """Measured 2026-12-20: centroid 0.92 % (dp 0.25 m) and 0.45 % (dp 0.125 m) of
    the travel short of the energy line: first-order convergence."""
    errors = []
    for dp in (0.25, 0.125):
        x0, stop = _friction_step_stop(20.0, 40.0, dp)
        exact = _energy_line_stop(x0, 20.0, 40.0)
        errors.append(abs(stop - exact) / (exact - x0))
    assert errors[1] < 0.01
    assert errors[1] < 0.7 * errors[0]  # converges
    # the upper half's friction alone does not stop the block on the 60 m strip
    with pytest.raises(AssertionError, match="did not stop"):
        _friction_step_stop(20.0, 40.0, 0.25, mapped=False)


def _slope_case(**params):
    """Solid and water released on the tiny 17 deg slope, run for 1 s."""
    g = tiny_grid()
    mask = (g.x_of_node - g.x_of_node[0] >= 4.0) & (g.x_of_node - g.x_of_node[0] <= 10.0)
    mask &= (g.y_of_node - g.y_of_node[0] >= 6.0) & (g.y_of_node - g.y_of_node[0] <= 16.0)
    g.add_field("debris_flow__release_solid_thickness", np.where(mask, 0.6, 0.0), at="node")
    g.add_field("debris_flow__release_water_thickness", np.where(mask, 0.4, 0.0), at="node")
    maps = {k: g.add_full(f"debris_flow__{k}", v, at="node") for k, v in params.items()}
    return g, maps


UNIFORM = dict(
    basal_friction_angle=17.0, turbulence_coefficient=400.0, manning_n=0.03,
    terminal_velocity=0.05,
)  # fmt: skip


@pytest.mark.parametrize("given", ["field", "array"])
def test_uniform_maps_give_the_scalar_run_exactly(given):
    g, maps = _slope_case(**UNIFORM)
    args = {k: (f"debris_flow__{k}" if given == "field" else maps[k].copy()) for k in UNIFORM}
    runs = []
    for kwargs in (UNIFORM, args):
        flow = SPHTwoPhaseFlow(g, particle_spacing=1.0, **kwargs)
        flow.run_one_step(1.0)
        runs.append((flow.solid_particles, flow.water_particles))
    for a, b in zip(runs[0], runs[1], strict=True):
        for q in ("x", "y", "vx", "vy", "volume"):
            np.testing.assert_array_equal(getattr(a, q), getattr(b, q))


def test_maps_are_read_live_and_settable():
    g, maps = _slope_case(basal_friction_angle=10.0)
    flow = SPHTwoPhaseFlow(g, particle_spacing=1.0, basal_friction_angle=PHI_FIELD)
    assert flow.basal_friction_angle is maps["basal_friction_angle"]
    flow.run_one_step(1.0)
    v1 = np.abs(flow.solid_particles.vx).mean()
    maps["basal_friction_angle"][:] = 80.0  # a coupled model changes the field
    flow.run_one_step(2.0)
    assert np.abs(flow.solid_particles.vx).max() < 0.5 * v1
    flow.basal_friction_angle = 12.0  # back to a number
    assert flow.basal_friction_angle == 12.0
    flow.manning_n = np.full(g.number_of_nodes, 0.04)
    np.testing.assert_array_equal(flow.manning_n, 0.04)


def test_bad_maps_are_refused_with_the_node():
    g, maps = _slope_case(manning_n=0.02)
    with pytest.raises(ValueError, match="no node field named 'nope'"):
        SPHTwoPhaseFlow(g, manning_n="nope")
    with pytest.raises(ValueError, match="one value per node"):
        SPHTwoPhaseFlow(g, manning_n=np.zeros(3))
    maps["manning_n"][7] = -0.1
    with pytest.raises(ValueError, match=r"manning_n \(field 'debris_flow__manning_n'\) must be "
                       r">= 0 s m\^-1/3 at every open node: 1 node\(s\).*node 7"):  # fmt: skip
        SPHTwoPhaseFlow(g, manning_n="debris_flow__manning_n")
    phi = np.full(g.number_of_nodes, 20.0)
    phi[3] = 90.0
    with pytest.raises(ValueError, match="basal_friction_angle .* in \\[0, 90\\) deg"):
        SPHTwoPhaseFlow(g, basal_friction_angle=phi)
    phi[3] = np.nan  # nodata at a closed node is never read
    g.status_at_node[3] = NodeStatus.CLOSED
    flow = SPHTwoPhaseFlow(g, basal_friction_angle=phi, particle_spacing=1.0)
    flow.run_one_step(0.2)
    assert np.isfinite(flow.solid_particles.x).all()
    with pytest.raises(ValueError, match="terminal_velocity .* > 0 m/s"):
        flow.terminal_velocity = np.zeros(g.number_of_nodes)


def test_terminal_velocity_map_reaches_the_pore_columns():
    """c_v from the drag-Darcy identity uses V_T where each solid particle is."""
    g, _ = _slope_case()
    vt = np.where(g.y_of_node - g.y_of_node[0] < 11.0, 1e-3, 1e-2)
    flow = SPHTwoPhaseFlow(g, particle_spacing=1.0, terminal_velocity=vt)
    pore = PoreConsolidation(g, flow=flow)
    st = flow.solid_state
    cv = pore.consolidation_coefficient_at_particles
    k = flow.drag_permeability(st["n"], st["terminal_velocity"])
    np.testing.assert_allclose(cv, k * pore.oedometric_modulus / (1000.0 * 9.81), rtol=1e-12)
    y = flow.solid_particles.y - g.y_of_node[0]
    assert cv[y < 10.0].max() < cv[y > 12.0].min()
    with pytest.raises(ValueError, match="node map"):
        flow.drag_permeability(st["n"])


def _raster(tmp_path, name, values):
    g = tiny_grid()
    write_geotiff(g, values, tmp_path / name, GeoReference.from_grid(g, crs="EPSG:32614"))


def test_config_takes_a_raster_wherever_a_map_is_accepted(tmp_path):
    g = tiny_grid()
    lower = g.x_of_node - g.x_of_node[0] > 30.0
    _raster(tmp_path, "phi.tif", np.where(lower, 35.0, 15.0))
    text = CONFIG.replace('basal_friction_angle = "15 deg"', 'basal_friction_angle = "phi.tif"')
    cfg = load_config(write_config(tmp_path, text))
    inputs = prepare_inputs(cfg)
    assert "basal_friction_angle_map" in inputs.files
    flow = build_components(cfg, inputs.grid)["flow"]
    np.testing.assert_array_equal(flow.basal_friction_angle, np.where(lower, 35.0, 15.0))
    assert flow.basal_friction_angle is inputs.grid.at_node[PHI_FIELD]

    _raster(tmp_path, "bad.tif", np.full(g.number_of_nodes, 95.0))
    text = CONFIG.replace('basal_friction_angle = "15 deg"', 'basal_friction_angle = "bad.tif"')
    cfg = load_config(write_config(tmp_path, text))
    inputs = prepare_inputs(cfg)
    with pytest.raises(ConfigError, match="material.basal_friction_angle: .*at every open node"):
        build_components(cfg, inputs.grid)
    small = RasterModelGrid((5, 5), xy_spacing=2.0, xy_of_lower_left=(500000.0, 2100000.0))
    write_geotiff(small, np.zeros(25), tmp_path / "small.tif",
                  GeoReference.from_grid(small, crs="EPSG:32614"))  # fmt: skip
    text = CONFIG.replace("manning_n = 0.02", 'manning_n = "small.tif"')
    with pytest.raises(ConfigError, match="material.manning_n: not on the DEM's grid"):
        prepare_inputs(load_config(write_config(tmp_path, text)))
    text = CONFIG.replace("manning_n = 0.02", 'manning_n = "missing.tif"')
    with pytest.raises(ConfigError, match="material.manning_n: file not found"):
        load_config(write_config(tmp_path, text))


@pytest.mark.parametrize("name", sorted(UNIFORM))
def test_each_map_is_read_where_the_particles_are(name):
    """A map that holds the scalar value wherever the flow goes (and twice it far
    downslope) gives the scalar run exactly; a fifth of the value there does not."""
    g, _ = _slope_case()
    far = g.x_of_node - g.x_of_node[0] > 30.0
    base = dict(UNIFORM)
    runs = []
    for value in (UNIFORM[name], np.where(far, 2.0 * UNIFORM[name], UNIFORM[name]),
                  np.full(g.number_of_nodes, 0.2 * UNIFORM[name])):  # fmt: skip
        flow = SPHTwoPhaseFlow(g, particle_spacing=1.0, **{**base, name: value})
        flow.run_one_step(1.0)
        assert flow.solid_particles.x.max() - g.x_of_node[0] < 29.0
        runs.append(np.concatenate([flow.solid_particles.vx, flow.water_particles.vx]))
    np.testing.assert_array_equal(runs[0], runs[1])
    assert np.abs(runs[2] - runs[0]).max() > 1e-3
