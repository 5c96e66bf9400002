"""Terrain input and output: DEMs in, node fields out (GeoTIFF, ESRI ASCII, netCDF).

This is the only module of the package that touches raster files. It converts
between georeferenced rasters and Landlab :class:`~landlab.RasterModelGrid`
objects and keeps the georeferencing (CRS, affine transform, nodata) in a
:class:`GeoReference` beside the grid, since Landlab grids carry none.

Conventions
-----------
* Raster row 0 is the northern row; Landlab node 0 is the south-west node.
  Rows are flipped on the way in and on the way out.
* Raster pixels are areas; Landlab nodes are pixel centres. The lower-left
  node therefore sits half a pixel inside the raster's lower-left corner.
* Only north-up rasters with square, unrotated pixels are accepted; anything
  else raises :class:`TerrainFormatError` rather than being resampled.
* Nodata pixels become ``NodeStatus.CLOSED`` nodes. Their elevation keeps the
  nodata value, so that a round trip is exact; kernels never read closed nodes.

Examples
--------
>>> import numpy as np, tempfile, os
>>> from landlab import RasterModelGrid
>>> grid = RasterModelGrid((3, 4), xy_spacing=10.0, xy_of_lower_left=(500.0, 100.0))
>>> z = grid.add_field("topographic__elevation", np.arange(12.0), at="node")
>>> geo = GeoReference.from_grid(grid, crs="EPSG:32614")
>>> path = os.path.join(tempfile.mkdtemp(), "z.tif")
>>> write_geotiff(grid, "topographic__elevation", path, geo)
>>> grid2, geo2 = read_dem(path)
>>> float(np.abs(grid2.at_node["topographic__elevation"] - z).max())
0.0
>>> geo2.transform == geo.transform, geo2.crs == geo.crs
(True, True)
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import rasterio
import xarray as xr
from affine import Affine
from landlab import NodeStatus, RasterModelGrid
from landlab.io import esri_ascii
from rasterio.crs import CRS
from rasterio.windows import Window

__all__ = [
    "GeoReference",
    "TerrainFormatError",
    "read_dem",
    "read_raster_to_field",
    "write_geotiff",
    "write_esri_ascii",
    "node_fields_to_dataset",
    "write_netcdf",
    "atomic_path",
]

ELEVATION = "topographic__elevation"


class TerrainFormatError(ValueError):
    """A raster that cannot be mapped onto a regular Landlab grid without resampling."""


@dataclass(frozen=True)
class GeoReference:
    """Georeferencing of a raster grid, kept beside the Landlab grid.

    Parameters
    ----------
    crs : rasterio.crs.CRS or None
        Coordinate reference system (``None`` for an unreferenced raster).
    transform : affine.Affine
        North-up affine transform of the raster (pixel corner convention).
    shape : tuple of int
        ``(nrows, ncols)`` of the raster, identical to the grid shape.
    nodata : float or None
        The raster's nodata value.
    dtype : str
        The data type of the source band, used as the default when writing.
    nodata_mask : numpy.ndarray of bool, optional
        Per-node flag (node order), True where the source raster had nodata.
    source : tuple, optional
        For a window of a larger raster: ``(transform, shape, row_off, col_off)`` of
        the whole raster and the window's offset (raster rows, north first), so that
        other rasters on the whole raster's grid are read over the same window.
    """

    crs: CRS | None
    transform: Affine
    shape: tuple[int, int]
    nodata: float | None = None
    dtype: str = "float32"
    nodata_mask: np.ndarray | None = field(default=None, compare=False, repr=False)
    source: tuple | None = field(default=None, compare=False, repr=False)

    @property
    def spacing(self) -> float:
        """Pixel size (m), identical in x and y."""
        return float(self.transform.a)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(left, bottom, right, top)`` of the raster's outer pixel edges."""
        nrows, ncols = self.shape
        left, top = self.transform.c, self.transform.f
        return (left, top + self.transform.e * nrows, left + self.transform.a * ncols, top)

    @classmethod
    def from_grid(cls, grid: RasterModelGrid, crs=None, nodata=None, dtype="float32"):
        """Build the georeference that places a raster exactly on ``grid``'s nodes.

        Parameters
        ----------
        grid : RasterModelGrid
            Grid with square cells (``dx == dy``).
        crs : str, int, CRS or None
            Anything :meth:`rasterio.crs.CRS.from_user_input` accepts.
        nodata : float, optional
            Nodata value to write for closed nodes.
        dtype : str
            Default raster data type when writing.
        """
        if not isinstance(grid, RasterModelGrid):
            raise TypeError("grid must be a RasterModelGrid")
        if not np.isclose(grid.dx, grid.dy, rtol=1e-12, atol=0.0):
            raise TerrainFormatError(
                f"GeoTIFF export needs square cells; grid has dx={grid.dx}, dy={grid.dy}"
            )
        d = float(grid.dx)
        nrows, ncols = grid.shape
        x0, y0 = float(grid.x_of_node[0]), float(grid.y_of_node[0])
        transform = Affine(d, 0.0, x0 - 0.5 * d, 0.0, -d, y0 + (nrows - 0.5) * d)
        crs_obj = None if crs is None else CRS.from_user_input(crs)
        return cls(crs_obj, transform, (nrows, ncols), nodata, dtype)


