"""Regenerate ``colima_release.geojson``: the release area of the built-in ``colima`` case.

The release is a disc of radius 100 m centred on a channel head of the upper south flank of
Volcan de Colima, found on ``colima_20m.tif`` as follows: smooth the DEM (Gaussian, sigma =
4 cells = 80 m), take its Laplacian (positive in concave, valley-like terrain) and, among the
nodes at 2900-3300 m south and west of the summit (rows 146-400, columns 550-793 of the
raster), keep the strongest concave maxima at least 400 m apart. The one chosen (raster row
199, column 792; x = 645170 m, y = 2157010 m, EPSG:32613; 3123 m a.s.l., local slope about
31 degrees) is the head of a ravine that drains south-south-west. Run from the repository
root: ``python data/colima/make_release.py``.
"""

import json
import math
from pathlib import Path

X, Y, RADIUS, N = 645170.0, 2157010.0, 100.0, 64

ring = [
    [round(X + RADIUS * math.cos(2 * math.pi * k / N), 3),
     round(Y + RADIUS * math.sin(2 * math.pi * k / N), 3)]
    for k in range(N)
]  # fmt: skip
ring.append(ring[0])
doc = {
    "type": "FeatureCollection",
    "crs": {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::32613"}},
    "features": [
        {
            "type": "Feature",
            "properties": {"name": "colima upper south-flank ravine head", "radius_m": RADIUS},
            "geometry": {"type": "Polygon", "coordinates": [ring]},
        }
    ],
}
out = Path(__file__).with_name("colima_release.geojson")
out.write_text(json.dumps(doc, indent=1) + "\n")
print(out)
