"""Drag and basal resistance: model-spec V5 and V6 (0-D, uniform periodic layers)."""

import math

import numpy as np
import pytest
from flow_cases import G, periodic_layer

from landlab_geoflow.kernels.interaction import drag_coefficient_point, local_step

RHO_S, RHO_W = 2400.0, 1000.0


def _exact_decay(t, lam, ms, mw, u0=1.0):
    V = mw * u0 / (ms + mw)
    u = u0 * math.exp(-lam * t)
    return V - mw / (ms + mw) * u, V + ms / (ms + mw) * u


@pytest.mark.parametrize("lam_dt", [0.01, 0.1, 1.0, 10.0, 100.0])
def test_v6_exponential_integrator_exact_any_step(lam_dt):
    hs, hw, n = 5.8, 4.2, 0.42
    ms, mw = RHO_S * hs, RHO_W * hw
    c = drag_coefficient_point(n, hw, RHO_S, RHO_W, G, 5.0, 1.0)
    lam = c * (ms + mw) / (ms * mw)
    assert lam == pytest.approx(4.9377, abs=1e-4)
    dt = lam_dt / lam
    vs, vw = 0.0, 1.0
    for _ in range(3):
        out = local_step(ms, mw, c, vs, 0.0, vw, 0.0, 0, 0, 0, 0, 0.0, 0, 0, dt, 1e-12)
        vs, vw = out[0], out[2]
    es, ew = _exact_decay(3 * dt, lam, ms, mw)
    assert abs(vs - es) <= 1e-12 and abs(vw - ew) <= 1e-12
    assert ms * vs + mw * vw == pytest.approx(mw, rel=1e-14)


def test_v6_reference_values():
    ms, mw = RHO_S * 5.8, RHO_W * 4.2
    c = drag_coefficient_point(0.42, 4.2, RHO_S, RHO_W, G, 5.0, 1.0)
    for t, es, ew in ((0.1, 0.090323, 0.700644), (0.5, 0.212160, 0.296842),
                      (1.0, 0.230126, 0.237297)):  # fmt: skip
        out = local_step(ms, mw, c, 0.0, 0.0, 1.0, 0.0, 0, 0, 0, 0, 0.0, 0, 0, t, 1e-12)
        assert out[0] == pytest.approx(es, abs=1e-6) and out[2] == pytest.approx(ew, abs=1e-6)


def test_v6_explicit_rk4_would_be_unstable():
    """Why the exponential update: classic RK4 on du/dt = -lambda u blows up past 2.785."""

    def rk4_gain(z):
        return abs(1 - z + z**2 / 2 - z**3 / 6 + z**4 / 24)

    assert rk4_gain(0.1) < 1 and rk4_gain(2.7) < 1
    assert rk4_gain(2.9) > 1 and rk4_gain(10.0) > 1
    # and it is accurate to 1e-6 at lambda dt = 0.1
    assert abs(rk4_gain(0.1) - math.exp(-0.1)) < 1e-6


def _momentum(flow):
    s, w = flow.solid_particles, flow.water_particles
    return RHO_S * np.sum(s.volume * s.vx) + RHO_W * np.sum(w.volume * w.vx)


def test_v6_component_decay_and_momentum():
    # kappa = 1.3: the reference values need the kernel sums of the two (offset)
    # square lattices to be 1 within ~1e-4; at the default 1.2 the sum over a lattice
    # offset by a fraction of the spacing errs by up to 3.7e-3 (1.1e-3 at 1.3), and the
    # water speed at 0.5 s comes out 3.7e-4 high through the drag coefficient
    grid, flow = periodic_layer(
        5.8, 4.2, basal_friction_angle=0.0, terminal_velocity=5.0, smoothing_ratio=1.3
    )
    flow.set_particle_velocity("water", 1.0, 0.0)
    m0 = _momentum(flow)
    # collocated phases (first step): mixture momentum to round-off
    flow.run_one_step(flow.calc_time_step())
    assert _momentum(flow) == pytest.approx(m0, rel=1e-13)
    for t, es, ew in ((0.1, 0.090323, 0.700644), (0.5, 0.212160, 0.296842)):
        flow.run_one_step(t - flow.elapsed_time)
        s, w = flow.solid_particles, flow.water_particles
        # SPH heights of the uniform layer are within 5e-5 of 5.8 / 4.2 m
        assert np.allclose(s.vx, es, rtol=2e-4) and np.allclose(w.vx, ew, rtol=2e-4)
        # once the two lattices are offset, the per-particle drag (spec §6.3, not the
        # pairwise variant) conserves mixture momentum only to the kernel-sum error
        assert _momentum(flow) == pytest.approx(m0, rel=1e-4)


