"""Terrain I/O: exact round trips on real (Colima, Mount St Helens) and synthetic rasters."""

import numpy as np
import pytest
import rasterio
import xarray as xr
from affine import Affine
from landlab import NodeStatus, RasterModelGrid
from rasterio.crs import CRS

from landlab_geoflow.terrain_io import (
    GeoReference,
    TerrainFormatError,
    atomic_path,
    node_fields_to_dataset,
    read_dem,
    read_raster_to_field,
    write_esri_ascii,
    write_geotiff,
    write_netcdf,
)


def _write_raster(path, data, transform, crs="EPSG:32614", nodata=None, dtype="float32"):
    with rasterio.open(
        path, "w", driver="GTiff", width=data.shape[1], height=data.shape[0], count=1,
        dtype=dtype, crs=crs, transform=transform, nodata=nodata,
    ) as dst:  # fmt: skip
        dst.write(data.astype(dtype), 1)


def test_colima_round_trip_exact(data_dir, tmp_path):
    src_path = data_dir / "colima_5m_crop.tif"
    grid, geo = read_dem(src_path)
    with rasterio.open(src_path) as src:
        raw = src.read(1)
        bounds, transform, crs = src.bounds, src.transform, src.crs
    assert grid.shape == raw.shape
    assert grid.dx == 5.0
    z = grid.at_node["topographic__elevation"].reshape(grid.shape)
    # node 0 is the south-west pixel centre, raster row 0 is north
    np.testing.assert_array_equal(z, np.flipud(raw).astype(np.float64))
    assert grid.x_of_node[0] == transform.c + 2.5
    assert grid.y_of_node[0] == bounds.bottom + 2.5
    assert geo.transform == transform and geo.crs == crs
    assert geo.crs.to_epsg() == 32613
    out = tmp_path / "out.tif"
    write_geotiff(grid, "topographic__elevation", out, geo)
    with rasterio.open(out) as dst:
        np.testing.assert_array_equal(dst.read(1), raw)
        assert dst.transform == transform
        assert dst.crs == crs
        assert dst.bounds == bounds
        assert dst.dtypes[0] == "float32"


def test_synthetic_nodata_round_trip(tmp_path):
    rng = np.random.default_rng(3)
    data = rng.uniform(100, 200, size=(7, 9)).astype("float32")
    data[0, 0] = data[3, 4] = data[6, 8] = -9999.0
    transform = Affine(2.0, 0.0, 1000.0, 0.0, -2.0, 5000.0)
    path = tmp_path / "in.tif"
    _write_raster(path, data, transform, nodata=-9999.0)
    grid, geo = read_dem(path)
    assert geo.nodata == -9999.0
    closed = (grid.status_at_node == NodeStatus.CLOSED).reshape(grid.shape)
    np.testing.assert_array_equal(np.flipud(closed), data == -9999.0)
    out = tmp_path / "out.tif"
    write_geotiff(grid, "topographic__elevation", out, geo)
    with rasterio.open(out) as dst:
        np.testing.assert_array_equal(dst.read(1), data)
        assert dst.nodata == -9999.0
        assert dst.transform == transform


def test_nan_pixels_become_closed(tmp_path):
    data = np.arange(20, dtype="float32").reshape(4, 5)
    data[1, 2] = np.nan
    path = tmp_path / "nan.tif"
    _write_raster(path, data, Affine(1.0, 0, 0, 0, -1.0, 4.0), nodata=np.nan)
    grid, geo = read_dem(path)
    assert (grid.status_at_node == NodeStatus.CLOSED).sum() == 1
    # row 1 from the top is row 2 from the bottom
    assert grid.status_at_node[2 * 5 + 2] == NodeStatus.CLOSED


@pytest.mark.parametrize(
    "transform, match",
    [
        (Affine(2.0, 0.3, 0.0, 0.0, -2.0, 10.0), "rotated"),
        (Affine(2.0, 0.0, 0.0, 0.0, -3.0, 10.0), "square"),
        (Affine(2.0, 0.0, 0.0, 0.0, 2.0, 10.0), "north-up"),
    ],
)
def test_rejects_rotated_non_square_south_up(tmp_path, transform, match):
    path = tmp_path / "bad.tif"
    _write_raster(path, np.ones((3, 3)), transform)
    with pytest.raises(TerrainFormatError, match=match):
        read_dem(path)


def test_missing_file():
    with pytest.raises(FileNotFoundError):
        read_dem("/nonexistent/dem.tif")


def _asc(tmp_path, name, ref_key, ref_val):
    text = (
        f"ncols 3\nnrows 2\n{ref_key.replace('y', 'x')} {ref_val[0]}\n"
        f"{ref_key} {ref_val[1]}\ncellsize 10\nNODATA_value -9999\n"
        "1 2 3\n4 -9999 6\n"
    )
    path = tmp_path / name
    path.write_text(text)
    return path


