"""Free water beyond the skeleton's loosest packing (issue 18, item 3; docs/free_water.md).

* Free water over a held skeleton drains at Manning's speed of the free layer,
  ``h_f^(2/3) S^(1/2) / n_m``, thousands of times the Darcy flux through the skeleton;
  without free water the same water is locked to its skeleton.
* The coefficients are continuous where free water appears (``h_f -> 0``: the
  mixture's drag and Manning) and where the skeleton vanishes (``h_s -> 0``: Manning's
  resistance of pure water).
* A mixture inside its packing range behaves exactly as without the option.
* Volumes are exact while water passes between pores and free water, and free water
  leaves its skeleton behind on a slope.
"""

import math

import numpy as np
import pytest
from flow_cases import mixture_strip, periodic_layer, ritter_strip
from landlab import RasterModelGrid

from landlab_geoflow import SPHTwoPhaseFlow
from landlab_geoflow.kernels.free_water import WATER_VISCOSITY, free_water_point
from landlab_geoflow.kernels.interaction import drag_coefficient_point

G, RHO_S, RHO_W = 9.81, 2400.0, 1000.0


def _point(hs, hw, vs, vw, n_max=0.4, n_m=0.05, vt=0.015, c=None, km=None):
    """free_water_point on a flat bed (1-D velocities), with the drag law's pore
    coefficient and the mixture's Manning rate unless given."""
    hc = n_max * hs / (1.0 - n_max)
    if c is None:
        n, h = (n_max, hc) if hw > hc else (hw / (hs + hw), hw)
        c = drag_coefficient_point(n, h, RHO_S, RHO_W, G, vt, 1.0)
    if km is None:
        km = G * n_m**2 * abs(vw) / (hs + hw) ** (4.0 / 3.0)
    return free_water_point(hs, hw, vs, 0.0, vw, 0.0, 0.0, 0.0, 1.0, c, km, n_max, n_m,
                            RHO_W, G, WATER_VISCOSITY)  # fmt: skip


def test_within_the_packing_the_coefficients_are_the_mixtures():
    assert _point(0.6, 0.4, 1.0, 1.2, c=3000.0, km=0.01) == (3000.0, 0.0, 0.01)
    assert _point(0.6, 0.3, 1.0, 1.2, c=3000.0, km=0.01) == (3000.0, 0.0, 0.01)


def test_coefficients_are_continuous_where_free_water_appears():
    """h_f -> 0 with phases 1 mm/s apart: the drag tends to the pore column's (the
    mixture's at n_max) like h_f, the water-only rate to 0 and the damping to the
    mixture's Manning rate like h_f^(2/3) (measured 2026-12-20: damping off by 5.0e-3,
    2.5e-4, 1.2e-5 at h_f = 1e-4, 1e-6, 1e-8 m)."""
    hs, hc, vs, vw = 0.6, 0.4, 2.0, 2.001
    c0, b0, k0 = _point(hs, hc, vs, vw)
    errors = []
    for eps in (1e-4, 1e-6, 1e-8):
        c, b, k = _point(hs, hc + eps, vs, vw)
        assert c == pytest.approx(c0, rel=10 * eps)
        assert abs(b) < 10 * eps ** (2.0 / 3.0)
        assert k == pytest.approx(k0, rel=30 * eps ** (2.0 / 3.0))
        errors.append(abs(k / k0 - 1.0))
    assert errors[0] > 10 * errors[1] > 100 * errors[2]


def test_coefficients_tend_to_pure_water_as_the_skeleton_vanishes():
    """h_s -> 0 under 1 m of water moving at 2 m/s: the damping tends to Manning's rate
    of pure water g n^2 |v| / h^(4/3) and the drag on the vanishing skeleton to the
    laminar film's 3 mu / h_f, both like h_s (the drag's excess is h_p C_f / h_f, about
    33 h_s here)."""
    hw, v = 1.0, 2.0
    pure = G * 0.05**2 * v / hw ** (4.0 / 3.0)
    for hs in (1e-3, 1e-5, 1e-7):
        c, b, k = _point(hs, hw, v, v)
        assert k == pytest.approx(pure, rel=10 * hs)
        assert abs(c - 3.0 * WATER_VISCOSITY / hw) < 40 * hs
        assert 0.0 <= c / (RHO_W * hw) + b < 1e-4


