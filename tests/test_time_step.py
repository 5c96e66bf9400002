"""The stable time step per particle, the particle that sets it, and the step taken."""

import math

import numpy as np
import pytest
from flow_cases import G, periodic_layer, ritter_strip


def test_at_rest_every_particle_steps_at_its_wave_speed():
    """A uniform layer at rest on a periodic grid: no compression and no speed, so every
    particle's step is cfl l / sqrt(g h), h = 0.6 + 0.4 m in both phases (the SPH sums on
    the lattice give h to 2e-4)."""
    grid, flow = periodic_layer(0.6, 0.4, cfl=0.3)
    d = flow.particle_time_steps()
    assert sorted(d) == ["solid", "water"]
    for key, p in (("solid", flow.solid_particles), ("water", flow.water_particles)):
        ell = p.smoothing_length
        wave = d[key]["wave_speed"]
        np.testing.assert_allclose(wave, math.sqrt(G * 1.0), rtol=2e-4)
        np.testing.assert_allclose(d[key]["dt"], 0.3 * ell / wave, rtol=1e-12)
        assert np.all(d[key]["speed"] == 0.0)
    assert flow.calc_time_step() == min(float(d[k]["dt"].min()) for k in d)


def test_a_fast_particle_sets_the_bed_cell_term():
    """One water particle at 40 m/s on a flat bed of 1 m cells: its step is cfl dx / |V|
    = 0.0075 s, shorter than every SPH term, and the limiter names it. Its SPH term holds
    its approach to the neighbour straight ahead, 40 m/s, read from the stage that the
    new velocity makes stale."""
    grid, flow = periodic_layer(0.6, 0.4, cfl=0.3)
    vx = np.zeros(flow.water_particles.size)
    vx[5] = 40.0
    flow.set_particle_velocity("water", vx, np.zeros_like(vx))
    d = flow.particle_time_steps()["water"]
    assert d["dt_terrain"][5] == pytest.approx(0.3 * 1.0 / 40.0, rel=1e-9)
    ell = flow.water_particles.smoothing_length[5]
    assert d["dt_sph"][5] == pytest.approx(0.3 * ell / (d["wave_speed"][5] + 40.0), rel=1e-9)
    lim = flow.time_step_limiter()
    assert (lim["phase"], lim["index"], lim["term"]) == ("water", 5, "terrain")
    assert lim["dt"] == float(d["dt"][5]) == flow.calc_time_step()
    assert np.all(np.delete(d["dt"], 5) > lim["dt"])


def test_in_a_dam_break_the_step_taken_is_the_smallest_particle_step():
    """Mid-run (compression and speeds non-zero): the limiter's particle has the smallest
    step of all, its SPH term recomputed from the stage, and run_one_step with
    calc_time_step advances the clock by exactly that step."""
    grid, flow = ritter_strip(0.5, two_phase=True, terminal_velocity=5e-3)
    for _ in range(20):
        flow.run_one_step(flow.calc_time_step())
    d = flow.particle_time_steps()
    lim = flow.time_step_limiter()
    key, i = lim["phase"], lim["index"]
    assert lim["dt"] == min(float(d[k]["dt"].min()) for k in d) == float(d[key]["dt"][i])
    c = flow.current_stage.phase(key[0])
    assert c.umax[i] > 0.0 and lim["compression_speed"] == c.umax[i]
    dt_sph = 0.3 * c.ell[i] / (math.sqrt(c.g_n[i] * c.h[i]) + c.umax[i])
    assert d[key]["dt_sph"][i] == pytest.approx(dt_sph, rel=1e-9)
    assert lim["term"] == ("sph" if d[key]["dt_sph"][i] <= d[key]["dt_terrain"][i] else "terrain")
    assert lim["dt"] < flow.parameters.max_time_step
    t0 = flow.elapsed_time
    flow.run_one_step(flow.calc_time_step())
    assert flow.elapsed_time - t0 == pytest.approx(lim["dt"], rel=1e-12)
