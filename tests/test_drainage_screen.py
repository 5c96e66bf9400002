"""DrainageScreen (docs/drainage_screen.md): the outflow law, the open-area ratio, the free-water
drain time, the drained base without a consolidation column, and the input checks.

Every expected number is derived from the law the component states,

    q = min(q_soil, q_screen),  q_screen = open_area_ratio * screen_permeability,
    q_soil = k g_n / g without a column,  k = n^(m+1) rho_w V_T / ((1 - n)(rho_s - rho_w)),
    free water: q_screen, or h_w / tau with free_water_drain_time = tau,

with a water particle's bed area A_k = V_k / h_w,k. The set-up is a uniform layer on a flat,
doubly periodic grid: it stays at rest and uniform, so every particle drains alike.
"""

import math

import numpy as np
import pytest
from landlab import RasterModelGrid
from landlab.field.errors import FieldError
from scipy.integrate import solve_ivp

from landlab_geoflow import DrainageScreen, SPHTwoPhaseFlow

G = 9.81
RHO_S, RHO_W = 2400.0, 1000.0
N = 8  # nodes per side, 1 m cells: 64 m2 of screen
DRAINED = "drainage_screen__drained_water_depth"


def _layer(hs, hw, mask=None, **kw):
    grid = RasterModelGrid((N, N), xy_spacing=1.0)
    grid.set_looped_boundaries(True, True)
    grid.add_zeros("topographic__elevation", at="node")
    grid.add_full("debris_flow__release_solid_thickness", float(hs), at="node")
    grid.add_full("debris_flow__release_water_thickness", float(hw), at="node")
    m = np.ones(grid.number_of_nodes, dtype=np.uint8) if mask is None else mask
    grid.add_field("drainage_screen__mask", m.astype(np.uint8), at="node")
    return grid, SPHTwoPhaseFlow(grid, **kw)


def _bed_area(flow):
    """Sum of the water particles' bed areas V_k / h_w,k (the law's A_k).

    On the seeding lattice the SPH height is 2.4e-4 below V_k / dx^2, so this is 64.016 m2,
    not 64 m2; using the law's own A_k keeps the expected volumes exact.
    """
    w = flow.water_particles
    return float(np.sum(w.volume / w.height))


def _run(flow, screen, t_end, dt):
    for _ in range(int(round(t_end / dt))):
        flow.run_one_step(dt)
        screen.run_one_step(dt)


def _darcy_k(n, vt, m=1.0):
    return n ** (m + 1.0) * RHO_W * vt / ((1.0 - n) * (RHO_S - RHO_W))


# ------------------------------------------------------------------ free water
@pytest.mark.parametrize("ratio", [1.0, 0.5, 0.25])
def test_free_water_drains_at_open_area_ratio_times_permeability(ratio):
    k = 0.01
    grid, flow = _layer(0.0, 0.5)
    screen = DrainageScreen(grid, flow=flow, screen_permeability=k, open_area_ratio=ratio)
    assert screen.screen_capacity == pytest.approx(ratio * k, rel=1e-15)
    area, v0 = _bed_area(flow), flow.water_volume
    _run(flow, screen, 10.0, 0.5)
    # constant rate q_screen = ratio * k over the whole screen: V = A q t (rel 1e-9: A_k
    # follows the heights' one-Newton-step update as the layer thins, 3e-11 here)
    expected = area * ratio * k * 10.0
    assert screen.drained_water_volume == pytest.approx(expected, rel=1e-9)
    assert flow.water_volume + screen.drained_water_volume == pytest.approx(v0, rel=1e-14)
    depth = grid.at_node["drainage_screen__drained_water_depth"]
    assert depth.sum() * grid.dx * grid.dy == pytest.approx(expected, rel=1e-9)


def test_free_water_drain_time_at_screen_capacity():
    """All of a layer h_w drains in h_w / (ratio * k): here 0.49988 m / 5e-3 m/s = 99.98 s."""
    k, ratio = 0.01, 0.5
    q = ratio * k
    grid, flow = _layer(0.0, 0.5)
    screen = DrainageScreen(grid, flow=flow, screen_permeability=k, open_area_ratio=ratio)
    v0 = flow.water_volume
    h_w = float(flow.water_particles.height.max())  # the law's h_w,k = V_k / A_k
    t_drain = h_w / q
    assert t_drain == pytest.approx(0.5 / q, rel=3e-4)  # 100 s up to the SPH height error
    _run(flow, screen, 99.0, 1.0)  # before t_drain: the layer still holds h_w - q t
    # rel 1e-8: A_k = V_k / h_w,k drifts by ~1e-10 per step with the heights' update (3e-9
    # after 99 steps); the drain time itself is exact to the step
    assert flow.water_volume == pytest.approx(v0 * (1.0 - 99.0 * q / h_w), rel=1e-8)
    _run(flow, screen, 1.0, 1.0)  # past t_drain = 99.98 s: nothing left, never more than held
    assert flow.water_particles.size == 0
    assert flow.water_volume == 0.0
    assert screen.drained_water_volume == pytest.approx(v0, rel=1e-12)
    # half the open area doubles the drain time: at 100 s the full screen drained it at 50 s
    grid2, flow2 = _layer(0.0, 0.5)
    full = DrainageScreen(grid2, flow=flow2, screen_permeability=k, open_area_ratio=1.0)
    _run(flow2, full, 49.0, 1.0)
    assert flow2.water_volume == pytest.approx(v0 * (1.0 - 49.0 * k / h_w), rel=1e-8)
    _run(flow2, full, 1.0, 1.0)
    assert flow2.water_volume == 0.0