def _check_transform(transform: Affine, path) -> None:
    a, b, _, d, e, _ = transform[:6]
    if b != 0.0 or d != 0.0:
        raise TerrainFormatError(
            f"{path}: rotated or sheared rasters are not supported (transform {transform});"
            " warp it to a north-up grid first (e.g. gdalwarp)"
        )
    if e >= 0.0 or a <= 0.0:
        raise TerrainFormatError(
            f"{path}: only north-up rasters are supported (pixel size x={a}, y={e})"
        )
    if not np.isclose(a, -e, rtol=1e-9, atol=0.0):
        raise TerrainFormatError(
            f"{path}: pixels must be square, got {a} x {-e}; resample to square pixels first"
        )


def _nodata_mask(values: np.ndarray, nodata) -> np.ndarray:
    mask = ~np.isfinite(values)
    if nodata is not None and np.isfinite(nodata):
        mask |= values == np.asarray(nodata, dtype=values.dtype)
    return mask


def _grid_from_rows(data_rows_north_first, transform, name, nodata, grid=None):
    nrows, ncols = data_rows_north_first.shape
    d = float(transform.a)
    x0 = transform.c + 0.5 * d
    y0 = transform.f + transform.e * nrows + 0.5 * d
    if grid is None:
        grid = RasterModelGrid((nrows, ncols), xy_spacing=d, xy_of_lower_left=(x0, y0))
    values = np.flipud(data_rows_north_first).reshape(-1)
    mask = _nodata_mask(values, nodata)
    grid.add_field(name, values.astype(np.float64), at="node", clobber=True)
    return grid, mask


