"""Tiny synthetic inputs for the config and CLI tests (a DEM, a release mask, a config)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from landlab import RasterModelGrid

from landlab_geoflow.terrain_io import GeoReference, write_esri_ascii, write_geotiff

CRS = "EPSG:32614"
X0, Y0, DX = 500000.0, 2100000.0, 2.0
SHAPE = (12, 30)


def tiny_grid():
    """A 12 x 30 grid at 2 m: a 17 degree slope toward +x onto a flat, UTM 14N."""
    g = RasterModelGrid(SHAPE, xy_spacing=DX, xy_of_lower_left=(X0, Y0))
    s = g.x_of_node - X0
    z = np.where(s < 36.0, 0.3 * (36.0 - s), 0.0) + 100.0
    g.add_field("topographic__elevation", z, at="node")
    return g


def release_mask(g):
    """Nodes of a 6 m x 10 m block near the top of the slope."""
    s, t = g.x_of_node - X0, g.y_of_node - Y0
    return (s >= 4.0) & (s <= 10.0) & (t >= 6.0) & (t <= 16.0)


def write_inputs(folder: Path, crs=CRS, release_crs=CRS):
    """Write dem.tif, release.tif (uint8 mask), thick.tif, dem.asc and release.geojson."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    g = tiny_grid()
    geo = GeoReference.from_grid(g, crs=crs, nodata=-9999.0)
    write_geotiff(g, "topographic__elevation", folder / "dem.tif", geo)
    mask = release_mask(g)
    rgeo = GeoReference.from_grid(g, crs=release_crs, nodata=255, dtype="uint8")
    write_geotiff(g, mask.astype(np.uint8), folder / "release.tif", rgeo, dtype="uint8")
    write_geotiff(g, np.where(mask, 1.0, 0.0), folder / "thick.tif", geo)
    write_geotiff(g, np.where(mask, -1.0, 0.0), folder / "negative.tif", geo)
    write_esri_ascii(g, "topographic__elevation", folder / "dem.asc")
    ring = [[X0 + 3, Y0 + 5], [X0 + 11, Y0 + 5], [X0 + 11, Y0 + 17], [X0 + 3, Y0 + 17]]
    poly = {"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [ring + ring[:1]]}}
    (folder / "release.geojson").write_text(json.dumps(poly))
    return g


CONFIG = """\
name = "tiny"
description = "tiny synthetic slope"

[dem]
path = "dem.tif"

[release]
mask = "release.tif"
thickness = "1 m"
solid_volume_fraction = 0.6

[material]
basal_friction_angle = "15 deg"
manning_n = 0.02
terminal_velocity = "0.1 m/s"
min_porosity = 0.2

[numerics]
particle_spacing = "2 m"

[model]
dewatering = false
consolidation = false
closure = "previous"

[run]
end_time = "3 s"
output_times = [0, "1.5 s", "3 s"]

[runout]
depth_threshold = "1 cm"
"""


def write_config(folder: Path, text: str = CONFIG, name: str = "run.toml") -> Path:
    """Write the tiny inputs (once) and a config; return the config path."""
    folder = Path(folder)
    if not (folder / "dem.tif").exists():
        write_inputs(folder)
    path = folder / name
    path.write_text(text)
    return path
