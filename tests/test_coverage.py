"""The covering smoothing-length law (docs/flow.md, Fronts): coverage distances and the law."""

import math

import numpy as np
import pytest
from landlab import RasterModelGrid

from landlab_geoflow import SPHTwoPhaseFlow
from landlab_geoflow.kernels.coverage import coverage_distance


def _all_pairs(n):
    return np.arange(n + 1) * n, np.tile(np.arange(n, dtype=np.int32), n)


def _lattice(nx, ny, sx, sy, angle=0.0):
    xx, yy = np.meshgrid(np.arange(nx) * sx, np.arange(ny) * sy)
    c, s = math.cos(angle), math.sin(angle)
    x, y = xx.ravel(), yy.ravel()
    return c * x - s * y, s * x + c * y


@pytest.mark.parametrize("angle", [0.0, 10.0, 30.0, 44.0, 60.0, 80.0])
def test_a_square_lattice_covers_its_spacing_in_every_orientation(angle):
    x, y = _lattice(7, 7, 0.5, 0.5, math.radians(angle))
    d = coverage_distance(*_all_pairs(x.size), x, y, 0.0, 0.0, np.ones(x.size, bool))
    inner = np.zeros((7, 7), bool)
    inner[1:-1, 1:-1] = True  # the lattice's edges have one side empty
    assert d[inner.ravel()] == pytest.approx(np.full(25, 0.5), rel=1e-12)
    assert d.max() <= 0.5 * math.sqrt(2.0) * (1 + 1e-12)  # at most a diagonal, at the edges


@pytest.mark.parametrize("angle", [0.0, 20.0, 70.0])
def test_a_stretched_lattice_covers_the_stretch_on_every_column(angle):
    """Columns 4 m apart, rows 1 m apart: d = 4 m on every particle away from the top and
    bottom rows, the first and last columns (one side empty) too."""
    x, y = _lattice(6, 9, 4.0, 1.0, math.radians(angle))
    d = coverage_distance(*_all_pairs(x.size), x, y, 0.0, 0.0, np.ones(x.size, bool)).reshape(9, 6)
    assert d[1:-1] == pytest.approx(np.full((7, 6), 4.0), rel=1e-12)


def test_a_lattice_along_the_quadrant_edges_reads_up_to_its_diagonal():
    """At 45 deg the lattice's own axes lie on the quadrants' edges, and rounding puts both
    neighbours of an axis into the other quadrants: d is then the lattice's diagonal, sqrt(2)
    spacings (a known weakness, docs/flow.md, Fronts)."""
    x, y = _lattice(7, 7, 0.5, 0.5, math.radians(45.0))
    d = coverage_distance(*_all_pairs(x.size), x, y, 0.0, 0.0, np.ones(x.size, bool))
    assert np.all((np.abs(d - 0.5) < 1e-12) | (np.abs(d - 0.5 * math.sqrt(2.0)) < 1e-12))
    assert np.any(np.abs(d - 0.5 * math.sqrt(2.0)) < 1e-12)


def test_empty_axes_and_lone_particles():
    # a row along x: no neighbour on either side in y, so only x counts
    x, y = np.arange(5.0) * 2.0, np.zeros(5)
    d = coverage_distance(*_all_pairs(5), x, y, 0.0, 0.0, np.ones(5, bool))
    assert d == pytest.approx(np.full(5, 2.0))
    # a particle alone (it lists only itself): 0
    one = coverage_distance(np.array([0, 1]), np.array([0], np.int32), np.zeros(1), np.zeros(1),
                            0.0, 0.0, np.ones(1, bool))  # fmt: skip
    assert one.tolist() == [0.0]
    # the nearer side of an axis: neighbours at +1 m and -3 m along x give 1 m
    x, y = np.array([0.0, 1.0, -3.0]), np.zeros(3)
    start, index = np.array([0, 3]), np.array([0, 1, 2], np.int32)
    d = coverage_distance(start, index, x, y, 0.0, 0.0, np.ones(3, bool))
    assert d.tolist() == [1.0]


def test_periodic_axes_use_the_nearest_image():
    x, y = np.array([0.1, 9.9]), np.zeros(2)  # 0.2 m apart across the seam of a 10 m period
    d = coverage_distance(*_all_pairs(2), x, y, 10.0, 0.0, np.ones(2, bool))
    assert d == pytest.approx([0.2, 0.2])


