"""Hazard maps of an ensemble from its members' peak rasters (docs/ensembles.md).

* Exceedance probability of a peak field over a threshold, per cell: the fraction of
  the finished members whose ``FIELD.tif`` exceeds it there,
  ``P(x) = #{runs: f_r(x) > t} / #runs``. :class:`ExceedanceCounter` adds each member as
  it finishes (integer counts: the maps do not depend on the order the runs come in,
  so not on the number of workers) and holds one count raster per threshold.
* Mean and P10 / P50 / P90 of the maximum depth: :func:`depth_statistics` reads the
  members' rasters a block of rows at a time, members in sample order, so that memory
  stays about one raster (``rows_per_block = rows / members``) whatever the ensemble's
  size. Percentiles are numpy's linear ones.

Cells that are nodata in the DEM stay nodata (-9999) in every map. GeoTIFFs are float32
in the members' grid and CRS, written to a temporary name and renamed into place.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

__all__ = ["ExceedanceCounter", "NODATA", "depth_statistics", "read_raster", "write_raster"]

NODATA = -9999.0


def read_raster(path, window=None):
    """``(values, profile)`` of band 1 of a GeoTIFF, nodata as NaN (float64)."""
    import rasterio

    with rasterio.open(path) as src:
        v = src.read(1, window=window).astype(np.float64)
        nd = src.nodata
        profile = src.profile.copy()
    if nd is not None:
        v[v == nd] = np.nan
    return v, profile


def write_raster(path: Path, values: np.ndarray, profile: dict):
    """Write ``values`` (NaN as nodata) as a float32 GeoTIFF with ``profile``, atomically."""
    import rasterio

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    prof = dict(profile, driver="GTiff", dtype="float32", count=1, nodata=NODATA,
                compress="deflate")  # fmt: skip
    v = np.where(np.isfinite(values), values, NODATA).astype(np.float32)
    with rasterio.open(tmp, "w", **prof) as dst:
        dst.write(v, 1)
    os.replace(tmp, path)


class ExceedanceCounter:
    """Per-cell counts of members above each threshold (``thresholds``: field -> values)."""

    def __init__(self, thresholds: dict):
        self.thresholds = {f: list(v) for f, v in thresholds.items()}
        self.counts: dict = {}
        self.members = 0
        self.valid = None
        self.profile = None

    def add(self, folder):
        """Count the finished member whose run folder is ``folder``."""
        folder = Path(folder)
        for fld, values in self.thresholds.items():
            v, profile = read_raster(folder / f"{fld}.tif")
            if self.profile is None:
                self.profile, self.valid = profile, np.isfinite(v)
            elif v.shape != self.valid.shape:
                raise ValueError(f"{folder}: {fld}.tif is {v.shape}, the others {self.valid.shape}")
            for t in values:
                c = self.counts.setdefault((fld, t), np.zeros(v.shape, dtype=np.int32))
                c += np.nan_to_num(v, nan=-np.inf) > t
        self.members += 1

    def probability(self, fld: str, t: float) -> np.ndarray:
        """Exceedance probability map (NaN off the DEM)."""
        p = self.counts[(fld, t)] / max(self.members, 1)
        return np.where(self.valid, p, np.nan)

    def write(self, out_dir, label) -> list[Path]:
        """Write every probability map as ``out_dir/<label(field, t)>.tif``."""
        if self.members == 0:
            return []
        paths = []
        for fld, t in self.counts:
            p = Path(out_dir) / f"{label(fld, t)}.tif"
            write_raster(p, self.probability(fld, t), self.profile)
            paths.append(p)
        return paths


def depth_statistics(folders, out_dir, field_name="maximum_depth", quantiles=(10, 50, 90)):
    """Mean and percentile maps of ``field_name`` over the member folders (in the given
    order) into ``out_dir``: ``FIELD_mean.tif``, ``FIELD_p10.tif``, ...; returns the paths."""
    from rasterio.windows import Window

    folders = [Path(f) for f in folders]
    if not folders:
        return []
    first, profile = read_raster(folders[0] / f"{field_name}.tif")
    rows, cols = first.shape
    del first
    block = max(1, rows // len(folders))
    mean = np.full((rows, cols), np.nan)
    pct = {q: np.full((rows, cols), np.nan) for q in quantiles}
    for r0 in range(0, rows, block):
        h = min(block, rows - r0)
        win = Window(0, r0, cols, h)
        stack = np.stack([read_raster(f / f"{field_name}.tif", window=win)[0] for f in folders])
        ok = np.isfinite(stack).all(axis=0)
        mean[r0 : r0 + h] = np.where(ok, stack.mean(axis=0), np.nan)
        qs = np.percentile(stack, quantiles, axis=0)
        for q, v in zip(quantiles, qs, strict=True):
            pct[q][r0 : r0 + h] = np.where(ok, v, np.nan)
    paths = [Path(out_dir) / f"{field_name}_mean.tif"]
    write_raster(paths[0], mean, profile)
    for q in quantiles:
        paths.append(Path(out_dir) / f"{field_name}_p{q}.tif")
        write_raster(paths[-1], pct[q], profile)
    return paths
