"""Regenerate ``release_thickness.asc``: the release of the built-in ``msh_landslide`` case.

``landslide_depth.asc`` gives the source as a negative depth (m) on 30 cells of the
pre-event DEM's grid (0 elsewhere, -9999 off the DEM); the release raster is its
magnitude, with 0 wherever the source is 0 or nodata, on the same grid and header.
Run from the repository root: ``python data/msh_landslide/make_release.py``.
"""

from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
src = HERE / "landslide_depth.asc"
header = src.read_text().splitlines()[:6]
depth = np.loadtxt(src, skiprows=6)
thickness = np.where(depth == -9999.0, 0.0, np.abs(depth))
with open(HERE / "release_thickness.asc", "w") as f:
    f.write("\n".join(header) + "\n")
    np.savetxt(f, thickness, fmt="%.4f")
print(f"release: {np.count_nonzero(thickness)} cells, {thickness.sum() * 100.0:.0f} m3")
