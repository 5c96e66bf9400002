"""Wet/dry fronts of 2-D SPH against the exact dam breaks (issue 17; docs/flow.md, Fronts).

Ritter: frictionless water, h0 = 2 m, particles at h0 / 16 = 0.125 m on 0.25 m cells, t = 1.5 s.
Mangeney: dry Coulomb material down a 30 deg plane with 20 deg friction, h0 = 2 m, particles at
h0 / 8 = 0.25 m, t = 4 s. Both on strips looped across the flow that are wide enough for the
kernel (12 m and 20 m: more than four times the largest smoothing length). Fronts are read
from the SPH interpolant (``flow.sample``) along the strip's centre line, every 5 mm.

Targets (issue 17): the 5 %-depth front within 5 % of the exact one, the dam-site depth within
3 % of 4 h0 / 9 (Ritter), L1 over the rarefaction at most 4 % (Ritter) and 6 % (Mangeney).
"""

import warnings

import numpy as np
import pytest

from landlab_geoflow import SPHTwoPhaseFlow
from landlab_geoflow.cases.fronts import (
    H0,
    front_position,
    looped_strip,
    mangeney_strip,
    ritter_exact,
    ritter_strip,
    stoker_exact,
    stoker_state,
    stoker_strip,
)


def test_front_position_interpolates_the_crossing():
    x = np.array([0.0, 1.0, 2.0, 3.0])
    assert front_position(x, np.array([2.0, 1.0, 0.0, 0.0]), 0.5) == pytest.approx(1.5)
    with pytest.raises(ValueError, match="no point"):
        front_position(x, np.zeros(4), 0.1)
    h, _ = ritter_exact(x, 1.0, H0)
    assert h[0] == pytest.approx(4 * H0 / 9)  # the dam-site depth


