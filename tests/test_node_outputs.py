"""The flow's node fields at the active nodes (docs/flow.md, Node outputs): depths equal to a
transfer over the whole grid after every step and the maximum depth their running maximum,
nodes the flow has left reset (their maxima and arrival times kept), and the process
components' fields the closure of the node depths everywhere: also when one call sub-steps
several times, and where a drainage screen empties nodes between steps."""

import numpy as np
from landlab import RasterModelGrid

from landlab_geoflow import (
    Dewatering,
    DrainageScreen,
    PoreConsolidation,
    SPHTwoPhaseFlow,
    particle_depth_at_nodes,
)
from landlab_geoflow.kernels.closure import closure

N_MIN = 0.4


def _sliding_block():
    """A 4 m x 4 m block of 0.6 m solid and 0.35 m water sliding down a 25 degree plane."""
    grid = RasterModelGrid((20, 60), xy_spacing=1.0)
    z = grid.add_field("topographic__elevation", -np.tan(np.radians(25.0)) * grid.x_of_node,
                       at="node")  # fmt: skip
    del z
    x, y = grid.x_of_node, grid.y_of_node
    block = (x > 3) & (x < 8) & (y > 7) & (y < 12)
    grid.add_field("debris_flow__release_solid_thickness", 0.6 * block, at="node")
    grid.add_field("debris_flow__release_water_thickness", 0.35 * block, at="node")
    flow = SPHTwoPhaseFlow(grid, basal_friction_angle=10.0, terminal_velocity=0.05)
    dew = Dewatering(grid, flow=flow, min_porosity=N_MIN)
    pore = PoreConsolidation(grid, flow=flow)
    return grid, flow, (dew, pore), block


def _whole_grid(grid, flow):
    out = []
    for p in (flow.solid_particles, flow.water_particles):
        # particles in the outer half cells count at the edge nodes, as in the flow
        x = np.clip(p.x, 0.0, grid.x_of_node.max())
        y = np.clip(p.y, 0.0, grid.y_of_node.max())
        out.append(particle_depth_at_nodes(grid, x, y, p.volume))
    return out


def test_node_fields_equal_a_whole_grid_transfer_and_the_flow_leaves_no_trace():
    grid, flow, procs, block = _sliding_block()
    at = grid.at_node
    max_depth = np.zeros(grid.number_of_nodes)
    t = 0.0
    while t < 4.0:
        dt = flow.calc_time_step()
        for c in (flow, *procs):
            c.run_one_step(dt)
        t += dt
        hs, hw = _whole_grid(grid, flow)
        n, alpha, h, ha = closure(hs, hw, True, N_MIN, 0.0)
        max_depth = np.maximum(max_depth, h)
        np.testing.assert_allclose(at["debris_flow__solid_depth"], hs, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(at["debris_flow__water_depth"], hw, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(at["debris_flow__depth"], h, rtol=1e-12, atol=1e-14)
        wet = (hs > 0) | (hw > 0)
        np.testing.assert_allclose(at["debris_flow__air_depth"], np.where(wet, ha, 0.0),
                                   rtol=1e-10, atol=1e-14)  # fmt: skip
    np.testing.assert_allclose(at["debris_flow__maximum_depth"], max_depth, rtol=1e-12,
                               atol=1e-14)  # fmt: skip
    # the block has left its release cells: they hold no flow, only their maxima and arrival
    assert min(flow.solid_particles.x.min(), flow.water_particles.x.min()) > 8.0
    assert np.all(at["debris_flow__depth"][block] == 0.0)
    assert np.all(at["debris_flow__speed"][block] == 0.0)
    assert np.all(at["debris_flow__pore_pressure_ratio"][block] == 0.0)
    assert np.all(at["debris_flow__maximum_depth"][block] > 0.5)
    assert np.all(np.isfinite(at["debris_flow__arrival_time"][block]))
    # the active nodes are those of the cells with a particle (now and the update before),
    # far fewer than the grid's
    assert 0 < flow.active_nodes.size < grid.number_of_nodes / 4


def test_one_call_of_several_sub_steps_updates_every_node_it_touched():
    grid, flow, procs, _ = _sliding_block()
    at = grid.at_node
    dt = 1.5  # the stable step is near 0.05 s: about 30 sub-steps in one call
    for c in (flow, *procs):
        c.run_one_step(dt)
    hs, hw = _whole_grid(grid, flow)
    _, alpha, _, ha = closure(hs, hw, True, N_MIN, 0.0)
    wet = (hs > 0) | (hw > 0)
    np.testing.assert_allclose(at["debris_flow__saturated_fraction"], np.where(wet, alpha, 0.0),
                               rtol=1e-10, atol=1e-14)  # fmt: skip
    np.testing.assert_allclose(at["debris_flow__air_depth"], np.where(wet, ha, 0.0),
                               rtol=1e-10, atol=1e-14)  # fmt: skip
    assert np.all(at["debris_flow__pore_pressure_ratio"][hs == 0.0] == 0.0)
    assert np.all(at["debris_flow__pore_pressure_ratio"][hs > 0.0] > 0.0)


def test_nodes_a_drainage_screen_empties_between_steps_are_reset_by_the_next_step():
    """The screen runs after Dewatering and empties nodes with its own update; the next
    step's active nodes hold them, so Dewatering's free water is gone there too."""
    grid = RasterModelGrid((20, 30), xy_spacing=1.0)
    grid.add_zeros("topographic__elevation", at="node")
    x, y = grid.x_of_node, grid.y_of_node
    water = (x > 5) & (x < 14) & (y > 5) & (y < 14)
    grid.add_field("debris_flow__release_water_thickness", 1.0 * water, at="node")
    grid.add_field("drainage_screen__mask", (x > 9).astype(np.uint8), at="node")
    flow = SPHTwoPhaseFlow(grid)
    dew = Dewatering(grid, flow=flow, min_porosity=N_MIN)
    screen = DrainageScreen(grid, flow=flow, free_water_drain_time=0.0)
    at = grid.at_node
    v0 = flow.water_volume
    emptied = 0
    for _ in range(10):
        flow.run_one_step(flow.calc_time_step())
        dew.run_one_step(0.0)
        hw, free = at["debris_flow__water_depth"], at["debris_flow__free_water_depth"]
        np.testing.assert_array_equal(free, hw)  # no solid: all water is free water
        before = hw > 0.0
        screen.run_one_step(flow.calc_time_step())
        emptied += int(np.count_nonzero(before & (at["debris_flow__water_depth"] == 0.0)))
    flow.run_one_step(flow.calc_time_step())  # the last emptying, read by the next step
    dew.run_one_step(0.0)
    np.testing.assert_array_equal(
        at["debris_flow__free_water_depth"], at["debris_flow__water_depth"]
    )
    assert emptied > 10  # the screen's own updates emptied nodes
    assert flow.water_volume < 0.9 * v0