def test_v6_stiff_lahar_drag_is_stable_and_locks_phases():
    # Popocatepetl-like: n = 2/7, h = 1 m, V_T = 0.015 m/s -> lambda ~ 2.7e3 1/s
    grid, flow = periodic_layer(5.0 / 7.0, 2.0 / 7.0, basal_friction_angle=0.0,
                                terminal_velocity=0.015, max_time_step=0.05)  # fmt: skip
    flow.set_particle_velocity("water", 1.0, 0.0)
    for _ in range(10):
        flow.run_one_step(0.05)
    s, w = flow.solid_particles, flow.water_particles
    assert np.all(np.isfinite(s.vx)) and np.all(np.isfinite(w.vx))
    assert np.max(np.abs(s.vx - w.vx)) < 1e-12
    mw = RHO_W * 2.0 / 7.0
    ms = RHO_S * 5.0 / 7.0
    assert s.vx[0] == pytest.approx(mw / (ms + mw), rel=1e-3)


def test_v5_coulomb_block_on_slope():
    th, phi = 17.0, 11.0
    grid, flow = periodic_layer(1.0, 0.0, bed_slope_angle=th, basal_friction_angle=phi)
    flow.run_one_step(2.0)
    a = G * (math.sin(math.radians(th)) - math.tan(math.radians(phi)) * math.cos(math.radians(th)))
    assert a == pytest.approx(1.0446, abs=1e-4)
    np.testing.assert_allclose(flow.solid_particles.vx, 2.0 * a, rtol=1e-6)


def test_v5_coulomb_stop_exact_and_no_creep():
    grid, flow = periodic_layer(1.0, 0.0, basal_friction_angle=20.0, max_time_step=0.01)
    flow.set_particle_velocity("solid", 5.0, 0.0)
    x0 = flow.solid_particles.x.copy()
    t_stop = None
    while flow.elapsed_time < 1.6 - 1e-12:
        flow.run_one_step(0.01)
        if t_stop is None and np.all(flow.solid_particles.vx == 0.0):
            t_stop = flow.elapsed_time
    s = flow.solid_particles
    d = s.x[np.argsort(s.ids)] - x0  # particles may be re-ordered: match them by id
    d -= 8.0 * np.round(d / 8.0 - 0.5)  # periodic domain of 8 m; distance 3.501 m
    assert np.allclose(d, 3.501, rtol=5e-3)
    assert t_stop == pytest.approx(1.400, abs=0.011)
    s = flow.solid_particles
    x_stop = s.x[np.argsort(s.ids)].copy()
    flow.run_one_step(5.0)
    s = flow.solid_particles
    assert np.all(s.vx == 0.0) and np.all(s.x[np.argsort(s.ids)] == x_stop)


def test_v5_voellmy_tanh():
    mu = 0.2
    grid, flow = periodic_layer(2.0, 0.0, bed_slope_angle=30.0,
                                basal_friction_angle=math.degrees(math.atan(mu)),
                                turbulence_coefficient=500.0)  # fmt: skip
    flow.run_one_step(5.0)
    assert flow.solid_particles.vx[0] == pytest.approx(12.8307, rel=1e-3)


def test_v5_manning_terminal_velocity():
    grid, flow = periodic_layer(0.0, 1.0, bed_slope_angle=math.degrees(math.asin(0.01)),
                                manning_n=0.015)  # fmt: skip
    flow.run_one_step(60.0)
    assert flow.water_particles.vx[0] == pytest.approx(4.7191, rel=1e-3)


