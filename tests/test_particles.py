"""Particle seeding and conservative particle-to-node transfer."""

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from landlab import NodeStatus, RasterModelGrid

from landlab_geoflow.bed_surface import BedSurface
from landlab_geoflow.grid_transfer import (
    TransferError,
    particle_depth_at_nodes,
    volume_weighted_mean_at_nodes,
)
from landlab_geoflow.kernels.boundaries import INSIDE, locate
from landlab_geoflow.particles import ParticleSet, seed_particles


def _release_grid(dx=2.0, shape=(20, 25), seed=1, walls=True):
    grid = RasterModelGrid(shape, xy_spacing=dx, xy_of_lower_left=(100.0, 300.0))
    grid.add_zeros("topographic__elevation", at="node")
    rng = np.random.default_rng(seed)
    hs = grid.add_zeros("debris_flow__release_solid_thickness", at="node")
    hw = grid.add_zeros("debris_flow__release_water_thickness", at="node")
    core = grid.core_nodes
    hs[core] = rng.uniform(0, 2, core.size) * (rng.uniform(size=core.size) > 0.3)
    hw[core] = rng.uniform(0, 1, core.size)
    if walls:
        grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    return grid


def _integral(grid, name):
    return float(np.sum(grid.at_node[name]) * grid.dx * grid.dy)


@settings(max_examples=25, deadline=None)
@given(ratio=st.floats(0.3, 3.0), seed=st.integers(0, 1000))
def test_seeded_volume_matches_integral(ratio, seed):
    grid = _release_grid(seed=seed)
    solid, water = seed_particles(grid, particle_spacing=ratio * grid.dx)
    for pset, name in ((solid, "debris_flow__release_solid_thickness"),
                       (water, "debris_flow__release_water_thickness")):  # fmt: skip
        exact = _integral(grid, name)
        assert abs(pset.total_volume - exact) <= 1e-12 * exact
        assert np.all(pset.volume > 0)
        closed = (grid.status_at_node == NodeStatus.CLOSED).reshape(grid.shape)
        code = locate(pset.x, pset.y, 100.0, 300.0, grid.dx, grid.dy, closed, False, False)
        assert np.all(code == INSIDE)  # nearest node open: never in a wall


def test_aligned_seeding_one_particle_per_node():
    grid = _release_grid(walls=False)
    solid, water = seed_particles(grid)
    hs = grid.at_node["debris_flow__release_solid_thickness"]
    nodes = np.flatnonzero(hs > 0)
    assert solid.size == nodes.size
    np.testing.assert_array_equal(solid.x, grid.x_of_node[nodes])
    np.testing.assert_array_equal(solid.y, grid.y_of_node[nodes])
    np.testing.assert_allclose(solid.volume, hs[nodes] * grid.dx**2, rtol=1e-15)
    np.testing.assert_allclose(solid.height, hs[nodes], rtol=1e-15)
    assert np.all(solid.smoothing_length == 1.2 * grid.dx)


def test_seeding_is_deterministic():
    a = seed_particles(_release_grid(), particle_spacing=1.37)
    b = seed_particles(_release_grid(), particle_spacing=1.37)
    for pa, pb in zip(a, b, strict=True):
        for name, arr in pa.arrays().items():
            np.testing.assert_array_equal(arr, pb.arrays()[name])


def test_no_release_gives_empty_sets():
    grid = RasterModelGrid((10, 10))
    grid.add_zeros("topographic__elevation", at="node")
    solid, water = seed_particles(grid)
    assert solid.size == water.size == 0
    grid.add_zeros("debris_flow__release_solid_thickness", at="node")
    solid, _ = seed_particles(grid)
    assert solid.size == 0 and solid.total_volume == 0.0


def test_film_thinner_than_a_nanometre_is_not_seeded_and_says_so():
    """Raster noise (here 1e-300 m and 1e-12 m) cannot be carried by a particle (its
    squared height underflows): those nodes are left out, with their volume named."""
    grid = _release_grid()
    hs = grid.at_node["debris_flow__release_solid_thickness"]
    full = seed_particles(grid)[0]
    core = grid.core_nodes
    film = core[hs[core] == 0.0][:3]
    hs[film] = [1e-300, 1e-12, 5e-10]
    with pytest.warns(RuntimeWarning, match=r"3 node\(s\) with thickness in \(0, 1e-09 m\)"):
        solid, _ = seed_particles(grid)
    assert solid.size == full.size and solid.total_volume == full.total_volume
    hs[film] = 2e-9  # above the floor: seeded, no warning
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        solid, _ = seed_particles(grid)
    assert solid.total_volume == pytest.approx(full.total_volume + 3 * 2e-9 * grid.dx**2)


@pytest.mark.parametrize(
    "change, match",
    [
        (lambda g: g.at_node["debris_flow__release_solid_thickness"].__setitem__(30, -1.0),
         "non-negative"),
        (lambda g: g.at_node["debris_flow__release_water_thickness"].__setitem__(30, np.nan),
         "non-finite"),
        (lambda g: g.at_node["debris_flow__release_solid_thickness"].__setitem__(0, 1.0),
         "CLOSED"),
    ],
)  # fmt: skip
def test_bad_release_raises(change, match):
    grid = _release_grid()
    change(grid)
    with pytest.raises(ValueError, match=match):
        seed_particles(grid)


