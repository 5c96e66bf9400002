"""The inputs of a configured run: DEM, release, screen mask and thalweg, checked and hashed.

:func:`prepare_inputs` reads the DEM of a :class:`~landlab_geoflow.config.RunConfig`,
builds the release fields (``debris_flow__release_solid_thickness`` /
``_water_thickness``) from rasters, a mask or a GeoJSON polygon, reads the
optional screen mask and thalweg, checks CRS, extent, sign and that some
release lies on open DEM nodes, crops to ``dem.bounds`` and hashes every input
file (sha256). Every problem is a :class:`~landlab_geoflow.config.ConfigError`
naming the key.

Examples
--------
>>> sq = [[[0, 0], [4, 0], [4, 4], [0, 4], [0, 0]]]
>>> points_in_polygons([0.5, 3.0, 5.0], [0.5, 3.0, 1.0], [sq]).astype(int).tolist()
[1, 1, 0]
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from landlab import NodeStatus

from .config import RunConfig, validate_release
from .config import one_line as _one_line
from .dem_window import choose_window, margin_used
from .parameters import raster_fields
from .particles import RELEASE_SOLID, RELEASE_WATER

__all__ = [
    "Inputs",
    "points_in_polygons",
    "prepare_inputs",
    "read_geojson_polygons",
    "read_thalweg",
    "sha256",
]


def sha256(path) -> str:
    """Hex sha256 of a file."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


@dataclass
class Inputs:
    """The grid and everything read from the input files."""

    grid: object
    georef: object
    release_mask: np.ndarray
    files: dict = field(default_factory=dict)  # role -> {"path", "sha256"}
    thalweg: np.ndarray | None = None  # (n, 3): x, y, s
    notes: dict = field(default_factory=dict)


def _raster_crs(path: Path):
    import rasterio

    if path.suffix.lower() == ".asc":
        prj = path.with_suffix(".prj")
        if prj.exists():
            from rasterio.crs import CRS

            return CRS.from_wkt(prj.read_text())
        return None
    with rasterio.open(path) as src:
        return src.crs


def _read_aligned(cfg: RunConfig, key: str, grid, georef, name: str, dtype=None):
    """Read a raster on the DEM's grid into node field ``name``; ConfigError otherwise."""
    from rasterio.errors import RasterioError

    from .terrain_io import TerrainFormatError, read_raster_to_field

    path = cfg.get(key)
    try:
        crs = _raster_crs(path)
    except (RasterioError, OSError, ValueError) as e:
        raise cfg.error(key, f"cannot read raster {path}: {_one_line(e)}") from None
    if crs is not None and georef.crs is not None and crs != georef.crs:
        raise cfg.error(
            key, f"CRS of {path.name} ({_crs_name(crs)}) differs from the DEM's "
            f"({_crs_name(georef.crs)}); reproject it onto the DEM's grid",
        )  # fmt: skip
    try:
        values = read_raster_to_field(grid, path, name, georef, dtype=dtype)
    except TerrainFormatError as e:
        raise cfg.error(key, f"not on the DEM's grid: {_one_line(e)}") from None
    except (RasterioError, OSError, ValueError) as e:
        raise cfg.error(key, f"cannot read raster {path}: {_one_line(e)}") from None
    return values


def _crs_name(crs) -> str:
    epsg = crs.to_epsg()
    return f"EPSG:{epsg}" if epsg else crs.to_string()[:60]


def points_in_polygons(x, y, polygons) -> np.ndarray:
    """Flag points inside any polygon (exterior ring minus holes).

    Parameters
    ----------
    x, y : array_like
        Point coordinates.
    polygons : list of list of rings
        Each polygon is ``[exterior, hole, ...]``, a ring an (n, 2) array.

    Examples
    --------
    >>> sq = [[[0, 0], [4, 0], [4, 4], [0, 4], [0, 0]], [[1, 1], [2, 1], [2, 2], [1, 2]]]
    >>> points_in_polygons([0.5, 1.5, 3.0, 5.0], [0.5, 1.5, 3.0, 1.0], [sq]).tolist()
    [True, False, True, False]
    """
    from matplotlib.path import Path as MplPath

    pts = np.column_stack([np.asarray(x, float), np.asarray(y, float)])
    inside = np.zeros(len(pts), dtype=bool)
    for rings in polygons:
        ext = MplPath(np.asarray(rings[0], float)[:, :2])
        sel = ext.contains_points(pts)
        for hole in rings[1:]:
            sel &= ~MplPath(np.asarray(hole, float)[:, :2]).contains_points(pts)
        inside |= sel
    return inside