@pytest.mark.parametrize("dt", [0.1, 0.75])
def test_free_water_drain_time_scale_is_exponential(dt):
    """free_water_drain_time = tau: dh_w/dt = -h_w / tau, so V(t) = V0 exp(-t / tau) exactly,
    whatever the step (each step removes the fraction 1 - exp(-dt / tau))."""
    tau, t_end = 2.0, 3.0
    grid, flow = _layer(0.0, 0.5)
    # the capacity (1e-6 m/s) would drain 2e-4 m3 in 3 s: tau, not it, sets the outflow
    screen = DrainageScreen(grid, flow=flow, screen_permeability=1e-6, free_water_drain_time=tau)
    v0 = flow.water_volume
    _run(flow, screen, t_end, dt)
    assert flow.water_volume == pytest.approx(v0 * math.exp(-t_end / tau), rel=1e-12)
    assert screen.drained_water_volume == pytest.approx(v0 * (1 - math.exp(-t_end / tau)),
                                                        rel=1e-12)  # fmt: skip


def test_free_water_drain_time_zero_drains_at_once():
    grid, flow = _layer(0.0, 0.5)
    screen = DrainageScreen(grid, flow=flow, screen_permeability=1e-6, free_water_drain_time=0.0)
    v0 = flow.water_volume
    assert v0 == pytest.approx(N * N * 0.5, rel=1e-12)
    _run(flow, screen, 0.1, 0.1)
    assert flow.water_particles.size == 0
    assert screen.drained_water_volume == pytest.approx(v0, rel=1e-12)


def test_only_water_over_the_screen_drains():
    """A screen on half the grid: in the first step only the particles over it lose water."""
    grid = RasterModelGrid((N, N))
    mask = grid.x_of_node < 4.0  # columns 0-3 of 8
    grid, flow = _layer(0.0, 0.5, mask=mask)
    screen = DrainageScreen(grid, flow=flow, screen_permeability=0.01, free_water_drain_time=0.0)
    w = flow.water_particles
    over = screen.on_screen(w.x, w.y)
    assert over.sum() == N * N // 2
    v_over = float(w.volume[over].sum())
    flow.run_one_step(0.01)
    screen.run_one_step(0.01)
    assert screen.drained_water_volume == pytest.approx(v_over, rel=1e-12)
    assert flow.water_particles.size == N * N // 2


# ---------------------------------------------------- under solid, no column
def test_soil_limited_outflow_without_column_follows_darcy():
    """Under solid and without a column q = q_soil = k(n) g_n / g (flat: g_n = g). The water
    depth then obeys dh_w/dt = -(A/A_grid) k(n), n = h_w / (h_s + h_w): integrated here
    with scipy; k falls by 0.8 % as n drops from 0.42 to 0.419, so a constant-k estimate
    (0.139 m3) is 0.4 % off and fails the 1e-4 tolerance (forward-Euler splitting, 1e-5)."""
    vt = 1e-3  # q_soil(0.42) = 2.17e-4 m/s, far below the screen's 1 m/s
    hs, hw = 0.58, 0.42
    grid, flow = _layer(hs, hw, terminal_velocity=vt)
    screen = DrainageScreen(grid, flow=flow, screen_permeability=1.0)
    area = _bed_area(flow)
    st = flow.solid_state
    assert np.allclose(st["n"], 0.42, atol=1e-12)
    k0 = _darcy_k(0.42, vt)
    assert k0 == pytest.approx(2.1724e-4, rel=1e-4)
    scale = area / (N * N)

    def rhs(t, y):
        return [-scale * _darcy_k(y[0] / (hs + y[0]), vt)]

    t_end = 10.0
    sol = solve_ivp(rhs, (0.0, t_end), [hw], rtol=1e-12, atol=1e-14)
    expected = (hw - sol.y[0, -1]) * N * N
    assert abs(expected - area * k0 * t_end) > 3e-3 * expected  # k(n) matters at 1e-4
    _run(flow, screen, t_end, 0.1)
    assert screen.drained_water_volume == pytest.approx(expected, rel=1e-4)
    # the solid never moves: flat, uniform, drained base
    assert np.abs(flow.solid_particles.vx).max() == 0.0