def test_coefficients_on_a_slope_tend_to_the_flows_manning_rate():
    """On a 30 deg bed (area factor sf = 1.1547) the free layer's stresses count per
    horizontal area, as the mixture's Manning rate does: as h_s -> 0 the damping tends to
    g n^2 |V| / h_n^(4/3) with the bed-normal depth h_n = h / sf and |V| the speed along
    the bed."""
    bx = math.tan(math.radians(30.0))
    sf = math.sqrt(1.0 + bx * bx)
    hw, vx = 1.0, 2.0
    speed = vx * sf  # along the bed
    pure = G * 0.05**2 * speed / (hw / sf) ** (4.0 / 3.0)
    for hs in (1e-5, 1e-7):
        hc = 0.4 * hs / 0.6
        c = drag_coefficient_point(0.4, hc, RHO_S, RHO_W, G, 0.015, 1.0)
        _, _, k = free_water_point(hs, hw, vx, 0.0, vx, 0.0, bx, 0.0, sf, c, pure, 0.4, 0.05,
                                   RHO_W, G, WATER_VISCOSITY)  # fmt: skip
        assert k == pytest.approx(pure, rel=10 * hs)


def _held_skeleton(max_porosity, t_end=60.0):
    """A saturated skeleton held by friction (35 deg on a 3 deg plane; h_s = 0.6 m, 0.4 m of
    pore water at n_max = 0.4) under 0.6 m of water: 0.2 m of it free when n_max = 0.4.
    Manning 0.05, V_T = 15 mm/s, particles at 0.5 m on a doubly periodic 8 m square."""
    _, flow = periodic_layer(0.6, 0.6, n=8, dx=1.0, bed_slope_angle=3.0,
                             basal_friction_angle=35.0, manning_n=0.05,
                             terminal_velocity=0.015, max_porosity=max_porosity,
                             particle_spacing=0.5)  # fmt: skip
    flow.run_one_step(t_end)
    return flow


def test_free_water_over_a_held_skeleton_drains_at_the_manning_speed():
    """Measured 2026-12-20 at 60 s: mean water velocity 0.5230 m/s, so the free layer
    moves at 0.5230 * 0.6 / 0.2 = 1.5691 m/s against Manning's 1.5648 m/s (+0.28 %: the
    free depth read from the water passing over the solid lattice varies by a few mm,
    and the pore water seeps too); the solid stays at rest. The free layer's flux is
    2,100 times the Darcy flux through the 1 m skeleton; without free water the same
    water seeps at 5.6e-4 m/s, the Darcy velocity at n = 0.5."""
    s = math.sin(math.radians(3.0))
    hf = 0.2
    manning = hf ** (2.0 / 3.0) * math.sqrt(s) / 0.05
    flow = _held_skeleton(0.4)
    assert np.all(flow.solid_particles.vx == 0.0)
    v_free = float(flow.water_particles.vx.mean()) * 0.6 / hf
    assert v_free == pytest.approx(manning, rel=0.01)
    # Darcy flux through the held skeleton (1 m at n_max) under the slope's gradient
    k = flow.drag_permeability(0.4, terminal_velocity=0.015)
    darcy = float(k) * s * 1.0
    assert hf * v_free / darcy > 1e3
    assert flow.free_water_volume == pytest.approx(hf * 64.0, rel=0.01)
    locked = _held_skeleton(1.0)
    assert np.all(locked.solid_particles.vx == 0.0)
    assert float(np.abs(locked.water_particles.vx).max()) < 1e-3
    assert locked.free_water_volume == 0.0


def test_the_layers_move_at_darcys_and_mannings_speeds():
    """flow.water_layers over the held skeleton (measured 2026-12-20 at 60 s): the pore
    water seeps at 3.759e-4 m/s against Darcy's k S / n_max = 3.738e-4 m/s, the free
    water runs at 1.5685 m/s against Manning's 1.5648 m/s, and the layers' fluxes add up
    to the water particles' mean flux."""
    s = math.sin(math.radians(3.0))
    flow = _held_skeleton(0.4)
    layers = flow.water_layers
    k = float(flow.drag_permeability(0.4, terminal_velocity=0.015))
    assert layers["pore_velocity"][:, 0] == pytest.approx(k * s / 0.4, rel=0.02)
    manning = 0.2 ** (2.0 / 3.0) * math.sqrt(s) / 0.05
    assert layers["free_velocity"][:, 0] == pytest.approx(manning, rel=0.01)
    assert layers["free_height"] == pytest.approx(0.2, rel=0.01)
    flux = (
        0.4 * layers["pore_velocity"][:, 0] + layers["free_height"] * layers["free_velocity"][:, 0]
    )
    hw = 0.4 + layers["free_height"]
    assert float(np.mean(flux / hw)) == pytest.approx(float(flow.water_particles.vx.mean()),
                                                      rel=1e-3)  # fmt: skip
    locked = _held_skeleton(1.0).water_layers
    np.testing.assert_array_equal(locked["pore_velocity"], locked["free_velocity"])
    assert not np.any(locked["free_height"])


