"""Fuzzing: random configs, random terrains and releases, corrupt DEM files.

Random config values get a one-line ConfigError (exit 2) or a valid run (exit 0, or
exit 3 with a failed run's record), never a traceback; random releases on random
smooth DEMs keep their volumes to round-off and their particles on open nodes; a
corrupt or truncated GeoTIFF or ESRI ASCII DEM gets a one-line error.
"""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from geoflow_fixtures import CONFIG, write_inputs
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from landlab import RasterModelGrid

from landlab_geoflow import SPHTwoPhaseFlow, cli
from landlab_geoflow.driver import run_coupled
from landlab_geoflow.kernels.boundaries import INSIDE, locate
from landlab_geoflow.parameters import SCHEMA, UNITS

FUZZ = settings(max_examples=40, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
KEYS = sorted((sec, key) for sec, keys in SCHEMA.items() for key in keys)


# ------------------------------------------------------------------ TOML writing
def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def _toml(doc: dict) -> str:
    lines = [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in doc.items()
             if not isinstance(v, dict)]  # fmt: skip
    for sec, body in doc.items():
        if isinstance(body, dict):
            lines.append(f"[{json.dumps(sec)}]")
            lines.extend(f"{json.dumps(k)} = {_toml_value(v)}" for k, v in body.items())
    return "\n".join(lines) + "\n"


numbers = st.one_of(
    st.integers(-(10**9), 10**9),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-1e3, 1e3),
)
with_units = st.tuples(st.floats(-1e4, 1e4, allow_nan=False),
                       st.sampled_from(sorted({u for d in UNITS.values() for u in d} | {"furlong"}))
                       ).map(lambda t: f"{t[0]:g} {t[1]}")  # fmt: skip
scalars = st.one_of(numbers, with_units, st.booleans(), st.text(max_size=12))
values = st.one_of(scalars, st.lists(scalars, max_size=5),
                   st.dictionaries(st.text(max_size=5), scalars, max_size=2))  # fmt: skip


def _run_cli(capsys, *argv):
    rc = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in err and "Traceback" not in out
    return rc, out, err


@settings(FUZZ, max_examples=100)
@given(changes=st.lists(st.tuples(st.sampled_from(KEYS), values), min_size=1, max_size=3))
def test_random_config_values_error_or_run(tmp_path_factory, capsys, changes):
    folder = tmp_path_factory.mktemp("cfg")
    write_inputs(folder)
    doc = tomllib.loads(CONFIG)
    doc["run"]["end_time"] = "0.5 s"
    doc["run"]["output_times"] = [0, "0.5 s"]
    for (sec, key), value in changes:
        (doc if sec == "" else doc.setdefault(sec, {}))[key] = value
    path = folder / "run.toml"
    path.write_text(_toml(doc))
    rc, _, err = _run_cli(capsys, "validate", path)
    assert rc in (0, 2), err
    if rc == 2:
        assert err.count("\n") == 1 and err.startswith("geoflow: error: "), err
        return
    rc, _, err = _run_cli(capsys, "run", path, "--out", folder / "out", "--set",
                          'run.end_time="0.5 s"', "--set", 'run.output_times=[0, "0.5 s"]',
                          "--progress", "off")  # fmt: skip
    assert rc in (0, 2, 3), err
    if rc:
        assert err.count("\n") == 1 and err.startswith("geoflow: "), err
    if rc == 3:
        assert json.loads((folder / "out" / "run.json").read_text())["status"] == "failed"