def read_geojson_polygons(cfg: RunConfig, key: str, dem_crs):
    """Polygons (lists of rings) of a GeoJSON file; ConfigError for anything else."""
    path = cfg.get(key)
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise cfg.error(key, f"cannot read GeoJSON {path}: {_one_line(e)}") from None
    crs_name = (
        (((doc.get("crs") or {}).get("properties") or {}).get("name"))
        if isinstance(doc, dict)
        else None
    )
    if crs_name and dem_crs is not None:
        from rasterio.crs import CRS

        try:
            other = CRS.from_user_input(crs_name.replace("urn:ogc:def:crs:", "").replace("::", ":"))
        except Exception:  # noqa: BLE001 - any unreadable CRS is reported the same way
            raise cfg.error(key, f"unreadable CRS {crs_name!r} in {path.name}") from None
        if other != dem_crs:
            raise cfg.error(
                key, f"CRS of {path.name} ({_crs_name(other)}) differs from the DEM's "
                f"({_crs_name(dem_crs)})",
            )  # fmt: skip
    geoms = []

    def collect(obj):
        if not isinstance(obj, dict):
            return
        t = obj.get("type")
        if t == "FeatureCollection":
            for f in obj.get("features", []):
                collect(f)
        elif t == "Feature":
            collect(obj.get("geometry"))
        elif t == "GeometryCollection":
            for g in obj.get("geometries", []):
                collect(g)
        elif t == "Polygon":
            geoms.append(obj.get("coordinates"))
        elif t == "MultiPolygon":
            geoms.extend(obj.get("coordinates") or [])
        elif t is not None:
            raise cfg.error(key, f"{path.name}: geometry {t!r} is not a Polygon or MultiPolygon")

    collect(doc)
    try:
        polys = [[np.asarray(r, dtype=float) for r in p] for p in geoms if p]
        ok = polys and all(r.ndim == 2 and r.shape[0] >= 3 and r.shape[1] >= 2 for p in polys
                           for r in p)  # fmt: skip
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise cfg.error(key, f"{path.name}: no valid Polygon/MultiPolygon coordinates")
    return polys


def read_thalweg(cfg: RunConfig, key: str = "runout.thalweg") -> np.ndarray:
    """(n, 3) array x, y, s of a thalweg CSV (columns x_m, y_m, optional s_m)."""
    path = cfg.get(key)
    try:
        import csv

        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
        x = np.array([float(r["x_m"]) for r in rows])
        y = np.array([float(r["y_m"]) for r in rows])
        if rows and "s_m" in rows[0]:
            s = np.array([float(r["s_m"]) for r in rows])
        else:
            s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    except (OSError, KeyError, ValueError, TypeError) as e:
        raise cfg.error(key, f"cannot read thalweg CSV {path} (x_m, y_m[, s_m]): {e}") from None
    if len(x) < 2:
        raise cfg.error(key, f"{path.name}: a thalweg needs at least two points")
    return np.column_stack([x, y, s])


