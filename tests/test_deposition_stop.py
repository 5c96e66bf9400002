"""The deposition stop waits for each phase (driver.CoupledLoop; issue 18, item 4).

A skeleton launched at 5 m/s and stopped by friction within a second, under free water
that runs on at Manning's speed: the water's kinetic energy is under 0.5 % of the
mixture's peak (the solid's launch dominates it: 0.32 %) but not of its own (1.1 %), so
the run must not stop; with the same water locked in the pores everything comes to rest and the run
stops on deposition.
"""

import numpy as np
from flow_cases import periodic_layer

from landlab_geoflow.driver import phase_kinetic_energies, run_coupled

FRACTION = 0.005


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
    return run_coupled(flow, end_time=12.0, kinetic_energy_fraction=FRACTION, quiet_duration=2.0,
                       progress=False)  # fmt: skip


def test_the_stop_waits_for_free_water_that_runs_on():
    flow = _launched_skeleton(0.4)
    rec = _run(flow)
    h = rec.history
    assert rec.stop_reason == "end_time"
    assert np.all(flow.solid_particles.vx == 0.0)
    e_s, e_w = phase_kinetic_energies(flow)
    assert e_s == 0.0
    # the water still runs (about 0.52 m/s mean): over the last 4 s its energy stays above
    # the fraction of its own peak, and the mixture's stays under the fraction of its peak
    # (a rule on the sum would have stopped the run)
    assert float(flow.water_particles.vx.mean()) > 0.45
    last = h["time"] >= 8.0
    assert np.all(h["water_kinetic_energy"][last] > FRACTION * h["water_kinetic_energy"].max())
    assert np.all(h["kinetic_energy"][last] < FRACTION * h["kinetic_energy"].max())
    np.testing.assert_allclose(h["kinetic_energy"],
                               h["solid_kinetic_energy"] + h["water_kinetic_energy"])  # fmt: skip


def test_the_stop_fires_once_both_phases_rest():
    flow = _launched_skeleton(1.0)  # no free water: the water is held with its skeleton
    rec = _run(flow)
    assert rec.stop_reason == "deposition"
    assert rec.end_time < 12.0
    assert float(np.abs(flow.water_particles.vx).max()) < 1e-2
