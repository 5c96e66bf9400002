"""SPHTwoPhaseFlow verification: Ritter (V1), conservation (V7), lake at rest (V11),
static pile (V13), thread independence, and the component's input checks."""

import math

import numba
import numpy as np
import pytest
from flow_cases import G, ritter_exact, ritter_strip, total_height
from landlab import NodeStatus, RasterModelGrid

from landlab_geoflow.flow import SPHTwoPhaseFlow

C0 = math.sqrt(G)


def _e1(flow, dx, t=2.0):
    x = np.arange(-6.3, 10.6 + 1e-9, dx / 2)
    h = total_height(flow, x, np.full(x.size, dx))
    he, _ = ritter_exact(x, t)
    return float(np.sum(np.abs(h - he)) / np.sum(he))


@pytest.fixture(scope="module")
def ritter_005():
    grid, flow = ritter_strip(0.05)
    flow.run_one_step(2.0)
    return flow


def test_v1_ritter_profile(ritter_005):
    flow = ritter_005
    assert _e1(flow, 0.05) <= 0.03
    h0, u0, _ = flow.sample(np.array([0.0]), np.array([0.05]), "water")
    assert abs(h0[0] - 4 / 9) / (4 / 9) <= 0.02
    assert abs(u0[0] - 2 * C0 / 3) / (2 * C0 / 3) <= 0.03
    # the 0.05 h0 contour (exact 8.326 m at t = 2 s)
    x = np.arange(4.0, 12.0, 0.005)
    h = flow.sample(x, np.full(x.size, 0.05), "water")[0]
    contour = x[np.flatnonzero(h >= 0.05)[-1]]
    assert abs(contour - 8.326) / 8.326 <= 0.03


def test_v1_ritter_momentum(ritter_005):
    # Momentum of the right half x > 0: the flux h u^2 + g h^2 / 2 at x = 0 times t,
    # i.e. 24/81 g t. The spec's 1/2 g h0^2 t is the momentum of the whole wave
    # (x > -c0 t, untouched by the block's far end until t = 2.8 s).
    flow = ritter_005
    x = np.arange(0.0, 14.0, 0.01)
    h, u, _ = flow.sample(x, np.full(x.size, 0.05), "water")
    assert np.sum(h * u) * 0.01 == pytest.approx(24.0 / 81.0 * G * 2.0, rel=0.01)
    w = flow.water_particles
    wave = w.x > -7.5
    total = np.sum(w.volume[wave] * w.vx[wave]) / (3 * 0.05)  # per unit width
    assert total == pytest.approx(0.5 * G * 2.0, rel=0.01)


def test_v1_convergence_reported(capsys):
    errs = []
    for dx in (0.1, 0.05, 0.025):
        grid, flow = ritter_strip(dx)
        flow.run_one_step(2.0)
        errs.append(_e1(flow, dx))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    with capsys.disabled():
        print(f"\nV1 Ritter E1(h) {errs} observed orders {orders}")
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 0.005
    # docs/flow.md, V1 orders: criterion p >= 0.7 (measured 0.80, 0.78 on 2026-12-17)
    assert np.all(orders >= 0.7), (errs, orders)


def _sine_wave_strip(dt, terminal_velocity, two_phase=True):
    """Smooth periodic 1-D wave (amplitude 10 %, wavelength 20 m) stepped at a fixed dt.

    cfl = 1 and max_time_step = dt make every step exactly dt (the CFL step here is ~0.25 s).
    Two-phase: h_s = 0.58 (1 + 0.1 sin), h_w = 0.42 (1 - 0.1 sin), so n varies and the
    phases move relative to each other under the drag."""
    dx, length = 0.25, 20.0
    grid = RasterModelGrid((3, int(length / dx)), xy_spacing=dx)
    grid.set_looped_boundaries(True, True)
    grid.add_zeros("topographic__elevation", at="node")
    s = np.sin(2 * np.pi * grid.x_of_node / length)
    if two_phase:
        grid.add_field("debris_flow__release_solid_thickness", 0.58 * (1 + 0.1 * s), at="node")
        grid.add_field("debris_flow__release_water_thickness", 0.42 * (1 - 0.1 * s), at="node")
    else:
        grid.add_field("debris_flow__release_water_thickness", 1.0 + 0.1 * s, at="node")
    flow = SPHTwoPhaseFlow(grid, dimension=1, basal_friction_angle=0.0, cfl=1.0,
                           max_time_step=dt, terminal_velocity=terminal_velocity)  # fmt: skip
    flow.run_one_step(1.0)
    state = []
    for p in (flow.water_particles, flow.solid_particles):
        o = np.argsort(p.ids)
        state += [p.x[o], p.vx[o]]
    return np.concatenate(state)