# ------------------------------------------------------------ terrains and releases
@st.composite
def terrains(draw):
    rows, cols = draw(st.integers(8, 20)), draw(st.integers(8, 24))
    dx = draw(st.sampled_from([0.5, 1.0, 2.0]))
    g = RasterModelGrid((rows, cols), xy_spacing=dx)
    x, y = g.x_of_node, g.y_of_node
    z = draw(st.floats(-0.3, 0.3)) * x + draw(st.floats(-0.3, 0.3)) * y
    for _ in range(draw(st.integers(0, 3))):  # smooth bumps and hollows
        cx, cy = draw(st.floats(0, cols * dx)), draw(st.floats(0, rows * dx))
        w = draw(st.floats(2 * dx, 6 * dx))
        z = z + draw(st.floats(-2.0, 2.0)) * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / w**2)
    g.add_field("topographic__elevation", z, at="node")
    sides = draw(st.tuples(*[st.booleans()] * 4))
    g.set_closed_boundaries_at_grid_edges(*sides)
    i0, j0 = draw(st.integers(1, rows - 4)), draw(st.integers(1, cols - 4))
    i1, j1 = draw(st.integers(i0 + 2, rows - 1)), draw(st.integers(j0 + 2, cols - 1))
    h = draw(st.floats(0.2, 2.0))
    cs = draw(st.floats(0.0, 1.0))
    r, c = np.divmod(np.arange(g.number_of_nodes), cols)
    inside = (r >= i0) & (r < i1) & (c >= j0) & (c < j1) & (g.status_at_node == 0)
    g.add_field("debris_flow__release_solid_thickness", np.where(inside, cs * h, 0.0), at="node")
    g.add_field("debris_flow__release_water_thickness", np.where(inside, (1 - cs) * h, 0.0),
                at="node")  # fmt: skip
    params = dict(basal_friction_angle=draw(st.floats(0.0, 35.0)),
                  terminal_velocity=10 ** draw(st.floats(-4.0, 1.0)))  # fmt: skip
    return g, params


@FUZZ
@pytest.mark.filterwarnings("ignore:.*are not seeded:RuntimeWarning")  # fractions near 0
@given(case=terrains())
def test_random_releases_conserve_volume_and_stay_on_open_nodes(case):
    grid, params = case
    flow = SPHTwoPhaseFlow(grid, **params)
    v_s0, v_w0 = flow.solid_volume, flow.water_volume
    run_coupled(flow, end_time=1.0, progress=False)  # checks the balance every step
    assert flow.solid_volume + flow.outflow_solid_volume == pytest.approx(v_s0, rel=1e-12)
    assert flow.water_volume + flow.outflow_water_volume == pytest.approx(v_w0, rel=1e-12)
    closed = (grid.status_at_node == grid.BC_NODE_IS_CLOSED).reshape(grid.shape)
    for p in (flow.solid_particles, flow.water_particles):
        if p.size:
            code = locate(p.x, p.y, float(grid.x_of_node[0]), float(grid.y_of_node[0]), grid.dx,
                          grid.dy, closed, False, False)  # fmt: skip
            assert np.all(code == INSIDE)
            assert np.all(np.isfinite(p.vx)) and np.all(np.isfinite(p.vy))


# -------------------------------------------------------------------- corrupt DEMs
def _dem_config(folder: Path, dem: str) -> Path:
    path = folder / "run.toml"
    path.write_text(CONFIG.replace('path = "dem.tif"', f'path = "{dem}"'))
    return path


@FUZZ
@pytest.mark.filterwarnings("ignore::rasterio.errors.NotGeoreferencedWarning")
@given(
    cut=st.floats(0.0, 0.999),
    flips=st.lists(st.tuples(st.floats(0, 0.999), st.integers(0, 255)), max_size=4),
)
def test_corrupt_or_truncated_geotiff_gets_one_line(tmp_path_factory, capsys, cut, flips):
    folder = tmp_path_factory.mktemp("tif")
    write_inputs(folder)
    data = bytearray((folder / "dem.tif").read_bytes())
    for where, byte in flips:
        data[int(where * len(data))] = byte
    (folder / "bad.tif").write_bytes(bytes(data[: max(1, int(cut * len(data)))]))
    rc, _, err = _run_cli(capsys, "validate", _dem_config(folder, "bad.tif"))
    assert rc == 2, err  # a truncated file is never a whole DEM
    assert err.count("\n") == 1 and "bad.tif" in err, err


@FUZZ
@given(cut=st.floats(0.0, 0.98), junk=st.sampled_from(["", "x", "1e999", "nan", "-", "1,2"]))
def test_corrupt_or_truncated_ascii_dem_gets_one_line(tmp_path_factory, capsys, cut, junk):
    folder = tmp_path_factory.mktemp("asc")
    write_inputs(folder)
    text = (folder / "dem.asc").read_text()
    bad = text[: int(cut * len(text))] + junk
    (folder / "bad.asc").write_text(bad)
    rc, _, err = _run_cli(capsys, "validate", _dem_config(folder, "bad.asc"))
    assert rc == 2, err
    assert err.count("\n") == 1 and "bad.asc" in err, err
