"""The Trondheim screen flume (model-spec V9; paper section 3.2) as a reusable case."""

import math

import numpy as np
import pytest

from landlab_geoflow.cases import CaseResult
from landlab_geoflow.cases.trondheim import trondheim_flume


@pytest.fixture(scope="module")
def low():
    return trondheim_flume("low")


@pytest.fixture(scope="module")
def high():
    return trondheim_flume("high")


@pytest.fixture(scope="module")
def no_screen():
    return trondheim_flume("low", screen=False)


def test_result_and_grid(low):
    assert isinstance(low, CaseResult)
    assert "drainage_screen__mask" in low.grid.at_node
    # the screen: 1.0 m along the 17 deg bed from 4.4 m (the case's choice), i.e. 0.956 m in
    # plan, 38.2 cells of 2.5 cm, across the whole 0.3 m channel floor (13 node rows)
    g = low.grid
    mask = g.at_node["drainage_screen__mask"].reshape(g.shape) == 1
    cols, rows = np.flatnonzero(mask.any(axis=0)), np.flatnonzero(mask.any(axis=1))
    assert abs(cols.size - math.cos(math.radians(17.0)) / g.dx) <= 1.0
    assert rows.size == round(0.3 / g.dy) + 1
    s = g.at_node["flume__bed_distance"].reshape(g.shape)[mask]
    assert s.min() >= 4.4 and s.max() <= 5.4
    assert low.gauges.flow_height.dims == ("time", "gauge")
    assert float(low.snapshots.time[-1]) == 10.0


def test_deposit_on_screen(low):
    assert 0.05 <= low.summary["screen_deposit_m"] <= 0.09  # 7 +/- 2 cm


@pytest.mark.xfail(
    strict=True,
    reason="the paper reports a ~2 cm maximum deposit in the deposition area (section 3.2, "
    "Figure 7); we get 4.0 cm (drained 0.64 L, cfl 0.3, measured 2026-12-21; 3.5 cm with "
    "the isotropic law, 3.6 cm at cfl 0.15, 3.1 / 2.8 cm at phi 26.8 / 27.0 deg, docs/cases.md)",
)
def test_deposit_in_deposition_area(low):
    # 2 +/- 1 cm: the paper's ~2 cm with the same +/- 1 cm reading of a figure as the screen's
    # 7 +/- 2 cm above; a mass that stops short of the deposition area (0 cm) fails too
    assert 0.01 <= low.summary["deposition_area_max_m"] <= 0.03


def test_front_arrives_in_gauge_order(low):
    a = low.summary["arrival_time_s"]
    assert all(math.isfinite(a[k]) for k in ("fh-1", "fh-2", "fh-4"))
    assert a["fh-1"] < a["fh-2"] < a["fh-4"]


def test_high_permeability_traps_the_solid(high, low):
    assert high.summary["trapped_solid_fraction"] >= 0.90
    # the more permeable soil desaturates and stops sooner (paper section 3.2, Figure 9)
    assert high.summary["trapped_solid_fraction"] > low.summary["trapped_solid_fraction"]


def test_without_screen_the_mass_runs_farther(no_screen, low):
    assert (no_screen.summary["deposition_area_solid_volume_m3"]
            > low.summary["deposition_area_solid_volume_m3"])  # fmt: skip
    assert no_screen.summary["runout_m"] > low.summary["runout_m"]


def test_volume_bookkeeping(low, high, no_screen):
    for r in (low, high, no_screen):
        s = r.summary
        f = r.components["flow"]
        vs0 = f.solid_volume + f.outflow_solid_volume
        assert abs(s["solid_volume_balance"]) <= 1e-10 * vs0
        assert abs(s["water_volume_balance"]) <= 1e-10 * 0.010
    # drained water: the low-permeability run 0.64 L at cfl 0.3 (2026-12-21) and, with the
    # isotropic law, at 0.15 too (docs/cases.md, 2026-12-18): the band 0.5-0.8 L allows +/- 25 %
    assert 0.5e-3 <= low.summary["drained_water_volume_m3"] <= 0.8e-3
    # the more permeable soil desaturates faster (paper section 3.2): most of its 10 L drains
    # (8.7 L, docs/cases.md), and at least five times what the low-permeability run drains
    # (V_T and so k are 25 times larger)
    assert high.summary["drained_water_volume_m3"] <= 0.010
    assert high.summary["drained_water_volume_m3"] >= 5.0 * low.summary["drained_water_volume_m3"]
    assert no_screen.summary["drained_water_volume_m3"] == 0.0
    screen = low.components["DrainageScreen"]
    g = low.grid
    node_total = g.at_node["drainage_screen__drained_water_depth"].sum() * g.dx * g.dy
    assert node_total == pytest.approx(screen.drained_water_volume, rel=1e-10)


def test_zero_total_basal_pore_pressure_over_the_screen(low):
    f = low.components["flow"]
    pore = low.components["PoreConsolidation"]
    on = pore.drained_base
    assert on.any()
    st = f.solid_state
    hyd = f.water_density * st["g_n"] * st["alpha"] * st["h"]
    total = hyd + pore.basal_excess
    assert np.all(np.abs(total[on]) <= 1e-9 * np.maximum(hyd[on], 1.0))
    # friction acts on the full total stress there
    sig_eff = st["rho_prime"] * st["g_n"] * st["h"] - pore.basal_excess
    sig = st["rho_bar"] * st["g_n"] * st["h"]
    assert np.allclose(sig_eff[on], sig[on], rtol=1e-9, atol=1e-9)
