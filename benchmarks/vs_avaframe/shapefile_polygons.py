"""Read polygon shapefiles (ESRI shape type 5) without dependencies; write GeoJSON.

Only what the avaWog release needs: the ``.shp`` geometry (rings of each polygon
record, outer rings clockwise and holes counter-clockwise as the ESRI
specification says) and the ``.prj`` text. Run once to convert:
``python benchmarks/vs_avaframe/shapefile_polygons.py SHP OUT.geojson [CRS]``.
"""

from __future__ import annotations

import json
import struct
import sys
from pathlib import Path

POLYGON = 5


def _signed_area(ring):
    return 0.5 * sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(ring, ring[1:], strict=False))


def read_polygons(path) -> list[list[list[tuple[float, float]]]]:
    """Polygons of a polygon shapefile: a list of polygons, each a list of rings.

    The first ring of each polygon is an outer ring; holes follow it. Rings keep
    their closing point.
    """
    data = Path(path).read_bytes()
    (code,) = struct.unpack(">i", data[:4])
    if code != 9994:
        raise ValueError(f"{path}: not a shapefile (file code {code})")
    (shape_type,) = struct.unpack("<i", data[32:36])
    if shape_type != POLYGON:
        raise ValueError(f"{path}: shape type {shape_type}, only polygons (5) are read")
    polygons = []
    pos = 100
    while pos + 8 <= len(data):
        _, length = struct.unpack(">ii", data[pos : pos + 8])
        rec = data[pos + 8 : pos + 8 + 2 * length]
        pos += 8 + 2 * length
        (st,) = struct.unpack("<i", rec[:4])
        if st == 0:  # null shape
            continue
        if st != POLYGON:
            raise ValueError(f"{path}: record of shape type {st}")
        nparts, npoints = struct.unpack("<ii", rec[36:44])
        parts = list(struct.unpack(f"<{nparts}i", rec[44 : 44 + 4 * nparts]))
        off = 44 + 4 * nparts
        xy = struct.unpack(f"<{2 * npoints}d", rec[off : off + 16 * npoints])
        pts = list(zip(xy[0::2], xy[1::2], strict=True))
        rings = [pts[a:b] for a, b in zip(parts, parts[1:] + [npoints], strict=True)]
        current = None
        for ring in rings:
            if _signed_area(ring) <= 0.0 or current is None:  # clockwise: a new outer ring
                current = [ring]
                polygons.append(current)
            else:
                current.append(ring)
    return polygons


def to_geojson(polygons, name: str, crs: str | None = None) -> dict:
    """A GeoJSON FeatureCollection of one MultiPolygon (outer rings counter-clockwise),
    with a named ``crs`` member when ``crs`` is given (e.g. ``"EPSG:31287"``)."""
    coords = []
    for poly in polygons:
        rings = []
        for k, ring in enumerate(poly):
            ccw = _signed_area(ring) > 0.0
            if (k == 0) != ccw:  # GeoJSON: outer counter-clockwise, holes clockwise
                ring = ring[::-1]
            rings.append([list(p) for p in ring])
        coords.append(rings)
    geom = {"type": "MultiPolygon", "coordinates": coords}
    feature = {"type": "Feature", "properties": {"name": name}, "geometry": geom}
    doc = {"type": "FeatureCollection", "features": [feature]}
    if crs:
        doc["crs"] = {"type": "name", "properties": {"name": crs}}
    return doc


def main(argv=None):
    args = sys.argv[1:] if argv is None else argv
    if len(args) not in (2, 3):
        raise SystemExit("usage: shapefile_polygons.py SHP OUT.geojson [CRS]")
    shp, out = Path(args[0]), Path(args[1])
    gj = to_geojson(read_polygons(shp), shp.stem, args[2] if len(args) == 3 else None)
    out.write_text(json.dumps(gj, indent=1) + "\n")
    print(f"{out}: {len(gj['features'][0]['geometry']['coordinates'])} polygon(s)")


if __name__ == "__main__":
    main()
