"""Measured dam break against an isolated obstacle (Soares-Frazao & Zech 2007), 30 s.

Slow (about 1.5 min on 2 cores at dx = 0.1 m): run with ``pytest -m slow``. The SPH
gauges are also compared with an independent finite-volume solution of the same
shallow-water problem on the same geometry (``swe_finite_volume.py``, dx = 0.05 m).
Data: tests/data/soares_frazao_2007_gauges_h.txt (credit: S. Soares-Frazao and Y. Zech,
J. Hydraul. Res. 45(sup1):27-36, 2007; free of use with acknowledgement).
"""

from pathlib import Path

import numpy as np
import pytest
from landlab import NodeStatus
from swe_finite_volume import ShallowWaterFV, sample_bilinear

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


@pytest.fixture(scope="module")
def fv_run():
    """Finite-volume reference (dx = 0.05 m, Manning 0.01) over the first 5 s."""
    dx = 0.05
    grid = ucl_obstacle_grid(dx=dx)
    shape = grid.shape
    fv = ShallowWaterFV(
        grid.at_node["topographic__elevation"].reshape(shape),
        grid.at_node["debris_flow__release_water_thickness"].reshape(shape),
        (grid.status_at_node == NodeStatus.CLOSED).reshape(shape),
        (grid.status_at_node == NodeStatus.FIXED_VALUE).reshape(shape),
        dx,
        manning_n=0.01,
    )
    gx = np.array([UCL_GAUGES[n][0] for n in NAMES])
    gy = np.array([UCL_GAUGES[n][1] for n in NAMES])
    x0, y0 = grid.x_of_node[0], grid.y_of_node[0]
    ts, hs = [0.0], [sample_bilinear(fv.h, x0, y0, dx, gx, gy)]
    while fv.time < 5.0 - 1e-9:
        fv.run_until(fv.time + 0.1)
        ts.append(fv.time)
        hs.append(sample_bilinear(fv.h, x0, y0, dx, gx, gy))
    return np.array(ts), np.array(hs)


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
def test_ucl_agrees_with_finite_volume_solution(ucl_run, fv_run, capsys):
    """Same equations, different discretisation: fronts within 0.2 s, depths over 0-5 s."""
    ts, hs, _, _ = ucl_run
    tf, hf = fv_run
    early = ts <= tf[-1] + 1e-9
    for k, name in enumerate(NAMES):
        a_sph, a_fv = _arrival(ts, hs[:, k]), _arrival(tf, hf[:, k])
        diff = float(np.mean(np.abs(hs[early, k] - np.interp(ts[early], tf, hf[:, k]))))
        with capsys.disabled():
            msg = f"arrival SPH {a_sph:.2f} s, FV {a_fv:.2f} s; |SPH - FV| 0-5 s {diff:.4f} m"
            print(f"\n{name}: {msg}")
        assert abs(a_sph - a_fv) <= 0.2
        assert diff < 0.015


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="blocked by the data: simulated fronts 0.6-0.9 s after the"
                   " measured ones; an independent finite-volume solution (converged to 0.05 s at"
                   " dx 0.025 m) and SWALS arrive as late; the measured arrivals precede even the"
                   " frictionless 1-D Stoker bore (docs/flow.md)")  # fmt: skip
def test_ucl_arrival_times(ucl_run):
    ts, hs, tm, meas = ucl_run
    for k, name in enumerate(NAMES):
        m = np.interp(ts, tm, meas[name])
        assert abs(_arrival(ts, hs[:, k]) - _arrival(ts, m)) <= 0.5
