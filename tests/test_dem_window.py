"""The DEM window: a large DEM is read around the release and grown when the flow nears it."""

from __future__ import annotations

import json

import numpy as np
import pytest
import rasterio
from landlab import RasterModelGrid

from landlab_geoflow import cli
from landlab_geoflow.config import load_config
from landlab_geoflow.dem_window import GUARD_NODES, choose_window
from landlab_geoflow.model_inputs import prepare_inputs
from landlab_geoflow.terrain_io import GeoReference, write_geotiff

X0, Y0, DX = 500000.0, 2100000.0, 2.0
SHAPE = (60, 160)  # rows, cols

CONFIG = """\
[dem]
path = "dem.tif"
window = "{window}"
window_margin = "{margin} m"

[release]
mask = "release.tif"
thickness = "1 m"
solid_volume_fraction = 0.6

[material]
basal_friction_angle = "20 deg"

[model]
dewatering = false
consolidation = false
closure = "previous"

[run]
end_time = "6 s"
output_times = [0, "6 s"]
"""


def _inputs(folder):
    """A 17 deg slope onto a flat (60 x 160 nodes at 2 m) and a 10 m x 10 m release."""
    g = RasterModelGrid(SHAPE, xy_spacing=DX, xy_of_lower_left=(X0, Y0))
    s, t = g.x_of_node - X0, g.y_of_node - Y0
    g.add_field("topographic__elevation", np.where(s < 120.0, 0.3 * (120.0 - s), 0.0), at="node")
    geo = GeoReference.from_grid(g, crs="EPSG:32614", nodata=-9999.0)
    write_geotiff(g, "topographic__elevation", folder / "dem.tif", geo)
    mask = (s >= 20.0) & (s <= 30.0) & (t >= 55.0) & (t <= 65.0)
    rgeo = GeoReference.from_grid(g, crs="EPSG:32614", nodata=255, dtype="uint8")
    write_geotiff(g, mask.astype(np.uint8), folder / "release.tif", rgeo, dtype="uint8")
    return g, mask


def _config(folder, window="release", margin=10.0):
    path = folder / f"{window}_{margin:g}.toml"
    path.write_text(CONFIG.format(window=window, margin=margin))
    return load_config(path)


def test_the_window_is_the_release_grown_by_the_margin(tmp_path):
    g, mask = _inputs(tmp_path)
    # the release's nodes: columns 10..15, rows (south first) 28..32 -> north-first 27..31
    # at least 2 GUARD_NODES cells of margin, so that a run does not stop at once
    win = choose_window(_config(tmp_path, margin=10.0))
    m = 2 * GUARD_NODES
    assert win == (27 - m, 0, 5 + 2 * m, 10 + 6 + m)
    assert choose_window(_config(tmp_path, window="auto")) is None  # a small DEM
    assert choose_window(_config(tmp_path, window="full")) is None
    assert choose_window(_config(tmp_path, margin=1000.0)) is None  # the whole DEM
    inputs = prepare_inputs(_config(tmp_path, margin=10.0))
    nr, nc = win[2], win[3]
    assert inputs.grid.shape == (nr, nc)
    assert inputs.notes["dem_window"]["rows"] == nr
    r0, c0 = SHAPE[0] - win[0] - nr, win[1]  # the window's south-west node, south first
    z = g.at_node["topographic__elevation"].reshape(SHAPE)[r0 : r0 + nr, c0 : c0 + nc]
    z32 = z.reshape(-1).astype(np.float32)  # the GeoTIFF is float32
    np.testing.assert_array_equal(inputs.grid.at_node["topographic__elevation"], z32)
    hs = inputs.grid.at_node["debris_flow__release_solid_thickness"]
    assert hs.sum() * DX * DX == pytest.approx(mask.sum() * 0.6 * DX * DX)
    # an ESRI ASCII raster on the DEM's grid is read over the same window
    from landlab_geoflow.terrain_io import write_esri_ascii

    g.add_field("mask", mask.astype(float), at="node")
    write_esri_ascii(g, "mask", tmp_path / "release.asc")
    cfg = _config(tmp_path, margin=10.0)
    text = cfg.path.read_text().replace('mask = "release.tif"', 'mask = "release.asc"')
    cfg.path.write_text(text)
    asc = prepare_inputs(load_config(cfg.path))
    np.testing.assert_array_equal(asc.grid.at_node["debris_flow__release_solid_thickness"], hs)


def test_a_run_grows_its_window_and_matches_the_whole_dem(tmp_path, capsys):
    _inputs(tmp_path)
    outs = {}
    for window in ("full", "release"):
        cfg = tmp_path / f"{window}.toml"
        cfg.write_text(CONFIG.format(window=window, margin=10.0))
        out = tmp_path / f"run_{window}"
        assert cli.main(["run", str(cfg), "--out", str(out), "--progress", "off"]) == 0
        outs[window] = out
    err = capsys.readouterr().err
    assert "reached the DEM window's" in err and "starting again" in err
    res = json.loads((outs["release"] / "run.json").read_text())["results"]
    restarts = res["dem_window_restarts"]
    assert len(restarts) >= 1 and all(r["time_s"] < 6.0 for r in restarts)
    margins = [r["margin_m"] for r in restarts]  # each attempt in a larger window
    assert margins == sorted(set(margins)) and margins[0] == 2 * GUARD_NODES * DX
    full = json.loads((outs["full"] / "run.json").read_text())["results"]
    assert abs(res["volume_balance_error"]) < 1e-12
    assert res["runout_m"] == pytest.approx(full["runout_m"], abs=DX)
    # the windowed run's maximum depth, placed on the whole DEM, is the whole DEM's
    with rasterio.open(outs["full"] / "maximum_depth.tif") as a:
        whole = a.read(1)
        with rasterio.open(outs["release"] / "maximum_depth.tif") as b:
            part = b.read(1)
            col0, row0 = ~a.transform @ (b.transform.c, b.transform.f)
    r0, c0 = round(row0), round(col0)
    assert part.shape[0] < whole.shape[0] or part.shape[1] < whole.shape[1]
    inside = whole[r0 : r0 + part.shape[0], c0 : c0 + part.shape[1]]
    np.testing.assert_allclose(part, inside, atol=1e-3)
    outside = whole.copy()
    outside[r0 : r0 + part.shape[0], c0 : c0 + part.shape[1]] = 0.0
    assert outside.max() == 0.0  # the flow never got beyond the window
    # and it stayed GUARD_NODES away from the window's inner edges
    wet = np.nonzero(part > 0.0)
    assert wet[0].min() >= GUARD_NODES - 3 or r0 == 0


def test_an_ensemble_on_an_automatic_window_is_refused(tmp_path):
    from landlab_geoflow.config import ConfigError
    from landlab_geoflow.ensemble import load_ensemble, run_ensemble

    _inputs(tmp_path)
    (tmp_path / "run.toml").write_text(CONFIG.format(window="release", margin=10.0))
    ens = tmp_path / "ens.toml"
    ens.write_text('base = "run.toml"\n[sampling]\nmethod = "latin_hypercube"\nn = 2\n'
                   '[parameters."material.basal_friction_angle"]\ndistribution = "uniform"\n'
                   'low = "10 deg"\nhigh = "25 deg"\n')  # fmt: skip
    with pytest.raises(ConfigError, match="one grid for every member"):
        run_ensemble(load_ensemble(ens), tmp_path / "out", workers=1, progress=False)
    assert not (tmp_path / "out").exists()
