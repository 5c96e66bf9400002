"""SPHTwoPhaseFlow parameters as validated properties, changed between steps."""

import math

import numpy as np
import pytest
from flow_cases import G, periodic_layer


def _coulomb_acceleration(theta, phi):
    th, ph = math.radians(theta), math.radians(phi)
    return G * (math.sin(th) - math.tan(ph) * math.cos(th))


def test_friction_angle_changed_between_steps_takes_effect_at_once():
    """A dry block on a 20 deg plane is held by 30 deg of friction; at 10 deg it slides with
    the exact Coulomb acceleration g (sin 20 - tan 10 cos 20) = 1.7298 m/s2."""
    grid, flow = periodic_layer(1.0, 0.0, bed_slope_angle=20.0, basal_friction_angle=30.0)
    flow.run_one_step(1.0)
    assert np.max(np.abs(flow.solid_particles.vx)) == 0.0
    flow.basal_friction_angle = 10.0
    assert flow.basal_friction_angle == 10.0 and flow.parameters.basal_friction_angle == 10.0
    flow.run_one_step(2.0)
    a = _coulomb_acceleration(20.0, 10.0)
    assert a == pytest.approx(1.7298, abs=1e-4)
    np.testing.assert_allclose(flow.solid_particles.vx, 2.0 * a, rtol=1e-6)


@pytest.mark.parametrize(
    "name, bad",
    [("basal_friction_angle", 90.0), ("manning_n", -0.1), ("cfl", 1.5), ("terminal_velocity", 0)],
)
def test_bad_values_are_refused_and_nothing_changes(name, bad):
    grid, flow = periodic_layer(0.6, 0.4)
    before = getattr(flow, name)
    with pytest.raises(ValueError, match=name):
        setattr(flow, name, bad)
    assert getattr(flow, name) == before


def test_cfl_scales_the_time_step():
    grid, flow = periodic_layer(0.6, 0.4, cfl=0.3)
    dt = flow.calc_time_step()
    flow.cfl = 0.15
    assert flow.calc_time_step() == pytest.approx(0.5 * dt, rel=1e-12)


def test_manning_changed_between_steps_sets_the_new_terminal_speed():
    """Water 1 m deep on a 1 % slope accelerates toward Manning's v = h^(2/3) S^(1/2) / n
    = 6.667 m/s at n = 0.015 (4.717 m/s at 60 s); with n doubled then it slows to the new
    terminal speed 3.333 m/s (the step's semi-implicit Manning gives 0.15 % less: 3.328)."""
    slope = math.degrees(math.asin(0.01))
    grid, flow = periodic_layer(0.0, 1.0, bed_slope_angle=slope, manning_n=0.015)
    flow.run_one_step(60.0)
    assert float(flow.water_particles.vx[0]) > 4.7
    flow.manning_n = 0.03
    flow.run_one_step(240.0)
    np.testing.assert_allclose(flow.water_particles.vx, 0.1 / 0.03, rtol=2e-3)
