"""The Popocatepetl 2001 lahar on the synthetic Huiloac gorge (model-spec V10; issue 7).

The default suite runs a reduced version (40 m particles, the first ten minutes of the lahar);
the full runs (20 m particles, 30 min; the case's default is the paper's 5 m) are marked slow.
"""

import numpy as np
import pytest

from landlab_geoflow.cases import CaseResult, popocatepetl
from landlab_geoflow.cases.popocatepetl import fronts, popocatepetl_config

SHORT = {
    "numerics.particle_spacing": "40 m",
    "run.end_time": "600 s",
    "run.output_times": ["0 s", "25 s", "600 s"],
    "run.stop": "end_time",
}
FULL = {
    "numerics.particle_spacing": "20 m",
    "run.stop": "end_time",
    "run.end_time": "1800 s",
    "run.output_times": ["0 s", "25 s", "500 s", "1000 s", "1500 s", "1800 s"],
}
# How far the runout moves when only the time-step sequence changes: cfl 0.28 / 0.30 / 0.32 gave
# 11,411 / 11,411 / 11,455 m at V_T = 15 mm/s and 11,505 / 11,509 / 11,484 m at 150 mm/s (20 m
# particles, deposition stop, 2026-12-18): a change within this margin is not a trend.
RUNOUT_NOISE_M = 120.0


def test_config_carries_the_papers_data():
    cfg = popocatepetl_config()
    assert cfg.get("material.solid_density") == 2400.0
    assert cfg.get("material.water_density") == 1000.0
    assert cfg.get("material.basal_friction_angle") == 11.0
    assert cfg.get("material.manning_n") == 0.015
    assert cfg.get("material.terminal_velocity") == pytest.approx(15e-3)
    assert cfg.get("material.oedometric_modulus") == 1e7
    assert cfg.get("material.turbulence_coefficient") is None
    assert cfg.get("release.solid_volume") + cfg.get("release.water_volume") == 160_000.0
    assert cfg.get("release.water_volume") == 68_000.0


@pytest.fixture(scope="module")
def short_run():
    return popocatepetl(SHORT)


def test_short_run_bookkeeping(short_run):
    assert isinstance(short_run, CaseResult)
    f = short_run.components["flow"]
    released = {"solid": 92_000.0, "water": 68_000.0}
    for phase, v in released.items():
        total = getattr(f, f"{phase}_volume") + getattr(f, f"outflow_{phase}_volume")
        assert total == pytest.approx(v, rel=1e-12)
    # The runout against the converged one: 11,444 m at the paper's 5 m particles, within 1 %
    # from 20 m on, 10,982 m (-4 %) at 30 m (docs/cases.md). These 40 m particles are coarser
    # still (measured 10,180 m, -11 %, 2026-12-18): at most 15 % short of the converged
    # runout, never beyond it by more than the time-step noise.
    converged = 11_444.0
    assert 0.85 * converged <= short_run.summary["runout_m"] <= converged + RUNOUT_NOISE_M


def test_short_run_peclet_number_in_the_flow_body(short_run):
    """Pe = h V_T / c_v at 25 s in [3e-3, 5e-2] in the flow body (model-spec V10)."""
    snap = short_run.snapshots.sel(time=25.0)
    pe = snap["debris_flow__peclet_number"].values
    h = snap["debris_flow__depth"].values
    body = (h > 0.5 * np.nanmax(h)) & np.isfinite(pe) & (pe > 0)
    assert body.sum() >= 10
    assert 3e-3 <= float(np.median(pe[body])) <= 5e-2


@pytest.fixture(scope="module")
def full_run():
    return popocatepetl(FULL)


@pytest.mark.slow
def test_full_run_volumes_and_peclet(full_run):
    f = full_run.components["flow"]
    assert f.solid_volume + f.outflow_solid_volume == pytest.approx(92_000.0, rel=1e-12)
    assert f.water_volume + f.outflow_water_volume == pytest.approx(68_000.0, rel=1e-12)


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="measured 11.29 / 11.37 / 11.34 km at 20 / 10 / 5 m particles (deposition stop,"
    " 2026-12-18)",
)
def test_full_run_runout_14_km(full_run):
    assert 12_600.0 <= full_run.summary["runout_m"] <= 15_400.0


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="with V_T = 15 mm/s (k ~ 1e-3 m/s) the seepage is ~1e-4 m/s: the phases do not"
    " separate in 1500 s; the water front does not lead and the front porosity stays ~0.41",
)
def test_full_run_water_front_leads_and_front_is_water(full_run):
    fr = {round(f["time_s"]): f for f in fronts(full_run)}
    for t in (500, 1000, 1500):
        if t in fr:
            assert fr[t]["water_front_m"] > fr[t]["solid_front_m"]
    assert fr[1500]["front_porosity"] > 0.9


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="measured: runout 11,411 m at V_T = 15 mm/s, 11,509 m at 150 mm/s and 11,603 m at 1500"
    " mm/s (20 m, deposition stop, 2026-12-18): it grows with V_T; the solid front is set by the"
    " 11 deg friction on the synthetic gorge and the phases barely separate either way",
)
def test_full_run_runout_decreases_with_terminal_velocity(full_run):
    faster = popocatepetl(dict(FULL, **{"material.terminal_velocity": "150 mm/s"}))
    assert faster.summary["runout_m"] < full_run.summary["runout_m"] - RUNOUT_NOISE_M