def test_screen_limits_outflow_under_solid_by_open_area_ratio():
    """q = min(q_soil, ratio k): a 1e-3 m/s screen at 10 % open passes 1e-4 m/s < q_soil."""
    vt = 1e-3
    grid, flow = _layer(0.58, 0.42, terminal_velocity=vt)
    screen = DrainageScreen(grid, flow=flow, screen_permeability=1e-3, open_area_ratio=0.1)
    assert screen.screen_capacity == pytest.approx(1e-4, rel=1e-15)
    assert screen.screen_capacity < _darcy_k(0.419, vt)
    area = _bed_area(flow)
    _run(flow, screen, 10.0, 0.1)
    assert screen.drained_water_volume == pytest.approx(area * 1e-4 * 10.0, rel=1e-9)


def test_drained_base_without_column():
    """pore=None: over the screen dp_b = -rho_w g_n alpha h (zero total basal pore pressure),
    depth mean half of it; the effective basal stress is the total one; off the screen 0."""
    grid = RasterModelGrid((N, N))
    mask = grid.x_of_node < 4.0
    grid, flow = _layer(0.58, 0.42, mask=mask, terminal_velocity=1e-3)
    screen = DrainageScreen(grid, flow=flow, pore=None, screen_permeability=1e-3)
    s = flow.solid_particles
    over = screen.on_screen(s.x, s.y)
    assert over.sum() == N * N // 2
    st = flow.solid_state
    dp = flow.basal_excess_pore_pressure
    hyd = RHO_W * st["g_n"] * st["alpha"] * st["h"]
    np.testing.assert_allclose(dp[over], -hyd[over], rtol=1e-14)
    assert np.all(dp[~over] == 0.0)
    # against the layer itself: alpha = 1, h = 1 m up to the SPH height (2.4e-4 low)
    np.testing.assert_allclose(dp[over], -RHO_W * G * 1.0, rtol=5e-4)
    sig_eff = st["rho_prime"] * st["g_n"] * st["h"] - dp
    sig = st["rho_bar"] * st["g_n"] * st["h"]
    np.testing.assert_allclose(sig_eff[over], sig[over], rtol=1e-14)
    # rho_bar = (1 - n) rho_s + n rho_w = 1812 kg/m3 (n = 0.42)
    np.testing.assert_allclose(st["rho_bar"], 0.58 * RHO_S + 0.42 * RHO_W, rtol=1e-14)


# --------------------------------------------------------------------- checks
@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"open_area_ratio": 0.0}, "open_area_ratio"),
        ({"open_area_ratio": 1.5}, "open_area_ratio"),
        ({"screen_permeability": -1e-3}, "screen_permeability"),
        ({"screen_permeability": math.inf}, "screen_permeability"),
        ({"free_water_drain_time": -1.0}, "free_water_drain_time"),
    ],
)
def test_bad_parameters_raise(kwargs, match):
    grid, flow = _layer(0.0, 0.5)
    with pytest.raises(ValueError, match=match):
        DrainageScreen(grid, flow=flow, **kwargs)


def test_needs_flow_and_mask():
    grid, flow = _layer(0.0, 0.5)
    with pytest.raises(ValueError, match="flow"):
        DrainageScreen(grid)
    other, _ = _layer(0.0, 0.5)
    with pytest.raises(ValueError, match="another grid"):
        DrainageScreen(other, flow=flow)
    grid.at_node["drainage_screen__mask"][0] = 2
    with pytest.raises(ValueError, match="0 or 1"):
        DrainageScreen(grid, flow=flow)
    g2 = RasterModelGrid((N, N))
    g2.add_zeros("topographic__elevation", at="node")
    f2 = SPHTwoPhaseFlow(g2)
    with pytest.raises(FieldError, match="drainage_screen__mask"):
        DrainageScreen(g2, flow=f2)
    screen = DrainageScreen(*_layer(0.0, 0.5))
    with pytest.raises(ValueError, match="dt"):
        screen.run_one_step(-1.0)


def test_screen_permeability_as_a_map():
    """A uniform map drains exactly as the number; a map closed (k = 0) over half the
    screen drains nothing there."""
    k = 0.01
    runs = []
    for value in (k, "uniform", "half"):
        grid, flow = _layer(0.0, 0.5)
        if value == "uniform":
            value = grid.add_full("drainage_screen__permeability", k, at="node")
            value = "drainage_screen__permeability"
        elif value == "half":
            value = np.where(grid.x_of_node < 4.0, k, 0.0)
        screen = DrainageScreen(grid, flow=flow, screen_permeability=value)
        _run(flow, screen, 5.0, 0.5)
        runs.append((screen.drained_water_volume, grid.at_node[DRAINED].copy(), grid))
    assert runs[1][0] == runs[0][0]
    np.testing.assert_array_equal(runs[1][1], runs[0][1])
    drained, depth, grid = runs[2]
    assert depth[grid.x_of_node >= 5.0].max() == 0.0 and depth[grid.x_of_node <= 2.0].min() > 0.0
    assert 0.3 * runs[0][0] < drained < 0.7 * runs[0][0]
    with pytest.raises(ValueError, match="screen_permeability .* >= 0 m/s at every open node"):
        DrainageScreen(grid, flow=SPHTwoPhaseFlow(grid), screen_permeability=np.full(64, -1.0))