def _layer(law):
    grid = RasterModelGrid((24, 24), xy_spacing=0.5)
    grid.set_looped_boundaries(True, True)
    grid.add_zeros("topographic__elevation", at="node")
    grid.add_field("debris_flow__release_water_thickness", np.ones(grid.number_of_nodes),
                   at="node")  # fmt: skip
    return SPHTwoPhaseFlow(grid, basal_friction_angle=0.0, smoothing_length_law=law)


def test_on_a_lattice_the_covering_law_is_the_isotropic_one():
    """Coverage distance = spacing < kappa sqrt(A): the floor never acts, so a periodic lake,
    its particles shaken by 1 mm, runs bit for bit as with the isotropic law."""
    flows = [_layer(law) for law in ("covering", "isotropic")]
    rng = np.random.default_rng(3)
    dx, dy = rng.normal(0.0, 1e-3, (2, flows[0].water_particles.size))
    for f in flows:
        p = f._state.w
        p.x, p.y = p.x + dx, p.y + dy
        f._update_stage()
        for _ in range(20):
            f.run_one_step(f.calc_time_step())
    a, b = flows[0].water_particles, flows[1].water_particles
    for key in ("x", "y", "vx", "vy", "height", "smoothing_length"):
        assert np.array_equal(getattr(a, key), getattr(b, key)), key


def _stretched_strip(law):
    """Water 1 m deep at 0.5 m spacing on a strip looped across (y), then every x stretched
    4-fold: columns 2 m apart, rows 0.5 m apart."""
    grid = RasterModelGrid((24, 80), xy_spacing=0.5)
    grid.set_looped_boundaries(True, False)  # (top and bottom, sides): y is looped
    grid.add_zeros("topographic__elevation", at="node")
    grid.add_field("debris_flow__release_water_thickness",
                   np.where(grid.x_of_node < 8.0, 1.0, 0.0), at="node")  # fmt: skip
    flow = SPHTwoPhaseFlow(grid, basal_friction_angle=0.0, smoothing_length_law=law)
    w = flow._state.w
    w.x = 4.0 * w.x
    return flow


def test_a_stretched_strip_gets_the_coverage_distance_gradually():
    """Covering: the lengths rise to the 2 m coverage distance, by at most 5 % per
    evaluation once past the isotropic law's own growth, and hold it there with the plain
    kernel sum (grad-h factor 1). Isotropic: the lengths stay below 0.8 of the coverage
    distance."""
    runs = {}
    for law in ("covering", "isotropic"):
        flow = _stretched_strip(law)
        w = flow._state.w
        inner = (w.x > 6.0) & (w.x < 26.0)
        ell = []
        for _ in range(40):
            flow._update_stage()  # one height iteration per evaluation, positions fixed
            ell.append(flow.current_stage.w.ell[inner].copy())
        runs[law] = (np.array(ell), flow.current_stage.w.om[inner])
    cov, om = runs["covering"]
    iso = runs["isotropic"][0]
    assert cov[-1] == pytest.approx(np.full(cov.shape[1], 2.0), rel=1e-12)  # kappa_c d
    assert np.all(om == 1.0)
    assert iso[-1].max() < 0.8 * 2.0
    # where the floor sets the length it rises by at most 5 % per evaluation
    floor_set = cov[1:] > iso[1:] * 1.001
    ratios = cov[1:] / cov[:-1]
    assert floor_set.any() and ratios[floor_set].max() <= 1.05 * (1 + 1e-12)


def test_a_speck_far_lighter_than_its_set_keeps_the_isotropic_law():
    """A water particle of 1e-6 m3 (entrainment's new particles) between two columns of the
    stretched strip: under the covering law its length is the isotropic law's, while the
    strip's particles (0.25 m3 each) take the 2 m coverage distance. Without the mass
    threshold the speck's length rises towards its coverage distance (1.80 m: 1 m along x,
    1.80 m to the nearest particle in its y quadrants), and counted as a neighbour it
    shortens the coverage distances of the columns beside it (to 1 m at its row)."""
    runs = {}
    for law in ("covering", "isotropic"):
        flow = _stretched_strip(law)
        flow.add_material(new_water=(np.array([13.0]), np.array([6.0]), np.array([1e-6])))
        speck = int(np.argmin(flow._state.w.volume))
        for _ in range(40):
            flow._update_stage()
        c, x = flow.current_stage.w, flow._state.w.x
        inner = (x > 6.0) & (x < 26.0) & (np.arange(x.size) != speck)
        runs[law] = (c.ell[speck], c.ell[inner])
    assert runs["covering"][0] == pytest.approx(runs["isotropic"][0], rel=1e-12)
    assert runs["covering"][0] < 0.6
    assert runs["covering"][1] == pytest.approx(np.full(runs["covering"][1].size, 2.0))