def _observed_time_orders(terminal_velocity, two_phase, dts):
    """Richardson estimate without a reference: p = log2(|u_dt - u_dt/2| / |u_dt/2 - u_dt/4|)."""
    u = [_sine_wave_strip(dt, terminal_velocity, two_phase) for dt in dts]
    d = np.array([np.abs(a - b).max() for a, b in zip(u[:-1], u[1:], strict=True)])
    return d, np.log2(d[:-1] / d[1:])


@pytest.mark.parametrize("two_phase, vt", [(False, 5.0), (True, 0.5)])
def test_verlet_time_integration_is_second_order(two_phase, vt):
    """docs/flow.md: the velocity-Verlet step is second order. Measured 2.00, 2.00 (water) and
    2.00, 2.00 (two phases, V_T = 0.5 m/s) at dt 0.025 -> 0.003125 s; first order would give 1."""
    d, orders = _observed_time_orders(vt, two_phase, (0.025, 0.0125, 0.00625, 0.003125))
    assert np.all((orders >= 1.8) & (orders <= 2.2)), (d, orders)


@pytest.mark.xfail(
    strict=True,
    reason="with weak drag (V_T = 5 m/s, two phases) the observed order falls with dt: "
    "1.73 / 1.55 between dt 0.0125 -> 0.0015625 s (Richardson; 1.65 / 1.48 / 1.38 against a "
    "dt/128 reference), so a first-order error term in the two-phase step, which strong drag "
    "(V_T = 0.5 m/s: 2.00 / 2.00) hides, measured 2026-12-18 on the 2-core machine",
)
def test_verlet_second_order_with_weak_drag():
    d, orders = _observed_time_orders(5.0, True, (0.0125, 0.00625, 0.003125, 0.0015625))
    assert np.all((orders >= 1.8) & (orders <= 2.2)), (d, orders)


def test_v1_two_phase_uniform_porosity_stays_uniform():
    grid, flow = ritter_strip(0.05, two_phase=True)
    flow.run_one_step(2.0)
    st = flow.solid_state
    inner = st["h"] > 0.05
    assert np.max(np.abs(st["n"][inner] - 0.42)) <= 1e-3
    s, w = flow.solid_particles, flow.water_particles
    assert np.max(np.abs(s.vx - w.vx)) <= 1e-3 * C0
    assert _e1(flow, 0.05) <= 0.03


def _walled_pool(dx=1.0, open_right=False):
    grid = RasterModelGrid((14, 30), xy_spacing=dx)
    grid.set_closed_boundaries_at_grid_edges(not open_right, True, True, True)
    x, y = grid.x_of_node, grid.y_of_node
    grid.add_field("topographic__elevation", -0.05 * x + 0.0 * y, at="node")
    block = (x > 3) & (x < 12) & (y > 3) & (y < 10)
    hs = grid.add_zeros("debris_flow__release_solid_thickness", at="node")
    hw = grid.add_zeros("debris_flow__release_water_thickness", at="node")
    hs[block], hw[block] = 0.6, 0.4
    return grid


def test_v7_volume_conservation_with_walls():
    grid = _walled_pool()
    flow = SPHTwoPhaseFlow(grid, basal_friction_angle=5.0, terminal_velocity=0.5)
    vs0, vw0 = flow.solid_volume, flow.water_volume
    flow.run_one_step(8.0)
    assert flow.solid_volume == pytest.approx(vs0, rel=1e-13)
    assert flow.water_volume == pytest.approx(vw0, rel=1e-13)
    assert flow.outflow_solid_volume == flow.outflow_water_volume == 0.0
    # nothing inside the walls, and the grid fields integrate to the volumes
    area = grid.dx * grid.dy
    assert np.sum(grid.at_node["debris_flow__solid_depth"]) * area == pytest.approx(vs0, rel=1e-12)
    closed = grid.status_at_node == NodeStatus.CLOSED
    assert np.all(grid.at_node["debris_flow__water_depth"][closed] == 0.0)
    st = flow.solid_state
    assert np.all(st["h"] >= st["hs"] + st["hw"] - 1e-12)