def test_the_fronts_figure_is_written(tmp_path):
    from landlab_geoflow.plotting import plot_fronts

    x = np.linspace(-5.0, 12.0, 500)
    he = ritter_exact(x, 1.5, H0)[0]
    h = ritter_exact(x + 0.5, 1.5, H0)[0]  # a front 0.5 m short
    rec = {f: (front_position(x, h, f * H0), front_position(x, he, f * H0)) for f in (0.05,)}
    rec["profile"] = (x, h, he)
    assert rec[0.05][1] - rec[0.05][0] == pytest.approx(0.5, abs=0.01)
    out = plot_fronts({("Ritter", "stretched"): rec}, (0.05,), H0, tmp_path / "fronts.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _check(out, l1_max, dam=None):
    out = {k: v for k, v in out.items() if k != "profile"}  # the measures, for the messages
    fs, fe = out[0.05]
    assert abs(fs - fe) <= 0.05 * fe, out
    assert out["L1"] <= l1_max, out
    if dam is not None:
        assert abs(out["dam"] - dam) <= 0.03 * dam, out


@pytest.mark.parametrize("law", ["covering", "stretched"])
def test_ritter_2d_front_with_a_law_for_fronts(law):
    """Measured at h0/16: covering (2026-12-21) 5 % front 9.03 m (exact 8.83), 1 % 10.14
    (11.30), 10 % 7.30 (6.99), L1 1.60 %, dam-site depth 0.888 m (0.889); stretched
    (2026-12-18) 8.69, 10.91, 6.98 m, L1 0.99 %, 0.893 m."""
    _check(ritter_strip(law), 0.04, dam=4 * H0 / 9)


@pytest.mark.parametrize("law", ["covering", "stretched"])
def test_mangeney_2d_front_with_a_law_for_fronts(law):
    """Measured at h0/8: covering (2026-12-21) 5 % front 36.89 m (exact 36.42), 1 % 40.00
    (42.53), 10 % 32.25 (31.84), L1 1.41 %; stretched (2026-12-18) 36.14, 41.74, 32.04 m,
    L1 0.97 %."""
    _check(mangeney_strip(law), 0.06)


@pytest.mark.slow
def test_ritter_2d_fronts_converge_with_the_covering_law(capsys):
    """Particles at h0 / 8, h0 / 16, h0 / 32 (measured 2026-12-21): L1 2.60, 1.60, 1.00 %;
    5 % fronts 8.69, 9.03, 8.93 m (exact 8.83); 1 % fronts 9.73, 10.14, 10.55 m (11.30);
    dam-site depth 0.888, 0.888, 0.887 m (0.889)."""
    outs = [ritter_strip("covering", dp=dp) for dp in (0.25, 0.125, 0.0625)]
    _report("Ritter", (0.25, 0.125, 0.0625), outs, capsys)
    l1 = [o["L1"] for o in outs]
    assert l1[0] > l1[1] > l1[2], l1
    err1 = [abs(o[0.01][0] - o[0.01][1]) for o in outs]  # the thinnest front converges
    assert err1[0] > err1[1] > err1[2], err1
    for o in outs:
        _check(o, 0.04, dam=4 * H0 / 9)


@pytest.mark.slow
@pytest.mark.parametrize("law", ["covering", "stretched"])
def test_mangeney_2d_fronts_converge_with_a_law_for_fronts(law, capsys):
    """Particles at h0 / 4, h0 / 8, h0 / 16 on strips 32, 20 and 24 m wide (more than four of
    the tips' largest smoothing lengths, up to 5 m); covering, measured 2026-12-21: L1 2.28,
    1.41, 0.88 %, 5 % fronts 35.25, 36.89, 36.87 m (exact 36.42); stretched: docs/flow.md,
    Fronts."""
    runs = ((0.5, 32.0), (0.25, 20.0), (0.125, 24.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # every strip wide enough
        outs = [mangeney_strip(law, dp=dp, width=w) for dp, w in runs]
    _report("Mangeney", [dp for dp, _ in runs], outs, capsys)
    l1 = [o["L1"] for o in outs]
    assert l1[0] > l1[1] > l1[2], l1
    err5 = [abs(o[0.05][0] - o[0.05][1]) for o in outs]
    assert err5[2] < err5[0], err5
    for o in outs:
        _check(o, 0.06)


def _report(name, dps, outs, capsys):
    with capsys.disabled():
        for dp, o in zip(dps, outs, strict=True):
            fronts = ", ".join(f"{f:.0%} {o[f][0]:.2f} ({o[f][1]:.2f})" for f in (0.01, 0.05, 0.1))
            print(f"\n{name} 2-D dp {dp}: {fronts} m; L1 {o['L1']:.4f}; dam {o['dam']:.3f} m")


@pytest.mark.xfail(
    strict=True,
    reason="isotropic 2-D law: particle columns stretched along x fall out of each other's "
    "support and the thin front stalls (measured 2026-12-18: 5 % front 7.16 m against 8.83 m, "
    "L1 10.0 %, dam-site depth 0.841 m against 0.889 m); docs/flow.md, Fronts",
)
def test_ritter_2d_front_with_the_isotropic_law():
    _check(ritter_strip("isotropic"), 0.04, dam=4 * H0 / 9)


@pytest.mark.slow
def test_ritter_2d_fronts_converge_with_the_stretched_law(capsys):
    """Particles at h0 / 8, h0 / 16, h0 / 32 (measured 2026-12-18): L1 1.46, 0.99, 0.75 %;
    5 % fronts 8.94, 8.69, 8.86 m (exact 8.83); dam-site depth 0.897, 0.893, 0.891 m."""
    outs = [ritter_strip("stretched", dp=dp) for dp in (0.25, 0.125, 0.0625)]
    _report("Ritter", (0.25, 0.125, 0.0625), outs, capsys)
    l1 = [o["L1"] for o in outs]
    assert l1[0] > l1[1] > l1[2], l1
    for o in outs:
        _check(o, 0.04, dam=4 * H0 / 9)


def test_stoker_exact_solution_is_continuous_where_it_should_be():
    hm, um, s = stoker_state(H0, 0.2)
    assert hm == pytest.approx(2 * 0.39617, abs=2e-4)  # the 1 m case scaled by 2 (Froude)
    c = (9.81 * hm) ** 0.5
    tail = um - c  # the fan ends where it meets the plateau
    h = stoker_exact(np.array([tail - 1e-9, tail + 1e-9, s - 1e-9, s + 1e-9]), 1.0, H0, 0.2)
    assert h[0] == pytest.approx(h[1], abs=1e-6) and h[1] == pytest.approx(hm)
    assert h[2] == pytest.approx(hm) and h[3] == pytest.approx(0.2)  # the shock


def _check_bore(out):
    """The 1-D row's tolerances (docs/flow.md, Results): shock and plateau within 3 %, L1
    at most 5 %."""
    for key in ("shock", "plateau"):
        computed, exact = out[key]
        assert abs(computed - exact) <= 0.03 * exact, (key, out[key], out["L1"])
    assert out["L1"] <= 0.05, out["L1"]


def test_stoker_2d_bore_with_the_covering_law():
    """Measured 2026-12-21 at h0/16: shock 6.533 m (exact 6.587), plateau 0.796 m (0.792),
    L1 1.33 %, dam-site depth 0.901 m (0.889)."""
    out = stoker_strip("covering", dp=0.125)
    _check_bore(out)
    assert abs(out["dam"] - 4 * H0 / 9) <= 0.03 * 4 * H0 / 9, out["dam"]


@pytest.mark.xfail(
    strict=True,
    reason="2-D Stoker bore with the isotropic law runs ahead: measured 2026-12-20 at h0/16, "
    "shock 6.853 m against 6.587 m (+4.0 %), plateau 0.773 m against 0.792 m, L1 4.9 %; the "
    "1-D bore is within 0.6 % (docs/flow.md, Fronts)",
)
def test_stoker_2d_bore_with_the_isotropic_law():
    _check_bore(stoker_strip("isotropic", dp=0.125))


def test_a_strip_narrower_than_four_smoothing_lengths_is_warned_about():
    """On a looped axis shorter than 4 l the nearest-image sums miss neighbours: a uniform
    2 m layer on a 0.75 m strip (l = 0.35 m) reads low; on an 8 m strip it reads 2 m."""
    grid, res = looped_strip(3, -5.0, 5.0, -5.0)
    grid.add_field("debris_flow__release_water_thickness", np.full(grid.number_of_nodes, H0),
                   at="node")  # fmt: skip
    with pytest.warns(RuntimeWarning, match="looped y period"):
        narrow = SPHTwoPhaseFlow(grid, particle_spacing=0.25)
    p = narrow.water_particles
    assert float(p.height[np.abs(p.x) < 3.0].max()) < 0.995 * H0  # the heights it warns of
    wide, _ = looped_strip(32, -5.0, 5.0, -5.0)  # 8 m
    wide.add_field("debris_flow__release_water_thickness", np.full(wide.number_of_nodes, H0),
                   at="node")  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        flow = SPHTwoPhaseFlow(wide, particle_spacing=0.25)
    p = flow.water_particles
    inner = np.abs(p.x) < 3.0  # away from the open ends in x
    assert float(p.height[inner].min()) == pytest.approx(H0, rel=1e-3)
