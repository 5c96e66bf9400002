"""Entrainment: Hungr's growth law, the erodible-depth limit, exact volume bookkeeping."""

from __future__ import annotations

import math

import numpy as np
import pytest
from landlab import NodeStatus, RasterModelGrid

from landlab_geoflow import Entrainment, SPHTwoPhaseFlow
from landlab_geoflow.bed_surface import BedSurface
from landlab_geoflow.driver import run_coupled

E_S, V0 = 0.02, 2.0  # growth rate (1/m), initial speed (m/s)


def _periodic_layer(n=16, hs=0.6, hw=0.4):
    """A uniform saturated layer over a flat periodic 16 m x 16 m bed."""
    grid = RasterModelGrid((n, n), xy_spacing=1.0)
    grid.set_looped_boundaries(True, True)
    grid.add_zeros("topographic__elevation", at="node")
    grid.add_full("debris_flow__release_solid_thickness", hs, at="node")
    grid.add_full("debris_flow__release_water_thickness", hw, at="node")
    flow = SPHTwoPhaseFlow(grid, basal_friction_angle=0.0)
    flow.set_particle_velocity("solid", V0, 0.0)
    flow.set_particle_velocity("water", V0, 0.0)
    return grid, flow


def test_uniform_layer_grows_as_hungr_closed_form():
    """dV/ds = E_s V with the entrained material at rest (momentum kept): V V' const,
    so V(t) = V0 (1 + E_s v0 t) and s(t) = ln(1 + E_s v0 t) / E_s."""
    grid, flow = _periodic_layer()
    ent = Entrainment(grid, flow=flow, growth_rate=E_S, erodible_depth=100.0,
                      bed_porosity=0.4, bed_saturation=1.0)  # fmt: skip
    vs0, vw0 = flow.solid_volume, flow.water_volume
    x0 = flow.solid_particles.x.copy()
    t = 0.0
    for _ in range(20):
        dt = flow.calc_time_step()
        flow.run_one_step(dt)
        ent.run_one_step(dt)
        t += dt
    growth = 1.0 + E_S * V0 * t
    assert flow.solid_volume == pytest.approx(vs0 * growth, rel=1e-10)
    assert flow.water_volume == pytest.approx(vw0 * growth, rel=1e-10)
    s = flow.solid_particles
    np.testing.assert_allclose(s.vx, V0 / growth, rtol=1e-9)
    np.testing.assert_allclose(flow.water_particles.vx, V0 / growth, rtol=1e-9)
    travelled = float(np.mean(np.mod(s.x - x0 + 8.0, 16.0) - 8.0))  # across the seam
    # the positions move with the step's velocity before its entrainment: O(E_s v dt)
    assert travelled == pytest.approx(math.log(growth) / E_S, rel=E_S * V0 * 0.12)
    # the bed went down by the bulk volume entrained, evenly
    bulk = (vs0 + vw0) * (growth - 1.0)
    eroded = grid.at_node["debris_flow__erosion_depth"]
    np.testing.assert_allclose(eroded, bulk / 256.0, rtol=1e-9)
    np.testing.assert_allclose(grid.at_node["topographic__elevation"], -eroded, rtol=1e-12)
    assert ent.new_water_particles == 0


def test_erodible_depth_limits_the_growth_exactly():
    grid, flow = _periodic_layer()
    ent = Entrainment(grid, flow=flow, growth_rate=0.5, erodible_depth=0.05, bed_porosity=0.25,
                      bed_saturation=0.6)  # fmt: skip
    vs0, vw0 = flow.solid_volume, flow.water_volume
    for _ in range(30):
        dt = flow.calc_time_step()
        flow.run_one_step(dt)
        ent.run_one_step(dt)
    np.testing.assert_allclose(grid.at_node["debris_flow__erosion_depth"], 0.05, rtol=1e-12)
    assert np.all(grid.at_node["soil__depth"] == 0.0)
    assert flow.solid_volume - vs0 == pytest.approx(0.05 * 256 * 0.75, rel=1e-12)
    assert flow.water_volume - vw0 == pytest.approx(0.05 * 256 * 0.25 * 0.6, rel=1e-12)


