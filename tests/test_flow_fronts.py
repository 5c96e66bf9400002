"""Wet/dry fronts of 2-D SPH against the exact dam breaks (issue 17; docs/flow.md, Fronts).

Ritter: frictionless water, h0 = 2 m, particles at h0 / 16 = 0.125 m on 0.25 m cells, t = 1.5 s.
Mangeney: dry Coulomb material down a 30 deg plane with 20 deg friction, h0 = 2 m, particles at
h0 / 8 = 0.25 m, t = 4 s. Both on strips looped across the flow that are wide enough for the
kernel (12 m and 20 m: more than four times the largest smoothing length). Fronts are read
from the SPH interpolant (``flow.sample``) along the strip's centre line, every 5 mm.

Targets (issue 17): the 5 %-depth front within 5 % of the exact one, the dam-site depth within
3 % of 4 h0 / 9 (Ritter), L1 over the rarefaction at most 4 % (Ritter) and 6 % (Mangeney).
"""

import math
import warnings

import numpy as np
import pytest
from flow_cases import G, ritter_exact
from landlab import RasterModelGrid

from landlab_geoflow import SPHTwoPhaseFlow

H0 = 2.0


def _front(x, h, level):
    """Farthest x with h >= level, interpolated linearly to the crossing."""
    idx = np.flatnonzero(h >= level)
    i = idx[-1]
    if i + 1 < x.size and h[i] > h[i + 1]:
        return float(x[i] + (h[i] - level) / (h[i] - h[i + 1]) * (x[i + 1] - x[i]))
    return float(x[i])


def _strip(nrows, x_left, x_right, res_left, dx=0.25):
    ncols = int(round((x_right - x_left) / dx))
    grid = RasterModelGrid((nrows, ncols), xy_spacing=dx, xy_of_lower_left=(x_left + dx / 2, 0.0))
    grid.set_looped_boundaries(True, False)
    grid.add_zeros("topographic__elevation", at="node")
    return grid, (grid.x_of_node > res_left) & (grid.x_of_node < 0.0)


def _measure(flow, phase, exact, window, ymid):
    x = np.arange(window[0] - 2.0, window[1] + 6.0, 0.005)
    h = flow.sample(x, np.full(x.size, ymid), phase)[0]
    he = exact(x)
    w = (x >= window[0]) & (x <= window[1])
    out = {f: (_front(x, h, f * H0), _front(x, he, f * H0)) for f in (0.01, 0.05, 0.10)}
    out["L1"] = float(np.sum(np.abs(h[w] - he[w])) / np.sum(he[w]))
    out["dam"] = float(flow.sample(np.array([0.0]), np.array([ymid]), phase)[0][0])
    return out


def ritter_2d(law, dp=0.125, width=12.0, t=1.5):
    grid, res = _strip(int(width / 0.25), -30.0, 25.0, -15.0)
    grid.add_zeros("debris_flow__release_solid_thickness", at="node")
    grid.add_field("debris_flow__release_water_thickness", np.where(res, H0, 0.0), at="node")
    flow = SPHTwoPhaseFlow(grid, basal_friction_angle=0.0, particle_spacing=dp,
                           smoothing_length_law=law)  # fmt: skip
    flow.run_one_step(t)
    c0 = math.sqrt(G * H0)
    return _measure(flow, "water", lambda x: ritter_exact(x, t, H0)[0], (-c0 * t, 2 * c0 * t),
                    0.5 * width)  # fmt: skip


def mangeney_exact(x, t, theta=30.0, delta=20.0):
    th, de = math.radians(theta), math.radians(delta)
    m0 = G * math.cos(th) * (math.tan(th) - math.tan(de))
    c0 = math.sqrt(G * math.cos(th) * H0)
    back, front = (0.5 * m0 * t - c0) * t, (0.5 * m0 * t + 2 * c0) * t
    h = np.where(x <= back, H0, 0.0)
    fan = (x > back) & (x <= front)
    return (
        np.where(fan, (2 * c0 - x / t + 0.5 * m0 * t) ** 2 / (9 * G * math.cos(th)), h),
        back,
        front,
    )


