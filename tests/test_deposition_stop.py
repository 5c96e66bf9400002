"""The deposition stop waits for each phase (driver.CoupledLoop; issue 18, item 4).

A skeleton launched at 5 m/s and stopped by friction within a second, under free water
that runs on at Manning's speed: the water's kinetic energy is under 1 % of the
mixture's peak (the solid's launch dominates it) but not of its own, so the run must
not stop; with the same water locked in the pores everything comes to rest and the run
stops on deposition.
"""

import numpy as np
from flow_cases import periodic_layer

from landlab_geoflow.driver import phase_kinetic_energies, run_coupled


def _launched_skeleton(max_porosity):
    """The held skeleton of test_free_water (35 deg friction on a 3 deg plane, 0.6 m solid
    under 0.6 m water, n_max = 0.4: 0.2 m free), both phases launched at 5 m/s."""
    _, flow = periodic_layer(0.6, 0.6, n=8, dx=1.0, bed_slope_angle=3.0,
                             basal_friction_angle=35.0, manning_n=0.05,
                             terminal_velocity=0.015, max_porosity=max_porosity,
                             particle_spacing=0.5)  # fmt: skip
    for phase in ("solid", "water"):
        flow.set_particle_velocity(phase, 5.0, 0.0)
    return flow


def _run(flow):
    return run_coupled(flow, end_time=12.0, kinetic_energy_fraction=0.01, quiet_duration=2.0,
                       progress=False)  # fmt: skip


def test_the_stop_waits_for_free_water_that_runs_on():
    flow = _launched_skeleton(0.4)
    rec = _run(flow)
    h = rec.history
    assert rec.stop_reason == "end_time"
    assert np.all(flow.solid_particles.vx == 0.0)
    e_s, e_w = phase_kinetic_energies(flow)
    assert e_s == 0.0
    # the water still runs (about 0.5 m/s mean) with a few per cent of its own peak energy
    # but under the 1 % of the mixture's peak that the rule is given
    assert float(flow.water_particles.vx.mean()) > 0.4
    assert e_w < 0.01 * h["kinetic_energy"].max()
    assert e_w > 0.01 * h["water_kinetic_energy"].max()
    np.testing.assert_allclose(h["kinetic_energy"],
                               h["solid_kinetic_energy"] + h["water_kinetic_energy"])  # fmt: skip


def test_the_stop_fires_once_both_phases_rest():
    flow = _launched_skeleton(1.0)  # no free water: the water is held with its skeleton
    rec = _run(flow)
    assert rec.stop_reason == "deposition"
    assert rec.end_time < 12.0
    assert float(np.abs(flow.water_particles.vx).max()) < 1e-2