def _slope(soil=0.3, water=True):
    grid = RasterModelGrid((14, 40), xy_spacing=1.0)
    grid.add_field("topographic__elevation", np.maximum(0.0, 0.4 * (28.0 - grid.x_of_node)),
                   at="node")  # fmt: skip
    grid.set_closed_boundaries_at_grid_edges(False, True, True, True)
    block = (
        (grid.x_of_node > 2) & (grid.x_of_node < 7) & (grid.y_of_node > 4) & (grid.y_of_node < 9)
    )
    grid.add_field("debris_flow__release_solid_thickness", np.where(block, 0.6, 0.0), at="node")
    grid.add_field("debris_flow__release_water_thickness",
                   np.where(block, 0.4 if water else 0.0, 0.0), at="node")  # fmt: skip
    grid.add_full("soil__depth", soil, at="node")
    return grid


@pytest.mark.parametrize("how", ["zero growth rate", "no erodible depth"])
def test_a_non_erodible_bed_gives_the_uneroded_run_exactly(how):
    runs = []
    for with_entrainment in (False, True):
        grid = _slope(soil=0.0 if how == "no erodible depth" else 0.3)
        flow = SPHTwoPhaseFlow(grid, basal_friction_angle=15.0)
        procs = []
        if with_entrainment:
            procs = [Entrainment(grid, flow=flow, growth_rate=0.0 if how == "zero growth rate"
                                 else 0.1)]  # fmt: skip
        run_coupled(flow, procs, end_time=3.0, output_times=[0.0, 3.0], progress=False)
        runs.append((flow.solid_particles.x.copy(), flow.water_particles.vx.copy(),
                     grid.at_node["topographic__elevation"].copy()))  # fmt: skip
    for a, b in zip(*runs, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("water", [True, False])
def test_volumes_balance_and_the_deposit_becomes_bed(water):
    grid = _slope(water=water)
    z0 = grid.at_node["topographic__elevation"].copy()
    flow = SPHTwoPhaseFlow(grid, basal_friction_angle=15.0)
    ent = Entrainment(grid, flow=flow, growth_rate=0.05, bed_porosity=0.35, bed_saturation=0.8)
    rec = run_coupled(flow, [ent], end_time=6.0, output_times=[0.0, 6.0], progress=False)
    assert rec.stop_reason == "end_time"  # the driver's balance held at every step
    b = ent.budget
    assert b["entrained_solid"] > 0.05 * b["released_solid"]
    for phase in ("solid", "water"):
        assert abs(b[f"{phase}_balance"]) <= 1e-12 * b["released_solid"]
    lowered = float(np.sum(z0 - grid.at_node["topographic__elevation"]))
    assert lowered == pytest.approx(b["entrained_bulk"], rel=1e-12)
    water = b["entrained_water"] + b["pending_water"]  # pending: < 1 nm at nodes without water
    assert water == pytest.approx(b["entrained_bulk"] * 0.35 * 0.8, rel=1e-12)
    assert b["entrained_solid"] == pytest.approx(b["entrained_bulk"] * 0.65, rel=1e-12)
    if not water:  # a dry flow gets the bed's pore water as new particles
        assert ent.new_water_particles > 0 and flow.water_particles.size > 0
    solid, water_v = b["in_flow_solid"], b["in_flow_water"]
    z1 = grid.at_node["topographic__elevation"].copy()
    assert ent.deposit() == (solid, water_v)
    raised = float(np.sum(grid.at_node["topographic__elevation"] - z1))
    assert raised == pytest.approx(solid + water_v, rel=1e-12)
    b = ent.budget
    assert b["in_flow_solid"] == 0.0 and abs(b["solid_balance"]) <= 1e-12 * b["released_solid"]
    # the flow's bed follows: a fresh surface of the new elevation samples the same
    fresh = BedSurface(grid)
    for name in ("z", "zx", "zy", "zxx", "zxy", "zyy", "hermite_cells"):
        np.testing.assert_array_equal(getattr(flow._domain.bed, name), getattr(fresh, name))


def test_bed_window_refresh_equals_a_full_refresh():
    rng = np.random.default_rng(3)
    grid = RasterModelGrid((60, 70), xy_spacing=2.0)
    y, x = grid.y_of_node, grid.x_of_node
    z = grid.add_field("topographic__elevation", 0.05 * (x - 60) ** 2 / 20 + np.sin(y / 9) * 4,
                       at="node")  # fmt: skip
    grid.status_at_node[rng.choice(grid.number_of_nodes, 40, replace=False)] = NodeStatus.CLOSED
    bed = BedSurface(grid)
    for r0, c0 in ((0, 0), (25, 30), (55, 64), (2, 50)):
        block = np.zeros(grid.shape, dtype=bool)
        block[r0 : r0 + 5, c0 : c0 + 6] = True
        z[block.reshape(-1)] -= rng.uniform(0.0, 0.5, int(block.sum()))
        bed.refresh_window(slice(r0, r0 + 5), slice(c0, c0 + 6))
        fresh = BedSurface(grid)
        for name in ("z", "zx", "zy", "zxx", "zxy", "zyy", "hermite_cells"):
            np.testing.assert_array_equal(getattr(bed, name), getattr(fresh, name), err_msg=name)


def test_bad_entrainment_inputs():
    grid = _slope()
    flow = SPHTwoPhaseFlow(grid)
    with pytest.raises(ValueError, match="growth_rate must be >= 0"):
        Entrainment(grid, flow=flow, growth_rate=-1.0)
    with pytest.raises(ValueError, match="bed_porosity .* in \\[0, 1\\) at every open node"):
        Entrainment(grid, flow=flow, bed_porosity=np.full(grid.number_of_nodes, 1.0))
    with pytest.raises(ValueError, match="no node field named 'till'"):
        Entrainment(grid, flow=flow, erodible_depth="till")
    with pytest.raises(ValueError, match="already has 'soil__depth'"):
        Entrainment(grid, flow=flow, erodible_depth=1.0)
    with pytest.raises(ValueError, match="needs the SPHTwoPhaseFlow"):
        Entrainment(grid)


def test_geoflow_run_with_entrainment_writes_the_new_bed(tmp_path, capsys):
    import json

    import rasterio
    from geoflow_fixtures import CONFIG, tiny_grid, write_config

    from landlab_geoflow import cli
    from landlab_geoflow.terrain_io import GeoReference, write_geotiff

    g = tiny_grid()
    soil = np.where(g.x_of_node - g.x_of_node[0] < 40.0, 0.4, 0.0)
    write_geotiff(g, soil, tmp_path / "soil.tif", GeoReference.from_grid(g, crs="EPSG:32614"))
    text = CONFIG + ('\n[entrainment]\ngrowth_rate = "0.05 1/m"\nerodible_depth = "soil.tif"\n'
                     "bed_porosity = 0.35\ndeposit = true\n")  # fmt: skip
    cfg = write_config(tmp_path, text)
    out = tmp_path / "run"
    assert cli.main(["run", str(cfg), "--out", str(out)]) == 0, capsys.readouterr().err
    for name in ("erosion_depth.tif", "deposit_thickness.tif", "topography_after.tif"):
        assert (out / name).is_file()
    res = json.loads((out / "run.json").read_text())["results"]
    assert res["entrained_solid_volume_m3"] > 0.0
    assert abs(res["volume_balance_error"]) < 1e-12
    assert res["deposited_solid_volume_m3"] == pytest.approx(res["final_solid_volume_m3"])
    with rasterio.open(out / "erosion_depth.tif") as src:
        eroded = src.read(1)[::-1].reshape(-1)
    assert eroded.max() <= 0.4 + 1e-6 and eroded[soil == 0.0].max() == 0.0
    with rasterio.open(out / "topography_after.tif") as src:
        after = src.read(1)[::-1].reshape(-1)
    with rasterio.open(out / "deposit_thickness.tif") as src:
        deposit = src.read(1)[::-1].reshape(-1)
    z0 = g.at_node["topographic__elevation"]
    np.testing.assert_allclose(after, z0 - eroded + deposit, atol=1e-4)  # float32 rasters
    bad = write_config(tmp_path, CONFIG + "\n[entrainment]\ngrowth_rate = 0.05\n", "bad.toml")
    assert cli.main(["run", str(bad), "--out", str(tmp_path / "bad")]) == 2
    assert "entrainment.erodible_depth: required" in capsys.readouterr().err
    bad = write_config(tmp_path, CONFIG + "\n[entrainment]\nbed_porosity = 0.3\n", "bad2.toml")
    assert cli.main(["run", str(bad), "--out", str(tmp_path / "bad2")]) == 2
    assert "entrainment.growth_rate: required with entrainment.bed_porosity" in (
        capsys.readouterr().err
    )