def prepare_inputs(cfg: RunConfig, window_margin=None) -> Inputs:
    """Read the DEM and build the release, screen and thalweg of ``cfg``.

    Raises
    ------
    ConfigError
        Unreadable DEM or rasters, CRS or extent mismatch, negative thickness,
        release outside the DEM or entirely on nodata.

    A large GeoTIFF DEM is read over a window around the release
    (:mod:`~landlab_geoflow.dem_window`); ``window_margin`` (m) overrides
    ``[dem] window_margin``. The window is in ``notes["dem_window"]``.
    """
    from rasterio.crs import CRS
    from rasterio.errors import RasterioError

    from .terrain_io import TerrainFormatError, read_dem

    files = {"config": cfg.path}
    dem_path = cfg.get("dem.path")
    window = None
    try:
        window = choose_window(cfg, window_margin)
        grid, georef = read_dem(dem_path, window=window)
    except FileNotFoundError:
        raise cfg.error("dem.path", f"DEM not found: {dem_path}") from None
    except (TerrainFormatError, RasterioError, OSError, ValueError) as e:
        raise cfg.error("dem.path", f"cannot read DEM {dem_path}: {_one_line(e)}") from None
    files["dem"] = dem_path
    if dem_path.suffix.lower() == ".asc" and dem_path.with_suffix(".prj").exists():
        files["dem_prj"] = dem_path.with_suffix(".prj")
    if cfg.get("dem.crs"):
        try:
            crs = CRS.from_user_input(cfg.get("dem.crs"))
        except Exception as e:  # noqa: BLE001 - rasterio raises several types
            raise cfg.error("dem.crs", f"not a CRS: {_one_line(e)}") from None
        georef = dataclasses.replace(georef, crs=crs)
    open_nodes = grid.status_at_node != NodeStatus.CLOSED
    if not open_nodes.any():
        raise cfg.error("dem.path", f"{dem_path.name}: every DEM node is nodata")

    mode = validate_release(cfg)
    r = cfg["release"]
    area = grid.dx * grid.dy
    n = grid.number_of_nodes
    notes = {"release_mode": mode}
    if window is not None:
        _, (h, w), r0, c0 = georef.source
        notes["dem_window"] = {"row_off": int(r0), "col_off": int(c0), "rows": int(window[2]),
                               "cols": int(window[3]), "dem_rows": int(h), "dem_cols": int(w),
                               "margin_m": margin_used(cfg.get("dem.window_margin")
                                                       if window_margin is None
                                                       else float(window_margin),
                                                       georef.spacing)}  # fmt: skip
    if mode == "rasters":
        hs = _read_aligned(cfg, "release.solid_thickness", grid, georef, RELEASE_SOLID).copy()
        hw = _read_aligned(cfg, "release.water_thickness", grid, georef, RELEASE_WATER).copy()
        files["release_solid_thickness"] = r["solid_thickness"]
        files["release_water_thickness"] = r["water_thickness"]
        _no_negative(cfg, "release.solid_thickness", hs)
        _no_negative(cfg, "release.water_thickness", hw)
    elif mode == "thickness_raster":
        h = _read_aligned(cfg, "release.thickness", grid, georef, "_release_thickness").copy()
        grid.at_node.pop("_release_thickness")
        files["release_thickness"] = r["thickness"]
        _no_negative(cfg, "release.thickness", h)
        hs, hw = h * r["solid_volume_fraction"], h * (1.0 - r["solid_volume_fraction"])
    else:
        if mode == "mask":
            m = _read_aligned(cfg, "release.mask", grid, georef, "_release_mask").copy()
            grid.at_node.pop("_release_mask")
            inside = m > 0
            files["release_mask"] = r["mask"]
        else:
            polys = read_geojson_polygons(cfg, "release.polygon", georef.crs)
            inside = points_in_polygons(grid.x_of_node, grid.y_of_node, polys)
            files["release_polygon"] = r["polygon"]
        key = f"release.{mode}"
        if not inside.any():
            raise cfg.error(key, "the release lies outside the DEM (no node centre inside)")
        inside &= open_nodes
        if not inside.any():
            raise cfg.error(key, "the release lies entirely on DEM nodata")
        hs, hw = np.zeros(n), np.zeros(n)
        if r["solid_volume"] is not None:
            a = inside.sum() * area
            hs[inside], hw[inside] = r["solid_volume"] / a, r["water_volume"] / a
        else:
            hs[inside] = r["thickness"] * r["solid_volume_fraction"]
            hw[inside] = r["thickness"] * (1.0 - r["solid_volume_fraction"])
        notes["release_area_m2"] = float(inside.sum() * area)
    hs, hw = hs * r["volume_scale"], hw * r["volume_scale"]
    total = hs + hw
    on_nodata = (total > 0) & ~open_nodes
    hs[~open_nodes] = 0.0
    hw[~open_nodes] = 0.0
    release = (hs + hw) > 0.0
    if not release.any():
        key = {"rasters": "release.solid_thickness", "thickness_raster": "release.thickness"}.get(
            mode, f"release.{mode}"
        )
        why = "entirely on DEM nodata" if on_nodata.any() else "zero everywhere (or off the DEM)"
        raise cfg.error(key, f"the release is {why}")
    notes["release_nodes_on_nodata"] = int(on_nodata.sum())
    grid.add_field(RELEASE_SOLID, hs, at="node", units="m", clobber=True)
    grid.add_field(RELEASE_WATER, hw, at="node", units="m", clobber=True)

    for key, field_name in raster_fields().items():  # parameters given as rasters
        if isinstance(cfg.get(key), Path):
            _read_aligned(cfg, key, grid, georef, field_name)
            files[f"{key.partition('.')[2]}_map"] = cfg.get(key)
    if cfg.get("screen.mask") is not None:
        _read_aligned(cfg, "screen.mask", grid, georef, "drainage_screen__mask", dtype=np.uint8)
        files["screen_mask"] = cfg.get("screen.mask")
    thalweg = None
    if cfg.get("runout.thalweg") is not None:
        thalweg = read_thalweg(cfg)
        files["thalweg"] = cfg.get("runout.thalweg")
    if cfg.get("dem.bounds") is not None:
        grid, georef, release = _crop(cfg, grid, georef, release)
    hashed = {k: {"path": str(p), "sha256": sha256(p)} for k, p in files.items()}
    return Inputs(grid, georef, release, hashed, thalweg, notes)