def read_dem(path, name: str = ELEVATION, crs=None, close_nodata: bool = True, window=None):
    """Read a DEM (GeoTIFF or ESRI ASCII) into a new ``RasterModelGrid``.

    Parameters
    ----------
    path : str or path-like
        A GeoTIFF (any raster format GDAL reads, by rasterio) or an ESRI ASCII
        grid (``.asc``, read with :func:`landlab.io.esri_ascii.load`, which
        honours ``xllcorner`` versus ``xllcenter`` headers).
    name : str
        Name of the node field to create (default ``topographic__elevation``).
    crs : optional
        CRS to attach when the file has none (ESRI ASCII without a ``.prj``).
    close_nodata : bool
        Set nodata nodes to ``NodeStatus.CLOSED`` (default).
    window : tuple of int, optional
        ``(row_off, col_off, nrows, ncols)`` of the raster (rows north first) to read
        instead of the whole raster (GeoTIFF only): the grid covers that window and
        the georeference keeps the whole raster's (``GeoReference.source``).

    Returns
    -------
    grid : RasterModelGrid
    georef : GeoReference
        CRS, transform, nodata value, source dtype and the nodata node mask.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    TerrainFormatError
        For rotated, sheared, south-up or non-square rasters.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"DEM not found: {path}")
    if path.suffix.lower() == ".asc":
        if window is not None:
            raise TerrainFormatError(f"{path}: windowed reads need a GeoTIFF, not ESRI ASCII")
        grid, geo = _read_esri_ascii(path, name, crs)
    else:
        source = None
        with rasterio.open(path) as src:
            if src.count < 1:
                raise TerrainFormatError(f"{path}: raster has no band")
            _check_transform(src.transform, path)
            if window is None:
                data = src.read(1)
                transform = src.transform
            else:
                r0, c0, nr, nc = (int(v) for v in window)
                win = Window(c0, r0, nc, nr)
                data = src.read(1, window=win)
                transform = src.window_transform(win)
                source = (src.transform, (src.height, src.width), r0, c0)
            nodata = src.nodata
            file_crs = src.crs
            dtype = src.dtypes[0]
        grid, mask = _grid_from_rows(data, transform, name, nodata)
        if file_crs is None and crs is not None:
            file_crs = CRS.from_user_input(crs)
        geo = GeoReference(file_crs, transform, data.shape, nodata, dtype, mask, source)
    if close_nodata and geo.nodata_mask is not None and geo.nodata_mask.any():
        grid.status_at_node[geo.nodata_mask] = NodeStatus.CLOSED
    return grid, geo


def _read_esri_ascii(path: Path, name: str, crs):
    try:
        text = path.read_text()
        header = esri_ascii.parse(text)
        nodata = header.get("nodata_value", None)
        grid = esri_ascii.loads(text, name=name, at="node")
    except (esri_ascii.EsriAsciiError, UnicodeDecodeError, ValueError, KeyError,
            IndexError) as e:  # fmt: skip
        msg = " ".join(str(e).split()) or type(e).__name__
        raise TerrainFormatError(f"{path}: not a readable ESRI ASCII grid ({msg})") from None
    grid.at_node[name] = grid.at_node[name].astype(np.float64)
    if not np.isclose(grid.dx, grid.dy):
        raise TerrainFormatError(f"{path}: non-square cells")
    geo_tmp = GeoReference.from_grid(grid)
    prj = path.with_suffix(".prj")
    crs_obj = None
    if prj.exists():
        crs_obj = CRS.from_wkt(prj.read_text())
    elif crs is not None:
        crs_obj = CRS.from_user_input(crs)
    mask = _nodata_mask(grid.at_node[name], nodata)
    return grid, GeoReference(crs_obj, geo_tmp.transform, grid.shape, nodata, "float64", mask)


def read_raster_to_field(grid: RasterModelGrid, path, name: str, georef=None, dtype=None):
    """Read a raster aligned with ``grid`` and add it as the node field ``name``.

    The raster must have the grid's shape and, when ``georef`` is given, the same
    transform (to 1e-6 of a pixel); for a grid on a window of a larger DEM
    (``georef.source``) a raster on the whole DEM's grid is read over the window.
    Nodata pixels become 0. Used for release thickness rasters, screen masks and
    parameter maps.

    Returns
    -------
    numpy.ndarray
        The new field.
    """
    path = Path(path)
    if path.suffix.lower() == ".asc":
        other, geo = _read_esri_ascii(path, "_tmp", None)
        values = other.at_node["_tmp"]
        transform = geo.transform
        src_ = None if georef is None else georef.source
        if (
            src_ is not None
            and other.shape == tuple(src_[1])
            and (transform.almost_equals(src_[0], precision=1e-6 * georef.spacing))
        ):  # on the whole DEM's grid: the grid's window of it (node rows south first)
            (h, _), r0, c0 = src_[1], src_[2], src_[3]
            nr, nc = georef.shape
            values = values.reshape(other.shape)[h - r0 - nr : h - r0, c0 : c0 + nc].reshape(-1)
            transform = georef.transform
    else:
        with rasterio.open(path) as src:
            _check_transform(src.transform, path)
            src_ = None if georef is None else georef.source
            if (
                src_ is not None
                and (src.height, src.width) == tuple(src_[1])
                and (src.transform.almost_equals(src_[0], precision=1e-6 * georef.spacing))
            ):  # a raster on the whole DEM's grid: the grid's window of it
                win = Window(src_[3], src_[2], *georef.shape[::-1])
                data = src.read(1, window=win)
                transform = src.window_transform(win)
            else:
                data = src.read(1)
                transform = src.transform
            values = np.flipud(data).reshape(-1).astype(np.float64)
            mask = _nodata_mask(values, src.nodata)
            values[mask] = 0.0
    if tuple(np.shape(values)) != (grid.number_of_nodes,):
        raise TerrainFormatError(
            f"{path}: raster has {np.size(values)} pixels, grid has {grid.number_of_nodes}"
            " nodes; it must be on the DEM's grid"
        )
    if georef is not None:
        tol = 1e-6 * georef.spacing
        if not transform.almost_equals(georef.transform, precision=tol):
            raise TerrainFormatError(
                f"{path}: transform {transform} differs from the DEM's {georef.transform}"
            )
    if dtype is not None:
        values = values.astype(dtype)
    return grid.add_field(name, values, at="node", clobber=True)


def atomic_path(path):
    """Context manager giving a temporary path that replaces ``path`` on success.

    Nothing half-written is ever left at ``path``: the file appears only once
    the block finished without exception.
    """
    return _AtomicPath(Path(path))


class _AtomicPath:
    def __init__(self, path: Path):
        self.path = path

    def __enter__(self):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(
            prefix=f".{self.path.name}.", suffix=".part", dir=self.path.parent
        )
        os.close(fd)
        os.unlink(tmp)
        self.tmp = Path(tmp)
        return self.tmp

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            os.replace(self.tmp, self.path)
        elif self.tmp.exists():
            self.tmp.unlink()
        return False


def _node_values(grid, field_or_values):
    if isinstance(field_or_values, str):
        return grid.at_node[field_or_values]
    values = np.asarray(field_or_values)
    if values.shape != (grid.number_of_nodes,):
        raise ValueError(
            f"values must have one entry per node ({grid.number_of_nodes}), got {values.shape}"
        )
    return values


def write_geotiff(
    grid: RasterModelGrid,
    field_or_values,
    path,
    georef: GeoReference | None = None,
    dtype: str | None = None,
    nodata=None,
    mask_closed: bool = True,
    compress: str = "deflate",
):
    """Write a node field as a single-band GeoTIFF with the DEM's CRS and transform.

    Parameters
    ----------
    grid : RasterModelGrid
    field_or_values : str or array_like
        Node field name, or an array with one value per node.
    path : str or path-like
        Output file; written atomically.
    georef : GeoReference, optional
        Georeferencing (from :func:`read_dem`); default: built from the grid with
        no CRS.
    dtype : str, optional
        Output data type (default: ``georef.dtype``).
    nodata : float, optional
        Nodata value (default: ``georef.nodata``, else -9999 for float output).
    mask_closed : bool
        Write nodata at the DEM's nodata nodes and at other CLOSED nodes.
    compress : str
        GeoTIFF compression (deterministic; default deflate).
    """
    values = _node_values(grid, field_or_values)
    if georef is None:
        georef = GeoReference.from_grid(grid)
    if tuple(georef.shape) != tuple(grid.shape):
        raise ValueError(f"georef shape {georef.shape} differs from grid shape {grid.shape}")
    dtype = np.dtype(dtype or georef.dtype).name
    if nodata is None:
        nodata = georef.nodata
    if nodata is None and np.issubdtype(np.dtype(dtype), np.floating):
        nodata = -9999.0
    out = np.array(values, dtype=np.float64 if dtype.startswith("float") else values.dtype)
    if mask_closed and nodata is not None:
        closed = grid.status_at_node == NodeStatus.CLOSED
        if georef.nodata_mask is not None:
            closed = closed | georef.nodata_mask
        out = out.copy()
        out[closed] = nodata
    rows = np.flipud(out.reshape(grid.shape)).astype(dtype)
    profile = dict(
        driver="GTiff",
        width=grid.shape[1],
        height=grid.shape[0],
        count=1,
        dtype=dtype,
        crs=georef.crs,
        transform=georef.transform,
        nodata=nodata,
        compress=compress,
    )
    with atomic_path(path) as tmp:
        with rasterio.open(tmp, "w", **profile) as dst:
            dst.write(rows, 1)


def write_esri_ascii(grid, name: str, path, georef: GeoReference | None = None):
    """Write a node field as ESRI ASCII (``xllcenter`` header), plus a ``.prj`` for a CRS."""
    text = esri_ascii.dump(grid, at="node", name=name)
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    if georef is not None and georef.crs is not None:
        with atomic_path(path.with_suffix(".prj")) as tmp:
            tmp.write_text(georef.crs.to_wkt())


def node_fields_to_dataset(
    grid: RasterModelGrid,
    names: Iterable[str] | None = None,
    georef: GeoReference | None = None,
    time: float | None = None,
    attrs: dict | None = None,
) -> xr.Dataset:
    """Build a CF-style ``xarray.Dataset`` of node fields on ``x``/``y`` coordinates.

    Each field becomes a ``(y, x)`` variable (``(time, y, x)`` when ``time`` is
    given) with its Landlab units, a ``grid_mapping`` pointing at a
    ``spatial_ref`` variable that carries the CRS as WKT (``crs_wkt`` and
    ``spatial_ref`` attributes, readable by GDAL, QGIS and rioxarray).

    Examples
    --------
    >>> from landlab import RasterModelGrid
    >>> g = RasterModelGrid((3, 4), xy_spacing=2.0)
    >>> _ = g.add_ones("topographic__elevation", at="node", units="m")
    >>> ds = node_fields_to_dataset(g, ["topographic__elevation"], time=5.0)
    >>> ds["topographic__elevation"].dims
    ('time', 'y', 'x')
    >>> ds["topographic__elevation"].attrs["units"]
    'm'
    >>> ds.x.values
    array([0., 2., 4., 6.])
    """
    nrows, ncols = grid.shape
    if names is None:
        names = [n for n in grid.at_node.keys() if np.ndim(grid.at_node[n]) == 1]
    x = np.asarray(grid.x_of_node[:ncols], dtype=np.float64)
    y = np.asarray(grid.y_of_node[::ncols], dtype=np.float64)
    coords = {
        "x": ("x", x, {"standard_name": "projection_x_coordinate", "units": "m"}),
        "y": ("y", y, {"standard_name": "projection_y_coordinate", "units": "m"}),
    }
    data_vars = {}
    crs = georef.crs if georef is not None else None
    for name in names:
        values = np.asarray(grid.at_node[name]).reshape(nrows, ncols)
        units = grid.at_node.units.get(name, None) if hasattr(grid.at_node, "units") else None
        var_attrs = {"long_name": name.replace("__", " ").replace("_", " ")}
        if units not in (None, "?", "-"):
            var_attrs["units"] = units
        elif units == "-":
            var_attrs["units"] = "1"
        if crs is not None:
            var_attrs["grid_mapping"] = "spatial_ref"
        if time is None:
            data_vars[name] = (("y", "x"), values.copy(), var_attrs)
        else:
            data_vars[name] = (("time", "y", "x"), values[np.newaxis].copy(), var_attrs)
    if time is not None:
        coords["time"] = (
            "time",
            np.array([float(time)]),
            {"units": "s", "long_name": "time"},
        )
    ds = xr.Dataset(data_vars=data_vars, coords=coords, attrs=dict(attrs or {}))
    ds.attrs.setdefault("Conventions", "CF-1.8")
    if crs is not None:
        wkt = crs.to_wkt()
        ds["spatial_ref"] = xr.DataArray(np.int32(0), attrs={"crs_wkt": wkt, "spatial_ref": wkt})
    return ds


def write_netcdf(ds: xr.Dataset, path, engine: str = "netcdf4") -> None:
    """Write a dataset to netCDF atomically (never a half-written file)."""
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, engine=engine)