def test_esri_ascii_corner_vs_centre(tmp_path):
    corner = _asc(tmp_path, "corner.asc", "yllcorner", (100.0, 200.0))
    centre = _asc(tmp_path, "centre.asc", "yllcenter", (105.0, 205.0))
    g1, geo1 = read_dem(corner)
    g2, geo2 = read_dem(centre)
    assert g1.x_of_node[0] == g2.x_of_node[0] == 105.0
    assert g1.y_of_node[0] == g2.y_of_node[0] == 205.0
    assert geo1.transform == geo2.transform == Affine(10, 0, 100, 0, -10, 220)
    z = g1.at_node["topographic__elevation"]
    np.testing.assert_array_equal(z, [4, -9999, 6, 1, 2, 3])
    assert g1.status_at_node[1] == NodeStatus.CLOSED
    assert (g1.status_at_node == NodeStatus.CLOSED).sum() == 1


def test_msh_ascii_real(data_dir, tmp_path):
    path = data_dir / "msh_pre_runout_DEM.asc"
    grid, geo = read_dem(path, crs="EPSG:32610")
    raw = np.loadtxt(path, skiprows=6)
    assert grid.shape == raw.shape == (122, 80)
    np.testing.assert_array_equal(grid.at_node["topographic__elevation"].reshape(grid.shape),
                                  np.flipud(raw))  # fmt: skip
    assert (grid.status_at_node == NodeStatus.CLOSED).sum() == (raw == -9999).sum() > 0
    # xllcorner 361015.59563119 -> first node centre half a cell inside
    assert grid.x_of_node[0] == pytest.approx(361015.59563119 + 5.0, abs=1e-9)
    assert geo.crs.to_epsg() == 32610
    out = tmp_path / "msh.asc"
    write_esri_ascii(grid, "topographic__elevation", out, geo)
    g2, geo2 = read_dem(out)
    np.testing.assert_array_equal(
        g2.at_node["topographic__elevation"], grid.at_node["topographic__elevation"]
    )
    assert geo2.crs == geo.crs  # from the .prj written beside it
    np.testing.assert_allclose(geo2.bounds, geo.bounds, rtol=0, atol=1e-6)
    tif = tmp_path / "msh.tif"
    write_geotiff(grid, "topographic__elevation", tif, geo)
    with rasterio.open(tif) as dst:
        np.testing.assert_allclose(tuple(dst.bounds), geo.bounds, rtol=0, atol=1e-6)
        assert dst.dtypes[0] == "float64"
        np.testing.assert_array_equal(dst.read(1), raw)


def test_write_any_field_and_raster_to_field(data_dir, tmp_path):
    grid, geo = read_dem(data_dir / "colima_5m_crop.tif")
    depth = grid.add_field("debris_flow__depth", np.linspace(0, 1, grid.number_of_nodes),
                           at="node", units="m")  # fmt: skip
    out = tmp_path / "depth.tif"
    write_geotiff(grid, "debris_flow__depth", out, geo, dtype="float64")
    read_raster_to_field(grid, out, "check", georef=geo)
    np.testing.assert_array_equal(grid.at_node["check"], depth)
    other = RasterModelGrid((3, 3))
    with pytest.raises(TerrainFormatError, match="pixels"):
        read_raster_to_field(other, out, "x")


def test_netcdf_dataset(data_dir, tmp_path):
    grid, geo = read_dem(data_dir / "colima_5m_crop.tif")
    grid.at_node.units["topographic__elevation"] = "m"
    ds = node_fields_to_dataset(grid, ["topographic__elevation"], geo, time=12.5)
    path = tmp_path / "snap.nc"
    write_netcdf(ds, path)
    with xr.open_dataset(path) as back:
        z = back["topographic__elevation"]
        assert z.dims == ("time", "y", "x")
        assert z.attrs["units"] == "m"
        assert z.attrs["grid_mapping"] == "spatial_ref"
        np.testing.assert_array_equal(
            z.values[0], grid.at_node["topographic__elevation"].reshape(grid.shape)
        )
        np.testing.assert_array_equal(back.x.values, grid.x_of_node[: grid.shape[1]])
        np.testing.assert_array_equal(back.y.values, grid.y_of_node[:: grid.shape[1]])
        assert CRS.from_wkt(back["spatial_ref"].attrs["crs_wkt"]) == geo.crs
        assert float(back.time[0]) == 12.5


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "x.tif"
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("interrupted")
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []


def test_georeference_from_grid_requires_square():
    grid = RasterModelGrid((3, 3), xy_spacing=(1.0, 2.0))
    with pytest.raises(TerrainFormatError):
        GeoReference.from_grid(grid)