def _crop(cfg, grid, georef, release):
    """The sub-grid of the nodes inside ``dem.bounds``, with every node field and status."""
    from affine import Affine
    from landlab import RasterModelGrid

    xmin, ymin, xmax, ymax = cfg.get("dem.bounds")
    nrows, ncols = grid.shape
    xs, ys = grid.x_of_node[:ncols], grid.y_of_node[::ncols]
    cols = np.flatnonzero((xs >= xmin) & (xs <= xmax))
    rows = np.flatnonzero((ys >= ymin) & (ys <= ymax))
    if len(cols) < 3 or len(rows) < 3:
        raise cfg.error(
            "dem.bounds", f"the window holds fewer than 3 x 3 DEM nodes ({georef.bounds})"
        )
    r0, r1, c0, c1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
    sub = RasterModelGrid((r1 - r0, c1 - c0), xy_spacing=grid.dx, xy_of_lower_left=(xs[c0], ys[r0]))

    def cut(values):
        return np.asarray(values).reshape(nrows, ncols)[r0:r1, c0:c1].reshape(-1).copy()

    for name in list(grid.at_node):
        units = grid.at_node.units.get(name) if hasattr(grid.at_node, "units") else None
        sub.add_field(name, cut(grid.at_node[name]), at="node", units=units or "?")
    sub.status_at_node[:] = cut(grid.status_at_node)
    new_release = cut(release)
    if not new_release.any():
        raise cfg.error("dem.bounds", "the window holds none of the release")
    if new_release.sum() < release.sum():
        raise cfg.error("dem.bounds", "the window cuts the release; enlarge it")
    d = grid.dx
    transform = Affine(d, 0.0, xs[c0] - 0.5 * d, 0.0, -d, ys[r1 - 1] + 0.5 * d)
    mask = None if georef.nodata_mask is None else cut(georef.nodata_mask)
    geo = dataclasses.replace(georef, transform=transform, shape=sub.shape, nodata_mask=mask)
    return sub, geo, new_release


def _no_negative(cfg, key, values):
    if np.nanmin(values) < 0.0:
        raise cfg.error(
            key, f"negative thickness in {cfg.get(key).name} (min {np.nanmin(values):g} m)"
        )
    if not np.all(np.isfinite(values)):
        raise cfg.error(key, f"non-finite thickness in {cfg.get(key).name}")