def mangeney_2d(law, dp=0.25, width=20.0, t=4.0):
    grid, res = _strip(int(width / 0.25), -85.0, 65.0, -60.0)
    grid.add_field("debris_flow__release_solid_thickness", np.where(res, H0, 0.0), at="node")
    flow = SPHTwoPhaseFlow(grid, particle_spacing=dp, bed_slope_angle=30.0,
                           basal_friction_angle=20.0, smoothing_length_law=law)  # fmt: skip
    flow.run_one_step(t)
    _, back, front = mangeney_exact(np.zeros(1), t)
    return _measure(flow, "solid", lambda x: mangeney_exact(x, t)[0], (back, front), 0.5 * width)


def _check(out, l1_max, dam=None):
    fs, fe = out[0.05]
    assert abs(fs - fe) <= 0.05 * fe, out
    assert out["L1"] <= l1_max, out
    if dam is not None:
        assert abs(out["dam"] - dam) <= 0.03 * dam, out


def test_ritter_2d_front_with_the_stretched_law():
    """Measured 2026-12-18: 5 % front 8.69 m (exact 8.83), 1 % 10.91 (11.30), 10 % 6.98 (6.99),
    L1 0.99 %, dam-site depth 0.893 m (0.889)."""
    _check(ritter_2d("stretched"), 0.04, dam=4 * H0 / 9)


def test_mangeney_2d_front_with_the_stretched_law():
    """Measured 2026-12-18: 5 % front 36.14 m (exact 36.42), 1 % 41.74 (42.53), 10 % 32.04
    (31.84), L1 0.97 %."""
    _check(mangeney_2d("stretched"), 0.06)


@pytest.mark.xfail(
    strict=True,
    reason="isotropic 2-D law: particle columns stretched along x fall out of each other's "
    "support and the thin front stalls (measured 2026-12-18: 5 % front 7.16 m against 8.83 m, "
    "L1 10.0 %, dam-site depth 0.841 m against 0.889 m); docs/flow.md, Fronts",
)
def test_ritter_2d_front_with_the_isotropic_law():
    _check(ritter_2d("isotropic"), 0.04, dam=4 * H0 / 9)


@pytest.mark.slow
def test_ritter_2d_fronts_converge_with_the_stretched_law(capsys):
    """Particles at h0 / 8, h0 / 16, h0 / 32 (measured 2026-12-18): L1 1.46, 0.99, 0.75 %;
    5 % fronts 8.94, 8.69, 8.86 m (exact 8.83); dam-site depth 0.897, 0.893, 0.891 m."""
    outs = [ritter_2d("stretched", dp=dp) for dp in (0.25, 0.125, 0.0625)]
    with capsys.disabled():
        for dp, o in zip((0.25, 0.125, 0.0625), outs, strict=True):
            fronts = ", ".join(f"{f:.0%} {o[f][0]:.2f} ({o[f][1]:.2f})" for f in (0.01, 0.05, 0.1))
            print(f"\nRitter 2-D dp {dp}: {fronts} m; L1 {o['L1']:.4f}; dam {o['dam']:.3f} m")
    l1 = [o["L1"] for o in outs]
    assert l1[0] > l1[1] > l1[2], l1
    for o in outs:
        _check(o, 0.04, dam=4 * H0 / 9)


def test_a_strip_narrower_than_four_smoothing_lengths_is_warned_about():
    """On a looped axis shorter than 4 l the nearest-image sums miss neighbours: a uniform
    2 m layer on a 0.75 m strip (l = 0.35 m) reads low; on an 8 m strip it reads 2 m."""
    grid, res = _strip(3, -5.0, 5.0, -5.0)
    grid.add_field("debris_flow__release_water_thickness", np.full(grid.number_of_nodes, H0),
                   at="node")  # fmt: skip
    with pytest.warns(RuntimeWarning, match="looped y period"):
        narrow = SPHTwoPhaseFlow(grid, particle_spacing=0.25)
    p = narrow.water_particles
    assert float(p.height[np.abs(p.x) < 3.0].max()) < 0.995 * H0  # the heights it warns of
    wide, _ = _strip(32, -5.0, 5.0, -5.0)  # 8 m
    wide.add_field("debris_flow__release_water_thickness", np.full(wide.number_of_nodes, H0),
                   at="node")  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        flow = SPHTwoPhaseFlow(wide, particle_spacing=0.25)
    p = flow.water_particles
    inner = np.abs(p.x) < 3.0  # away from the open ends in x
    assert float(p.height[inner].min()) == pytest.approx(H0, rel=1e-3)