def test_v7_outflow_is_tallied():
    grid = _walled_pool(open_right=True)
    flow = SPHTwoPhaseFlow(grid, basal_friction_angle=0.0, terminal_velocity=0.5)
    vs0, vw0 = flow.solid_volume, flow.water_volume
    flow.run_one_step(10.0)  # about half has left by now (measured 0.50 of each phase)
    assert 0.0 < flow.outflow_water_volume < vw0
    assert flow.solid_volume + flow.outflow_solid_volume == pytest.approx(vs0, rel=1e-12)
    assert flow.water_volume + flow.outflow_water_volume == pytest.approx(vw0, rel=1e-12)
    # particles in the outer half cells still reach the node fields
    area = grid.dx * grid.dy
    depth = grid.at_node["debris_flow__water_depth"]
    assert np.sum(depth) * area == pytest.approx(flow.water_volume, rel=1e-12)
    # frictionless on a 5 % slope: from rest anywhere in the pool a particle reaches the open
    # edge (x = 29.5 m) within sqrt(2 * 29.5 / (0.05 g)) = 11 s on gravity alone; by 25 s
    # everything has left (measured: all out by 20 s) and the tallies hold the whole release
    flow.run_one_step(15.0)
    assert flow.water_particles.size == flow.solid_particles.size == 0
    assert flow.outflow_water_volume == pytest.approx(vw0, rel=1e-12)
    assert flow.outflow_solid_volume == pytest.approx(vs0, rel=1e-12)


def test_v11_lake_at_rest_over_a_bump():
    dx = 1.0
    grid = RasterModelGrid((24, 24), xy_spacing=dx)
    grid.set_looped_boundaries(True, True)
    x, y = grid.x_of_node, grid.y_of_node
    bump = 0.3 * np.exp(-((x - 12) ** 2 + (y - 12) ** 2) / (2 * 3.0**2))
    grid.add_field("topographic__elevation", bump, at="node")
    grid.add_field("debris_flow__release_water_thickness", 1.0 - bump, at="node")
    flow = SPHTwoPhaseFlow(grid, pressure_gravity="vertical")
    flow.run_one_step(100.0)
    w = flow.water_particles
    speed = np.hypot(w.vx, w.vy)
    assert speed.max() <= 1e-3 * math.sqrt(G * 1.0)
    xs = np.linspace(4, 20, 17)
    xx, yy = np.meshgrid(xs, xs)
    h = flow.sample(xx.ravel(), yy.ravel(), "water")[0]
    z = 0.3 * np.exp(-((xx.ravel() - 12) ** 2 + (yy.ravel() - 12) ** 2) / (2 * 3.0**2))
    assert np.max(np.abs(h + z - 1.0)) <= 0.01


def test_v13_static_pile_does_not_move():
    dx = 0.5
    grid = RasterModelGrid((41, 41), xy_spacing=dx)
    grid.add_zeros("topographic__elevation", at="node")
    r = np.hypot(grid.x_of_node - 10.0, grid.y_of_node - 10.0)
    # cone of 1 m height and 6 m radius: side slope 1/6, well below tan(30 deg)
    hs = grid.add_field("debris_flow__release_solid_thickness", np.maximum(0, 1 - r / 6.0),
                        at="node")  # fmt: skip
    flow = SPHTwoPhaseFlow(grid, basal_friction_angle=30.0)
    x0, y0 = flow.solid_particles.x.copy(), flow.solid_particles.y.copy()
    flow.run_one_step(20.0)
    s = flow.solid_particles
    o = np.argsort(s.ids)  # particles may be re-ordered: match them by id
    assert np.max(np.hypot(s.x[o] - x0, s.y[o] - y0)) < 0.1 * dx
    # Coulomb: the driving slope 1/6 is below tan(30 deg) = 0.577, so the friction holds the
    # pile exactly: no particle ever moves and the deposit is the release, node for node
    assert np.max(np.hypot(s.vx, s.vy)) <= 1e-12
    np.testing.assert_allclose(grid.at_node["debris_flow__solid_depth"], hs, atol=1e-12)
    # the released volume is the cone's pi r^2 h / 3 = 37.699 m3 (node quadrature: 3e-4 low)
    assert flow.solid_volume == pytest.approx(math.pi * 6.0**2 * 1.0 / 3.0, rel=1e-3)


def test_results_do_not_depend_on_thread_count():
    results = []
    n0 = numba.get_num_threads()
    try:
        for nt in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
            numba.set_num_threads(nt)
            grid = _walled_pool()
            flow = SPHTwoPhaseFlow(grid, basal_friction_angle=5.0, terminal_velocity=0.5)
            flow.run_one_step(2.0)
            results.append(np.concatenate([flow.solid_particles.x, flow.water_particles.vx]))
    finally:
        numba.set_num_threads(n0)
    np.testing.assert_allclose(results[0], results[1], rtol=1e-12, atol=1e-12)