def test_bad_spacing_raises():
    grid = _release_grid()
    for bad in (0.0, -1.0, np.nan):
        with pytest.raises(ValueError, match="particle_spacing"):
            seed_particles(grid, particle_spacing=bad)
    with pytest.raises(ValueError, match="smoothing_ratio"):
        seed_particles(grid, smoothing_ratio=0.0)


def test_particle_set_validation_and_select():
    with pytest.raises(ValueError, match="phase"):
        ParticleSet("air")
    with pytest.raises(ValueError, match="entries"):
        ParticleSet("solid", x=np.zeros(2), y=np.zeros(3))
    p = ParticleSet("water", *(np.arange(4.0) + k for k in range(7)))
    q = p.select(np.array([True, False, True, False]))
    assert q.size == 2 and q.x.tolist() == [0.0, 2.0]
    assert q.x.flags.c_contiguous


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 3000))
def test_transfer_conserves_exactly(seed, n):
    grid = _release_grid(walls=True)
    grid.status_at_node[[60, 61, 85]] = NodeStatus.CLOSED  # interior walls
    rng = np.random.default_rng(seed)
    x = rng.uniform(100.0 + 2.0, 100.0 + 46.0, n)
    y = rng.uniform(300.0 + 2.0, 300.0 + 36.0, n)
    ok = BedSurface(grid).flags(x, y) != 1
    vol = rng.uniform(0.1, 5.0, n)
    depth = particle_depth_at_nodes(grid, x[ok], y[ok], vol[ok])
    total = vol[ok].sum()
    assert abs(depth.sum() * grid.dx * grid.dy - total) <= 1e-12 * total
    assert np.all(depth[grid.status_at_node == NodeStatus.CLOSED] == 0.0)


def test_round_trip_seed_then_transfer_is_identity():
    grid = _release_grid(walls=False)
    solid, _ = seed_particles(grid)
    depth = particle_depth_at_nodes(grid, solid.x, solid.y, solid.volume)
    np.testing.assert_allclose(
        depth, grid.at_node["debris_flow__release_solid_thickness"], rtol=1e-14, atol=1e-15
    )


def test_volume_weighted_mean_and_strictness():
    grid = _release_grid(walls=False)
    rng = np.random.default_rng(5)
    x = rng.uniform(100.0, 148.0, 500)
    y = rng.uniform(300.0, 338.0, 500)
    vol = rng.uniform(0.5, 2.0, 500)
    mean = volume_weighted_mean_at_nodes(grid, x, y, vol, np.full(500, 3.25))
    has = particle_depth_at_nodes(grid, x, y, vol) > 0
    np.testing.assert_allclose(mean[has], 3.25, rtol=1e-14)
    assert np.all(mean[~has] == 0.0)
    with pytest.raises(TransferError):
        particle_depth_at_nodes(grid, np.array([0.0]), np.array([0.0]), np.array([1.0]))
    depth = particle_depth_at_nodes(grid, np.array([0.0]), np.array([0.0]), np.array([1.0]),
                                    strict=False)  # fmt: skip
    assert depth.sum() == 0.0


@pytest.mark.parametrize("ratio", [1 / 3, 1 / 2, 1 / 4])
def test_fine_lattice_fills_release_cells_uniformly(ratio):
    grid = RasterModelGrid((12, 12), xy_spacing=15.0)
    hs = grid.add_zeros("debris_flow__release_solid_thickness", at="node")
    block = (np.abs(grid.x_of_node - 80) < 40) & (np.abs(grid.y_of_node - 80) < 40)
    hs[block] = 0.7
    dp = 15.0 * ratio
    solid, _ = seed_particles(grid, particle_spacing=dp)
    per_node = round(1 / ratio) ** 2
    assert solid.size == block.sum() * per_node
    np.testing.assert_allclose(solid.volume, 0.7 * dp * dp, rtol=1e-12)
    np.testing.assert_allclose(solid.height, 0.7, rtol=1e-12)
    # particles stay within half a cell of the release nodes
    xs, ys = grid.x_of_node[block], grid.y_of_node[block]
    assert solid.x.min() >= xs.min() - 7.5 and solid.x.max() < xs.max() + 7.5
    assert solid.y.min() >= ys.min() - 7.5 and solid.y.max() < ys.max() + 7.5


@pytest.mark.parametrize("ratio", [1 / 2, 1 / 3])
def test_fine_lattice_uniform_up_to_the_grid_edges(ratio):
    grid = RasterModelGrid((6, 7), xy_spacing=2.0)
    grid.add_full("debris_flow__release_solid_thickness", 0.5, at="node")
    dp = 2.0 * ratio
    solid, _ = seed_particles(grid, particle_spacing=dp)
    assert solid.size == grid.number_of_nodes * round(1 / ratio) ** 2
    np.testing.assert_allclose(solid.volume, 0.5 * dp * dp, rtol=1e-12)
