"""From a :class:`~landlab_geoflow.config.RunConfig` to a finished run.

Three steps, each usable alone:

* :func:`prepare_inputs` reads the DEM, builds the release fields
  (``debris_flow__release_solid_thickness`` / ``_water_thickness``) from
  rasters, a mask or a GeoJSON polygon, reads the optional screen mask and
  thalweg, checks CRS, extent, sign and that some release lies on open DEM
  nodes, and hashes every input file (sha256);
* :func:`build_components` builds ``SPHTwoPhaseFlow`` and, as the config asks,
  ``Dewatering``, ``PoreConsolidation`` and ``DrainageScreen`` (imported
  lazily; a missing module is a :class:`~landlab_geoflow.config.ConfigError`);
* :func:`run_config` runs them with :func:`~landlab_geoflow.driver.run_coupled`
  (order flow, dewatering, pore, screen), tracks the running maximum of
  ``debris_flow__pore_pressure_ratio`` when that field exists, and returns a
  :class:`~landlab_geoflow.cases.result.CaseResult` whose ``summary`` holds the
  volumes, the runout and the timings.

Runout (``summary["runout_m"]``) is measured on the footprint of the flow: the
nodes whose ``debris_flow__maximum_depth`` exceeds ``runout.depth_threshold``.
With a thalweg (``runout.thalweg``) each footprint node is projected on the
nearest point of the thalweg polyline; the runout is the largest
along-thalweg distance of the footprint minus the smallest along-thalweg
distance of the release (its upstream end). Without a thalweg it is the
largest horizontal distance from a footprint node to the nearest release node.

Examples
--------
>>> import numpy as np
>>> from landlab import RasterModelGrid
>>> g = RasterModelGrid((3, 6), xy_spacing=10.0)
>>> release = np.zeros(18, dtype=bool); release[6] = True
>>> depth = np.zeros(18); depth[6:10] = 1.0
>>> runout_distance(g, depth, release, threshold=0.1)
30.0
>>> thalweg = np.array([[0.0, 10.0, -5.0], [100.0, 10.0, 95.0]])
>>> runout_distance(g, depth, release, threshold=0.1, thalweg=thalweg)
30.0
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from landlab import NodeStatus

from .config import RunConfig, output_times, validate_release
from .driver import DEFAULT_SNAPSHOT_FIELDS, run_coupled

__all__ = [
    "Inputs",
    "prepare_inputs",
    "build_components",
    "check_components",
    "run_config",
    "runout_distance",
    "sha256",
    "points_in_polygons",
]

RELEASE_SOLID = "debris_flow__release_solid_thickness"
RELEASE_WATER = "debris_flow__release_water_thickness"
PORE_RATIO = "debris_flow__pore_pressure_ratio"
MAX_PORE_RATIO = "debris_flow__maximum_pore_pressure_ratio"

#: config key -> (module, class) of the optional process components.
COMPONENT_MODULES = {
    "model.dewatering": ("landlab_geoflow.dewatering", "Dewatering"),
    "model.consolidation": ("landlab_geoflow.pore_consolidation", "PoreConsolidation"),
    "screen.mask": ("landlab_geoflow.drainage_screen", "DrainageScreen"),
}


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


# ----------------------------------------------------------------- inputs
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


def _one_line(e) -> str:
    return " ".join(str(e).split())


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


def prepare_inputs(cfg: RunConfig) -> Inputs:
    """Read the DEM and build the release, screen and thalweg of ``cfg``.

    Raises
    ------
    ConfigError
        Unreadable DEM or rasters, CRS or extent mismatch, negative thickness,
        release outside the DEM or entirely on nodata.
    """
    from rasterio.crs import CRS
    from rasterio.errors import RasterioError

    from .terrain_io import TerrainFormatError, read_dem

    files = {"config": cfg.path}
    dem_path = cfg.get("dem.path")
    try:
        grid, georef = read_dem(dem_path)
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


# ------------------------------------------------------------- components
def _wanted(cfg: RunConfig) -> list[str]:
    keys = []
    if cfg.get("model.dewatering"):
        keys.append("model.dewatering")
    if cfg.get("model.consolidation"):
        keys.append("model.consolidation")
    if cfg.get("screen.mask") is not None:
        keys.append("screen.mask")
    return keys


def _component_class(cfg: RunConfig, key: str):
    module, cls = COMPONENT_MODULES[key]
    try:
        mod = importlib.import_module(module)
    except ModuleNotFoundError as e:
        if e.name != module:
            raise
        off = "remove [screen]" if key == "screen.mask" else f"set {key} = false"
        raise cfg.error(
            key, f"the {cls} component ({module}) is not available in this installation; {off}"
        ) from None
    try:
        return getattr(mod, cls)
    except AttributeError:
        raise cfg.error(key, f"{module} has no {cls}") from None


def check_components(cfg: RunConfig) -> list[str]:
    """Import the process components ``cfg`` asks for; return their class names."""
    return [_component_class(cfg, k).__name__ for k in _wanted(cfg)]


def _construct(cfg, key, cls, grid, **kw):
    try:
        return cls(grid, **kw)
    except ValueError as e:
        raise cfg.error(key, f"{cls.__name__} rejected the parameters: {_one_line(e)}") from None


def build_components(cfg: RunConfig, grid) -> dict:
    """Build the flow and the process components of ``cfg`` on ``grid``.

    Returns
    -------
    dict
        ``flow`` plus, where switched on, ``dewatering``, ``pore``, ``screen``
        (insertion order = run order).
    """
    from .flow import SPHTwoPhaseFlow

    m, nu, mo = cfg["material"], cfg["numerics"], cfg["model"]
    kw = dict(
        solid_density=m["solid_density"],
        water_density=m["water_density"],
        basal_friction_angle=m["basal_friction_angle"],
        turbulence_coefficient=m["turbulence_coefficient"],
        manning_n=m["manning_n"],
        terminal_velocity=m["terminal_velocity"],
        drag_exponent=m["drag_exponent"],
        particle_spacing=nu["particle_spacing"],
        smoothing_ratio=nu["smoothing_ratio"],
        cfl=nu["cfl"],
        gravity=nu["gravity"],
        artificial_viscosity=nu["artificial_viscosity"],
        arrival_depth=nu["arrival_depth"],
        max_time_step=nu["max_time_step"],
        time_scheme=nu["time_scheme"],
        pressure_gravity=nu["pressure_gravity"],
        wall_correction=nu["wall_correction"],
    )
    classes = {k: _component_class(cfg, k) for k in _wanted(cfg)}
    try:
        flow = SPHTwoPhaseFlow(grid, **kw)
    except ValueError as e:
        raise cfg.error(
            "material", f"SPHTwoPhaseFlow rejected the parameters: {_one_line(e)}"
        ) from None
    comps = {"flow": flow}
    if "model.dewatering" in classes:
        comps["dewatering"] = _construct(
            cfg,
            "model.dewatering",
            classes["model.dewatering"],
            grid,
            flow=flow,
            min_porosity=m["min_porosity"],
            upper_layer_saturation=m["upper_layer_saturation"],
        )
    elif mo["closure"] == "two_layer":
        flow.set_closure(True, m["min_porosity"], m["upper_layer_saturation"])
    pore = None
    if "model.consolidation" in classes:
        pore = comps["pore"] = _construct(
            cfg,
            "model.consolidation",
            classes["model.consolidation"],
            grid,
            flow=flow,
            oedometric_modulus=m["oedometric_modulus"],
            consolidation_coefficient=m["consolidation_coefficient"],
            permeability=m["permeability"],
            n_levels=nu["consolidation_levels"],
            initial_pore_pressure_ratio=m["initial_pore_pressure_ratio"],
            scheme=nu["consolidation_scheme"],
        )
    if "screen.mask" in classes:
        comps["screen"] = _construct(
            cfg,
            "screen.mask",
            classes["screen.mask"],
            grid,
            flow=flow,
            pore=pore,
            screen_permeability=cfg.get("screen.permeability"),
        )
    return comps


# ----------------------------------------------------------------- runout
def runout_distance(grid, max_depth, release_mask, threshold, thalweg=None) -> float:
    """Runout (m) of the footprint ``max_depth > threshold`` (module docstring).

    Parameters
    ----------
    grid : RasterModelGrid
    max_depth : array_like
        Per-node maximum flow depth (m).
    release_mask : array_like of bool
        Release nodes.
    threshold : float
        Depth threshold (m).
    thalweg : (n, 3) array or None
        Thalweg polyline ``x, y, s`` (s: along-thalweg distance).
    """
    foot = np.asarray(max_depth) > threshold
    release = np.asarray(release_mask, dtype=bool)
    if not foot.any() or not release.any():
        return 0.0
    if thalweg is None:
        from scipy.ndimage import distance_transform_edt

        d = distance_transform_edt(~release.reshape(grid.shape), sampling=(grid.dy, grid.dx))
        return float(d.reshape(-1)[foot].max())
    return float(max(0.0, thalweg_distance_at_nodes(grid, thalweg, release)[foot].max()))


def thalweg_distance_at_nodes(grid, thalweg, release_mask) -> np.ndarray:
    """Distance (m) along the thalweg of every node, from the release's upstream end.

    Each node takes the along-thalweg distance of its nearest point on the
    polyline ``thalweg`` (``x, y, s`` rows), densified to a quarter cell; the
    origin is the smallest such distance over the release nodes.
    """
    from scipy.spatial import cKDTree

    xy, s = thalweg[:, :2], thalweg[:, 2]
    step = 0.25 * grid.dx
    pts, ss = [xy[:1]], [s[:1]]
    for i in range(len(xy) - 1):
        seg = np.hypot(*(xy[i + 1] - xy[i]))
        k = max(1, int(math.ceil(seg / step)))
        f = np.arange(1, k + 1) / k
        pts.append(xy[i] + f[:, None] * (xy[i + 1] - xy[i]))
        ss.append(s[i] + f * (s[i + 1] - s[i]))
    tree = cKDTree(np.concatenate(pts))
    sd = np.concatenate(ss)
    _, i_n = tree.query(np.column_stack([grid.x_of_node, grid.y_of_node]))
    d = sd[i_n]
    return d - d[np.asarray(release_mask, dtype=bool)].min()


# -------------------------------------------------------------------- run
def run_config(
    cfg: RunConfig,
    inputs: Inputs | None = None,
    progress: bool | None = None,
    threads: int | None = None,
):
    """Run ``cfg`` to its end time or deposition.

    Parameters
    ----------
    cfg : RunConfig
    inputs : Inputs, optional
        From :func:`prepare_inputs` (read here when omitted).
    progress : bool or None
        Progress bar (``None``: only when stderr is a terminal).
    threads : int or None
        Numba threads for the run (restored afterwards); None: as set (all cores by
        default). Results do not depend on it.

    Returns
    -------
    result : CaseResult
        ``summary`` holds the headline figures; ``components`` the components
        plus ``record`` (the :class:`~landlab_geoflow.driver.RunRecord`) and
        ``inputs``.
    """
    from .threads import numba_threads

    with numba_threads(threads) as n:
        result = _run(cfg, inputs, progress)
    result.summary["threads"] = n
    return result


def _run(cfg, inputs, progress):
    from .cases.result import CaseResult

    t_setup = time.perf_counter()
    if inputs is None:
        inputs = prepare_inputs(cfg)
    grid = inputs.grid
    comps = build_components(cfg, grid)
    flow = comps["flow"]
    v_s0, v_w0 = flow.solid_volume, flow.water_volume
    n_s0, n_w0 = flow.solid_particles.size, flow.water_particles.size
    setup_s = time.perf_counter() - t_setup

    max_ru = None

    def track(_t=None):
        nonlocal max_ru
        if PORE_RATIO in grid.at_node:
            if max_ru is None:
                max_ru = np.nan_to_num(np.asarray(grid.at_node[PORE_RATIO], dtype=float))
                return
            # only the flow's active window can change
            rs, cs = flow.active_window
            ru = np.nan_to_num(flow.window_view(PORE_RATIO))
            block = max_ru.reshape(grid.shape)[rs, cs]
            np.maximum(block, ru, out=block)

    track()
    fields = cfg.get("output.snapshot_fields")
    if fields is None:
        extra = (PORE_RATIO, "debris_flow__basal_excess_pore_pressure",
                 "debris_flow__peclet_number", "debris_flow__saturated_fraction",
                 "debris_flow__air_depth", "drainage_screen__drained_water_depth")  # fmt: skip
        fields = list(DEFAULT_SNAPSHOT_FIELDS) + list(extra)
    else:
        missing = [f for f in fields if f not in grid.at_node]
        if missing:
            raise cfg.error("output.snapshot_fields", f"no node field {missing[0]!r} in this run")
    run = cfg["run"]
    deposition = run["stop"] == "deposition"
    rec = run_coupled(
        flow,
        [c for k, c in comps.items() if k != "flow"],
        end_time=run["end_time"],
        output_times=output_times(cfg),
        kinetic_energy_fraction=run["kinetic_energy_fraction"] if deposition else None,
        quiet_duration=run["quiet_duration"],
        snapshot_fields=fields,
        georef=inputs.georef,
        progress=progress,
        on_step=track,
    )
    if max_ru is not None:
        grid.add_field(MAX_PORE_RATIO, max_ru, at="node", units="-", clobber=True)

    at = grid.at_node
    thr = cfg.get("runout.depth_threshold")
    area = grid.dx * grid.dy
    runout = runout_distance(grid, at["debris_flow__maximum_depth"], inputs.release_mask, thr,
                             inputs.thalweg)  # fmt: skip
    released = v_s0 + v_w0
    now = flow.solid_volume + flow.water_volume
    out = flow.outflow_solid_volume + flow.outflow_water_volume
    drained = float(getattr(comps.get("screen"), "drained_water_volume", 0.0) or 0.0)
    summary = {
        "name": cfg.name,
        "stop_reason": rec.stop_reason,
        "end_time_s": float(rec.end_time),
        "steps": int(rec.steps),
        "solid_particles": int(n_s0),
        "water_particles": int(n_w0),
        "released_solid_volume_m3": float(v_s0),
        "released_water_volume_m3": float(v_w0),
        "final_solid_volume_m3": float(flow.solid_volume),
        "final_water_volume_m3": float(flow.water_volume),
        "outflow_solid_volume_m3": float(flow.outflow_solid_volume),
        "outflow_water_volume_m3": float(flow.outflow_water_volume),
        "drained_water_volume_m3": drained,
        "volume_balance_error": float((now + out + drained - released) / released)
        if released > 0
        else 0.0,
        "runout_m": float(runout),
        "runout_method": "thalweg" if inputs.thalweg is not None else "distance_from_release",
        "runout_depth_threshold_m": float(thr),
        "inundated_area_m2": float(np.count_nonzero(at["debris_flow__maximum_depth"] > thr) * area),
        "deposit_area_m2": float(np.count_nonzero(at["debris_flow__depth"] > thr) * area),
        "max_depth_m": float(np.nanmax(at["debris_flow__maximum_depth"])),
        "max_speed_m_s": float(np.nanmax(at["debris_flow__maximum_speed"])),
        "max_impact_pressure_pa": float(np.nanmax(at["debris_flow__maximum_impact_pressure"])),
        "max_pore_pressure_ratio": None if max_ru is None else float(np.max(max_ru)),
        "setup_time_s": float(setup_s),
        "wall_time_s": float(rec.wall_time),
        "particle_steps": int(rec.particle_steps),
        "particle_steps_per_second": float(rec.particle_steps_per_second),
        "component_timings_s": {k: float(v) for k, v in flow.timings.items()},
        **inputs.notes,
    }
    comps = dict(comps, record=rec, inputs=inputs)
    return CaseResult(grid=grid, snapshots=rec.snapshots, summary=summary, components=comps)