def test_a_mixture_inside_its_packing_is_unchanged():
    """The two-phase Ritter strip keeps n = 0.42 everywhere (V1): with n_max = 0.45 no
    water is ever free and the run is bit-identical to the one without free water."""
    runs = []
    for kw in ({}, {"max_porosity": 0.45}):
        _, flow = ritter_strip(0.1, two_phase=True, **kw)
        n_max = 0.0
        for _ in range(40):
            flow.run_one_step(0.025)
            n_max = max(n_max, float(flow.current_stage.w.n.max()))
        runs.append(flow)
        assert n_max < 0.45
        assert flow.free_water_volume == 0.0
    for name in ("solid_particles", "water_particles"):
        a, b = getattr(runs[0], name), getattr(runs[1], name)
        for attr in ("x", "vx", "height", "volume"):
            np.testing.assert_array_equal(getattr(a, attr), getattr(b, attr))


def _slope_strip(max_porosity, t_end):
    """1-D strip down an 8 deg plane, open at both ends, friction 12 deg, Manning 0.05,
    V_T = 1e-3 m/s: 1.2 m solid + 0.8 m water (n = 0.4) over 40 m, particles at 0.5 m."""
    flow = mixture_strip(300.0, False, 12.0, max_porosity=max_porosity)
    v0 = flow.water_volume
    free = []
    t = 0.0
    while t < t_end:
        dt = flow.calc_time_step()
        flow.run_one_step(dt)
        t += dt
        free.append(flow.free_water_volume)
        assert abs(flow.water_volume - v0) <= 1e-12 * v0
    s, w = flow.solid_particles, flow.water_particles
    offset = np.sum(w.volume * w.x) / w.volume.sum() - np.sum(s.volume * s.x) / s.volume.sum()
    return float(offset), np.array(free)


def test_free_water_leaves_its_skeleton_and_volumes_stay_exact():
    """With n_max = 0.3 the 0.29 m of water beyond the packing is free: after 16 s the water
    centroid leads the solid's by 8.78 m (2026-12-20), and the free volume moves between
    16.91 and 17.25 m3 (water passing between pores and free water) while the water
    volume stays exact; with n_max = 1 the phases stay locked (offset 0.3 mm)."""
    offset, free = _slope_strip(0.3, 16.0)
    assert offset > 5.0
    assert free.max() - free.min() > 0.1  # m3: the partition changes; the volume does not
    assert free[0] == pytest.approx((0.8 - 0.3 / 0.7 * 1.2) * 40.0 * 1.5, rel=0.02)
    locked, free_locked = _slope_strip(1.0, 16.0)
    assert abs(locked) < 0.01
    assert np.all(free_locked == 0.0)


def test_max_porosity_is_validated():
    grid = RasterModelGrid((4, 4))
    grid.add_zeros("topographic__elevation", at="node")
    for bad in (0.0, 1.5, -0.1):
        with pytest.raises(ValueError, match="max_porosity"):
            SPHTwoPhaseFlow(grid, max_porosity=bad)


def test_free_water_head_is_not_loading_of_the_skeleton():
    """Free water poured over a saturated skeleton (h_s = 0.6 m at n_max = 0.4, 0.2 m of
    free water, raised to 0.4 m) adds hydrostatic head only: the consolidation columns
    span the 1 m skeleton and no excess pore pressure appears (2.4e-7 Pa, round-off;
    2026-12-20). Read as one porous mixture (n_max = 1) the same water thickens the column
    to 1.4 m and loads it: 1,177 Pa at the base."""
    from landlab_geoflow import PoreConsolidation

    out = {}
    for n_max in (0.4, 1.0):
        _, flow = periodic_layer(0.6, 0.6, n=8, dx=1.0, max_porosity=n_max,
                                 particle_spacing=0.5)  # fmt: skip
        pore = PoreConsolidation(flow.grid, flow=flow, consolidation_coefficient=1e-12)
        flow.run_one_step(0.1)
        pore.run_one_step(0.1)
        before = pore.column_height.copy()
        flow.add_material(water_volume=np.asarray(flow.water_particles.volume) / 3.0)
        flow.run_one_step(0.1)
        pore.run_one_step(0.1)
        out[n_max] = (before, pore.column_height, flow.basal_excess_pore_pressure)
    before, after, dp = out[0.4]
    np.testing.assert_allclose(before, 1.0, rtol=1e-3)
    np.testing.assert_array_equal(after, before)
    assert np.abs(dp).max() < 1e-3  # Pa (round-off of the unchanged skeleton height)
    before, after, dp = out[1.0]
    np.testing.assert_allclose(after, 1.4, rtol=1e-3)
    assert dp.min() > 100.0, dp.min()  # Pa: the mixture reading loads the column
