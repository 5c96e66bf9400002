"""Synthetic DEMs: byte-identical regeneration and the geometry the cases rely on."""

import hashlib
import json
import math

import numpy as np
import pytest
import rasterio
from landlab import NodeStatus

from landlab_geoflow.bed_surface import BedSurface
from landlab_geoflow.synthetic_dem import (
    huiloac_gorge,
    inclined_plane,
    main,
    trondheim_flume,
)
from landlab_geoflow.terrain_io import read_dem


def _digest(folder):
    return {
        p.name: hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.iterdir())
        if p.suffix != ".md"
    }


def test_regeneration_is_byte_identical_and_matches_shipped(tmp_path, repo_root, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["--out", str(a)]) == 0
    assert main(["--out", str(b)]) == 0
    capsys.readouterr()
    da, db = _digest(a), _digest(b)
    assert da == db
    shipped = repo_root / "data" / "synthetic_dem"
    assert set(_digest(shipped)) == set(da)
    # shipped rasters hold exactly what the generator makes (values, transform, CRS)
    for name in da:
        if name.endswith(".tif"):
            with rasterio.open(shipped / name) as s, rasterio.open(a / name) as r:
                assert s.transform == r.transform and s.crs == r.crs and s.nodata == r.nodata
                np.testing.assert_array_equal(s.read(1), r.read(1))
        elif name.endswith((".json", ".csv")):
            assert (shipped / name).read_text() == (a / name).read_text()


@pytest.mark.parametrize("slope", [22.0, 35.0])
def test_inclined_plane_geometry(slope):
    dem = inclined_plane(slope_deg=slope, transition_radius=40.0)
    bed = BedSurface(dem.grid)
    x = np.array([-300.0, -100.0, 10.0, 100.0])
    s = bed.sample(x, np.zeros(4))
    t = math.tan(math.radians(slope))
    np.testing.assert_allclose(s.gradient_x, [-t, -t, 0.0, 0.0], atol=1e-9)
    # smooth join: slope varies monotonically through the arc
    xa = np.linspace(-40.0 * math.sin(math.radians(slope)) - 5, 5, 60)
    g = bed.sample(xa, np.zeros_like(xa)).gradient_x
    assert np.all(np.diff(g) >= -1e-12)
    with pytest.raises(ValueError):
        inclined_plane(slope_deg=95.0)


def test_flume_geometry():
    dem = trondheim_flume(cell_size=0.01)
    grid = dem.grid
    open_ = grid.status_at_node != NodeStatus.CLOSED
    nodes = grid.shape[1]
    open2d = open_.reshape(grid.shape)
    # channel width: 0.3 m -> 31 node rows across at 1 cm; deposition area 2.2 m -> 221
    col_channel = int(round((2.0 + 0.1) / 0.01))
    col_depo = int(round((7.0 + 0.1) / 0.01))
    assert open2d[:, col_channel].sum() == 31
    assert open2d[:, col_depo].sum() == 221
    bed = BedSurface(grid)
    s = bed.sample(np.array([1.0, 3.0, 7.0, 8.5]), np.zeros(4))
    np.testing.assert_allclose(np.degrees(np.arctan(-s.gradient_x)), [17, 17, 2, 2], atol=1e-6)
    dist = grid.at_node["flume__bed_distance"]
    mask = grid.at_node["drainage_screen__mask"]
    assert mask.dtype == np.uint8
    assert dist[mask == 1].min() >= 4.4 - 1e-9 and dist[mask == 1].max() <= 5.4 + 1e-9
    assert np.all(open_[mask == 1])
    last = dist[open_].max()
    assert last == pytest.approx(10.0, abs=0.02)  # 6 m channel + 4 m deposition area
    assert nodes > 0


def test_gorge_geometry(repo_root):
    dem = huiloac_gorge()
    meta = dem.meta
    assert meta["thalweg_length_m"] >= 16000.0
    area = dem.grid.at_node["debris_flow__release_area"].sum() * dem.grid.dx**2
    assert area == pytest.approx(12275 * 25.0, rel=0.005)
    assert dem.georef.crs.to_epsg() == 32614
    thalweg = np.loadtxt(
        repo_root / "data" / "synthetic_dem" / "huiloac_gorge_thalweg.csv",
        delimiter=",",
        skiprows=1,
    )
    head = thalweg[thalweg[:, 2] >= 0][0]
    fan = thalweg[np.argmin(np.abs(thalweg[:, 2] - meta["thalweg_length_m"]))]
    assert 1400.0 <= head[3] - fan[3] <= 1600.0
    grid, geo = read_dem(repo_root / "data" / "synthetic_dem" / "huiloac_gorge.tif")
    assert geo.crs.to_epsg() == 32614 and grid.dx == 15.0
    # the thalweg is the valley floor: lower than ground 150 m to either side
    bed = BedSurface(grid)
    pts = thalweg[(thalweg[:, 2] > 1000) & (thalweg[:, 2] < meta["thalweg_length_m"] - 1000)]
    z0 = bed.sample(pts[:, 0], pts[:, 1]).elevation
    zl = bed.sample(pts[:, 0], pts[:, 1] + 150.0).elevation
    zr = bed.sample(pts[:, 0], pts[:, 1] - 150.0).elevation
    assert np.all(zl > z0 + 10.0) and np.all(zr > z0 + 10.0)
    assert json.loads((repo_root / "data/synthetic_dem/huiloac_gorge.json").read_text()) == meta
