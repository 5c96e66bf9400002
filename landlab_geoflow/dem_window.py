"""The DEM window of a run: read only the part of a large DEM that the flow reaches.

A regional DEM (tens of millions of cells) with a small release needs neither a Landlab
grid nor node fields over all of it. With ``[dem] window = "auto"`` (the default) a
GeoTIFF DEM of more than :data:`AUTO_MIN_NODES` nodes is read over a window: the
release's bounding box (found by scanning the release rasters block by block, or from
the polygon's vertices) grown by ``[dem] window_margin`` (at least ``2 GUARD_NODES``
cells) on every side and clipped to the DEM. Every other raster on the DEM's grid
(release, screen, parameter maps) is read over the same window. ``"release"`` does
the same at any size, ``"full"`` never.

The run watches the window (:class:`WindowGuard`): once the flow's active node block
comes within :data:`GUARD_NODES` nodes of a window edge that is not an edge of the DEM,
it stops with :class:`WindowTooSmall`, and :func:`~landlab_geoflow.model_setup.run_config`
starts the run again with the margin doubled (up to the whole DEM). A finished run
therefore never felt the window's edges: its outputs are those of the whole DEM, on the
window's grid (georeferenced GeoTIFFs covering the window).

Examples
--------
>>> grow_window((10, 20, 30, 40), margin_cells=5, shape=(100, 45))
(5, 25, 25, 45)
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

__all__ = [
    "AUTO_MIN_NODES",
    "GUARD_NODES",
    "WindowGuard",
    "WindowTooSmall",
    "choose_window",
    "grow_window",
    "margin_used",
    "window_edges",
]

#: DEMs of more nodes than this are read over a window by ``[dem] window = "auto"``.
AUTO_MIN_NODES = 4_000_000
#: The flow may come this many nodes near an inner window edge before the run restarts.
GUARD_NODES = 10


class WindowTooSmall(Exception):
    """The flow reached an inner edge of the DEM window (``time`` s, ``side``)."""

    def __init__(self, time, side):
        super().__init__(f"the flow reached the DEM window's {side} edge at t = {time:.6g} s")
        self.time, self.side = time, side


def grow_window(box, margin_cells, shape):
    """``box`` (row0, row1, col0, col1; end exclusive, raster rows north first) grown
    by ``margin_cells`` on every side and clipped to ``shape``."""
    r0, r1, c0, c1 = box
    m = int(margin_cells)
    return (max(r0 - m, 0), min(r1 + m, shape[0]), max(c0 - m, 0), min(c1 + m, shape[1]))


def _raster_box(path: Path):
    """Bounding box (rows north first, end exclusive) of a raster's positive pixels,
    scanned block by block; ``(shape, transform, box or None)``."""
    import rasterio

    box = None
    with rasterio.open(path) as src:
        nodata = src.nodata
        for _, win in src.block_windows(1):
            data = src.read(1, window=win)
            pos = np.isfinite(data) & (data > 0)
            if nodata is not None and np.isfinite(nodata):
                pos &= data != np.asarray(nodata, dtype=data.dtype)
            if not pos.any():
                continue
            rows, cols = np.nonzero(pos.any(axis=1))[0], np.nonzero(pos.any(axis=0))[0]
            b = (win.row_off + rows[0], win.row_off + rows[-1] + 1,
                 win.col_off + cols[0], win.col_off + cols[-1] + 1)  # fmt: skip
            box = b if box is None else (min(box[0], b[0]), max(box[1], b[1]),
                                         min(box[2], b[2]), max(box[3], b[3]))  # fmt: skip
        return (src.height, src.width), src.transform, box


def _polygon_box(polygons, transform, shape):
    """Bounding box (rows north first) of the pixels the polygons' vertices fall in."""
    xy = np.concatenate([r[:, :2] for p in polygons for r in p])
    inv = ~transform
    cols, rows = inv @ (xy[:, 0], xy[:, 1])
    r0, r1 = int(math.floor(rows.min())), int(math.floor(rows.max())) + 1
    c0, c1 = int(math.floor(cols.min())), int(math.floor(cols.max())) + 1
    return (max(r0, 0), min(r1, shape[0]), max(c0, 0), min(c1, shape[1]))