def test_v5_pore_pressure_reduces_friction():
    th, phi = 20.0, 30.0
    grid, flow = periodic_layer(0.58, 0.42, bed_slope_angle=th, basal_friction_angle=phi,
                                terminal_velocity=1e-6)  # fmt: skip
    st = flow.solid_state
    gn = G * math.cos(math.radians(th))
    h, rhob, rhop = st["h"][0], st["rho_bar"][0], st["rho_prime"][0]
    for ratio in (0.0, 0.5, 1.0):
        g2, f2 = periodic_layer(0.58, 0.42, bed_slope_angle=th, basal_friction_angle=phi,
                                terminal_velocity=1e-6)  # fmt: skip
        dpb = ratio * rhop * gn * h
        n = f2.solid_particles.size
        f2.set_pore_pressure(np.full(n, dpb), np.zeros(n))
        f2.run_one_step(1.0)
        a = G * math.sin(math.radians(th)) - math.tan(math.radians(phi)) * (rhop * gn * h - dpb) / (
            rhob * h
        )
        if a <= 0:
            assert np.all(f2.solid_particles.vx == 0.0)
        else:
            assert f2.solid_particles.vx[0] == pytest.approx(a, rel=1e-3)
    # the densities in a: rho_bar = 0.58 * 2400 + 0.42 * 1000 = 1812, rho' = rho_bar - rho_w
    assert (rhob, rhop) == pytest.approx((1812.0, 812.0), rel=1e-12)


def test_v5_darcy_seepage_through_held_skeleton():
    grid, flow = periodic_layer(0.58, 0.42, bed_slope_angle=10.0, basal_friction_angle=30.0,
                                terminal_velocity=0.01)  # fmt: skip
    flow.run_one_step(2.0)
    assert np.all(flow.solid_particles.vx == 0.0)
    np.testing.assert_allclose(flow.water_particles.vx, 8.982e-4, rtol=5e-3)


def _locked_slope_offset(t_end, cfl):
    """Water centroid minus solid centroid (m) of a locked mixture sliding down a Manning
    slope: 1-D periodic strip at 8 deg, friction 4 deg, Manning 0.05, V_T = 1e-3 m/s
    (lambda ~ 1e4 1/s), 1.2 m solid + 0.8 m water over 40 m, particles at 0.5 m."""
    from flow_cases import mixture_strip

    period = 200.0
    flow = mixture_strip(period, True, 4.0, cfl=cfl)
    flow.run_one_step(t_end)
    s, w = flow.solid_particles, flow.water_particles
    ref = s.x[0]

    def centroid(p):  # positions unwrapped around one particle (the strip is periodic)
        d = p.x - ref
        d -= period * np.round(d / period)
        return np.sum(p.volume * d) / p.volume.sum()

    return centroid(w) - centroid(s)


def test_manning_inside_the_drag_solve_keeps_locked_phases_together():
    """Manning's resistance of the water is part of the exact two-body solve: locked phases
    slow down together. Applied after the solve (the former splitting) the water drifted
    1.0-1.5 m from its skeleton in 40 s, differently for each step (2026-12-18); now the
    offset is 5 mm at 20 s whatever the step (cfl 0.9 against 0.3: steps 3x apart)."""
    offsets = [_locked_slope_offset(20.0, cfl) for cfl in (0.9, 0.3)]
    assert max(abs(o) for o in offsets) < 0.02, offsets
    assert abs(offsets[0] - offsets[1]) < 0.005, offsets


@pytest.mark.slow
def test_locked_phases_on_a_manning_slope_for_hundreds_of_seconds():
    """After 200 s of sliding the centroids are -5.0 / -3.7 cm apart at cfl 0.9 / 0.3
    (fresh compile, 2026-12-18): the Darcy seepage of the water through its skeleton
    (|v_w - v_s| ~ 2e-4 m/s, at most V_T = 1e-3 m/s, i.e. 20 cm in 200 s) integrated with
    the step's first-order two-phase error. The step dependence, 1.2 cm, is bounded at
    2 cm; with Manning's law applied after the drag solve the offsets were metres and
    grew with the step (+1.50 / +1.05 / +1.03 m at 40 s already)."""
    offsets = [_locked_slope_offset(200.0, cfl) for cfl in (0.9, 0.3)]
    assert max(abs(o) for o in offsets) < 0.05, offsets
    assert abs(offsets[0] - offsets[1]) < 0.02, offsets