def test_no_release_builds_and_runs():
    grid = RasterModelGrid((10, 10))
    grid.add_zeros("topographic__elevation", at="node")
    flow = SPHTwoPhaseFlow(grid)
    assert flow.solid_particles.size == flow.water_particles.size == 0
    assert flow.run_one_step(3.0) == 3.0
    assert flow.elapsed_time == 3.0
    assert np.all(grid.at_node["debris_flow__depth"] == 0.0)
    assert flow.sample(np.array([1.0]), np.array([1.0]))[0].tolist() == [0.0]
    assert flow.sample(np.zeros(0), np.zeros(0))[0].size == 0
    assert flow.solid_state["h"].size == 0


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"solid_density": -1.0}, "solid_density"),
        ({"water_density": 0.0}, "water_density"),
        ({"solid_density": 900.0}, "solid_density"),
        ({"basal_friction_angle": 90.0}, "basal_friction_angle"),
        ({"basal_friction_angle": -1.0}, "basal_friction_angle"),
        ({"particle_spacing": 0.0}, "particle_spacing"),
        ({"terminal_velocity": 0.0}, "terminal_velocity"),
        ({"turbulence_coefficient": -5.0}, "turbulence_coefficient"),
        ({"manning_n": -0.1}, "manning_n"),
        ({"cfl": 0.0}, "cfl"),
        ({"time_scheme": "euler"}, "time_scheme"),
        ({"dimension": 3}, "dimension"),
        ({"dimension": 1}, "dimension"),
    ],
)
def test_bad_parameters_raise(kwargs, name):
    grid = RasterModelGrid((6, 6))
    grid.add_zeros("topographic__elevation", at="node")
    with pytest.raises(ValueError, match=name):
        SPHTwoPhaseFlow(grid, **kwargs)


def test_release_on_closed_nodes_raises():
    grid = RasterModelGrid((6, 6))
    grid.add_zeros("topographic__elevation", at="node")
    grid.add_ones("debris_flow__release_solid_thickness", at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    with pytest.raises(ValueError, match="CLOSED"):
        SPHTwoPhaseFlow(grid)


def test_particle_views_are_read_only_and_rk2_option():
    grid = _walled_pool()
    flow = SPHTwoPhaseFlow(grid, time_scheme="rk2")
    with pytest.raises(ValueError):
        flow.solid_particles.x[0] = 1.0
    steps = 0
    while flow.elapsed_time < 0.5 - 1e-12:  # one step per call at the stable step
        flow.run_one_step(min(flow.calc_time_step(), 0.5 - flow.elapsed_time))
        steps += 1
    n = flow.solid_particles.size + flow.water_particles.size  # walls: nothing leaves
    assert steps >= 2 and flow.particle_steps == steps * n
    assert flow.elapsed_time == pytest.approx(0.5, abs=1e-12)
    assert np.isfinite(grid.at_node["debris_flow__maximum_impact_pressure"]).all()
    arrival = grid.at_node["debris_flow__arrival_time"]
    assert np.nanmin(arrival) == 0.0


@pytest.mark.parametrize("wall_correction, ok", [(True, True), (False, False)])
def test_water_at_rest_in_a_walled_box(wall_correction, ok):
    """Walls: kernel-truncation correction and mirror-ghost pressure keep a pool at rest."""
    grid = RasterModelGrid((16, 20), xy_spacing=0.1)
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    grid.add_zeros("topographic__elevation", at="node")
    hw = grid.add_zeros("debris_flow__release_water_thickness", at="node")
    hw[grid.status_at_node != NodeStatus.CLOSED] = 0.4
    flow = SPHTwoPhaseFlow(grid, wall_correction=wall_correction)
    flow.run_one_step(5.0)
    w = flow.water_particles
    still = bool(np.hypot(w.vx, w.vy).max() <= 1e-3 * math.sqrt(G * 0.4))
    level = bool(np.allclose(w.height, 0.4, rtol=1e-3))
    assert (still and level) is ok  # without the correction the walls pull the pool apart


def test_walls_follow_node_status_changes():
    grid = RasterModelGrid((8, 30), xy_spacing=1.0)
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    grid.add_zeros("topographic__elevation", at="node")
    hw = grid.add_zeros("debris_flow__release_water_thickness", at="node")
    hw[(grid.x_of_node > 0) & (grid.x_of_node < 8) & (grid.status_at_node != 4)] = 1.0
    flow = SPHTwoPhaseFlow(grid)
    grid.status_at_node[(grid.x_of_node == 10)] = NodeStatus.CLOSED  # a new dam
    flow.run_one_step(10.0)
    assert flow.water_particles.x.max() < 10.0 - 0.5 + 1e-9
    assert flow.water_volume == pytest.approx(7 * 6 * 1.0, rel=1e-12)