def margin_used(margin, spacing):
    """The margin (m) a window gets for a requested ``margin``: at least
    ``2 GUARD_NODES`` cells of ``spacing``.

    >>> margin_used(10.0, 2.0), margin_used(1000.0, 5.0)
    (40.0, 1000.0)
    """
    return max(math.ceil(margin / spacing), 2 * GUARD_NODES) * spacing


def choose_window(cfg, margin=None):
    """The window ``(row_off, col_off, nrows, ncols)`` of ``cfg``'s DEM to read, or None
    for the whole DEM. ``margin`` (m) overrides ``[dem] window_margin``."""
    import rasterio
    import rasterio.errors

    from .config import release_mode
    from .model_inputs import read_geojson_polygons

    mode = cfg.get("dem.window")
    dem = Path(cfg.get("dem.path"))
    if mode == "full" or dem.suffix.lower() == ".asc" or cfg.get("dem.bounds") is not None:
        return None
    with rasterio.open(dem) as src:
        shape, transform, crs = (src.height, src.width), src.transform, src.crs
    if mode == "auto" and shape[0] * shape[1] <= AUTO_MIN_NODES:
        return None
    if cfg.get("dem.crs"):  # the DEM's CRS as the run reads it
        from rasterio.crs import CRS

        try:
            crs = CRS.from_user_input(cfg.get("dem.crs"))
        except Exception:  # noqa: BLE001 - unreadable: the whole-DEM path reports it
            return None
    rel = release_mode(cfg)
    keys = {"rasters": ("release.solid_thickness", "release.water_thickness"),
            "thickness_raster": ("release.thickness",), "mask": ("release.mask",)}  # fmt: skip
    box = None
    if rel == "polygon":
        box = _polygon_box(read_geojson_polygons(cfg, "release.polygon", crs), transform, shape)
    else:
        for key in keys[rel]:
            try:
                r_shape, r_transform, b = _raster_box(Path(cfg.get(key)))
            except (OSError, ValueError, rasterio.errors.RasterioError):
                return None  # unreadable: the whole-DEM path reports it under its key
            if r_shape != shape or not r_transform.almost_equals(transform, 1e-6 * transform.a):
                return None  # not on the DEM's grid: read as a whole, refused there
            if b is not None:
                box = b if box is None else (min(box[0], b[0]), max(box[1], b[1]),
                                             min(box[2], b[2]), max(box[3], b[3]))  # fmt: skip
    if box is None or box[0] >= box[1] or box[2] >= box[3]:
        return None  # no release inside the DEM: the whole-DEM path says so
    m = cfg.get("dem.window_margin") if margin is None else margin
    cells = round(margin_used(m, transform.a) / transform.a)  # room before the guard
    r0, r1, c0, c1 = grow_window(box, cells, shape)
    if (r0, r1, c0, c1) == (0, shape[0], 0, shape[1]):
        return None
    return (r0, c0, r1 - r0, c1 - c0)


def window_edges(georef) -> dict:
    """Which sides of a windowed grid are inner edges (not edges of the DEM): keys
    ``south``, ``north``, ``west``, ``east`` (grid sense: row 0 is south)."""
    if georef.source is None:
        return {}
    _, (h, w), r0, c0 = georef.source
    nr, nc = georef.shape
    return {"north": r0 > 0, "south": r0 + nr < h, "west": c0 > 0, "east": c0 + nc < w}


class WindowGuard:
    """Stops a run (:class:`WindowTooSmall`) whose flow comes within
    :data:`GUARD_NODES` nodes of an inner window edge; called after every step."""

    def __init__(self, flow, edges):
        self.flow, self.edges = flow, {k for k, v in edges.items() if v}

    def __call__(self, t=None):
        f = self.flow
        if not self.edges or f.solid_particles.size + f.water_particles.size == 0:
            return
        rows, cols = self.flow.active_window
        nr, nc = self.flow.grid.shape
        g = GUARD_NODES
        near = {"south": rows.start < g, "north": rows.stop > nr - g,
                "west": cols.start < g, "east": cols.stop > nc - g}  # fmt: skip
        for side in sorted(self.edges):
            if near[side]:
                raise WindowTooSmall(self.flow.elapsed_time, side)
