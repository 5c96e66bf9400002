"""Measured dam break against an isolated obstacle (Soares-Frazao & Zech 2007), 30 s.

Slow (about 1.5 min on 2 cores at dx = 0.1 m): run with ``pytest -m slow``.
Data: tests/data/soares_frazao_2007_gauges_h.txt (credit: S. Soares-Frazao and Y. Zech,
J. Hydraul. Res. 45(sup1):27-36, 2007; free of use with acknowledgement).
"""

from pathlib import Path

import numpy as np
import pytest

from landlab_geoflow import SPHTwoPhaseFlow
from landlab_geoflow.cases.ucl_obstacle import UCL_GAUGES, load_gauges, ucl_obstacle_grid

DATA = Path(__file__).resolve().parent / "data" / "soares_frazao_2007_gauges_h.txt"
NAMES = ["G1", "G2", "G3", "G4", "G5"]


@pytest.fixture(scope="module")
def ucl_run():
    grid = ucl_obstacle_grid(dx=0.1)
    flow = SPHTwoPhaseFlow(grid, manning_n=0.01)
    gx = np.array([UCL_GAUGES[n][0] for n in NAMES])
    gy = np.array([UCL_GAUGES[n][1] for n in NAMES])
    ts, hs = [0.0], [flow.sample(gx, gy, "water")[0]]
    v0 = flow.water_volume
    while flow.elapsed_time < 30.0 - 1e-9:
        flow.run_one_step(0.1)
        ts.append(flow.elapsed_time)
        hs.append(flow.sample(gx, gy, "water")[0])
    assert flow.water_volume + flow.outflow_water_volume == pytest.approx(v0, rel=1e-12)
    tm, meas = load_gauges(DATA)
    return np.array(ts), np.array(hs), tm, meas


def _arrival(t, h):
    i = np.flatnonzero(h > h[0] + 0.02)
    return t[i[0]] if i.size else np.nan


@pytest.mark.slow
def test_ucl_gauge_mean_absolute_error(ucl_run, capsys):
    ts, hs, tm, meas = ucl_run
    for k, name in enumerate(NAMES):
        m = np.interp(ts, tm, meas[name])
        mae = float(np.mean(np.abs(hs[:, k] - m)))
        with capsys.disabled():
            print(f"\n{name}: MAE {mae:.4f} m, arrival {_arrival(ts, hs[:, k]):.2f} s"
                  f" (measured {_arrival(ts, m):.2f} s)")  # fmt: skip
        assert mae < 0.03


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="simulated fronts 0.6-0.9 s after the measured ones, the"
                   " same at dx 0.05 and 0.1 m; the measured arrivals precede even the 1-D Stoker"
                   " bore (docs/flow.md)")  # fmt: skip
def test_ucl_arrival_times(ucl_run):
    ts, hs, tm, meas = ucl_run
    for k, name in enumerate(NAMES):
        m = np.interp(ts, tm, meas[name])
        assert abs(_arrival(ts, hs[:, k]) - _arrival(ts, m)) <= 0.5
