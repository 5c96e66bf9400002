"""The Popocatepetl 2001 lahar on the synthetic Huiloac gorge (model-spec V10; issue 7).

The default suite runs a reduced version (coarse particles, the first minutes); the full
run to deposition is marked slow.
"""

import math

import numpy as np
import pytest

from landlab_geoflow.cases import CaseResult, popocatepetl
from landlab_geoflow.cases.popocatepetl import popocatepetl_config


def test_config_carries_the_papers_data():
    cfg = popocatepetl_config()
    assert cfg.get("material.solid_density") == 2400.0
    assert cfg.get("material.water_density") == 1000.0
    assert cfg.get("material.basal_friction_angle") == 11.0
    assert cfg.get("material.manning_n") == 0.015
    assert cfg.get("material.terminal_velocity") == pytest.approx(15e-3)
    assert cfg.get("material.oedometric_modulus") == 1e7
    assert cfg.get("release.solid_volume") + cfg.get("release.water_volume") == 160_000.0
    assert cfg.get("release.water_volume") == 68_000.0


@pytest.fixture(scope="module")
def short_run():
    return popocatepetl(
        {
            "numerics.particle_spacing": "30 m",
            "run.end_time": "120 s",
            "run.output_times": ["0 s", "25 s", "120 s"],
            "run.stop": "end_time",
        }
    )


def test_short_run_bookkeeping(short_run):
    assert isinstance(short_run, CaseResult)
    f = short_run.components["flow"]
    s = short_run.summary
    assert s["runout_m"] > 0.0
    for phase in ("solid", "water"):
        v0 = getattr(f, f"{phase}_volume") + getattr(f, f"outflow_{phase}_volume")
        assert v0 == pytest.approx({"solid": 92_000.0, "water": 68_000.0}[phase], rel=1e-12)


def test_short_run_peclet_number_in_the_flow_body(short_run):
    """Pe = h V_T / c_v at 25 s in [3e-3, 5e-2] in the flow body (model-spec V10)."""
    snap = short_run.snapshots.sel(time=25.0)
    pe = snap["debris_flow__peclet_number"].values
    h = snap["debris_flow__depth"].values
    body = (h > 0.5 * np.nanmax(h)) & np.isfinite(pe) & (pe > 0)
    assert body.sum() > 10
    med = float(np.median(pe[body]))
    assert 3e-3 <= med <= 5e-2


@pytest.mark.slow
def test_full_run_v10():
    r = popocatepetl()
    s = r.summary
    assert 0.9 * 14_000 <= s["runout_m"] <= 1.1 * 14_000
    assert math.isfinite(s["runout_m"])
