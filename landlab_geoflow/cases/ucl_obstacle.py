"""The UCL dam-break flume with an isolated obstacle (Soares-Frazao & Zech 2007) as a DEM.

Geometry (from the experiment's sketch, dimensions in m): a reservoir 6.75 m
long and 3.6 m wide with 0.40 m of water, a 0.8 m thick dam with a 1.0 m wide
central gate at ``-0.8 <= x <= 0``, then the channel (3.6 m wide, 0.02 m of
water at rest; the reservoir water fills the gate opening up to the gate at
x = 0). Cross sections of reservoir and channel are trapezoidal: the bed rises
0.155 m over the outer 0.34 m on each side. A 0.8 m x 0.4 m building
stands in the channel, rotated 64 degrees; its upstream corner b1 is 3.44 m
downstream of the gate and 1.75 m from the right-bank wall, at (3.44, -0.05) m.
(Both of the sketch's dimension lines end at b1. Sessions before 2026-12-15 put
the corner b2 at x = 3.44 m, 0.36 m too far upstream; the measured surface
velocity fields confirm b1: inside this footprint the median measured speed is
0.07-0.10 m/s at 1-15 s, against 0.3-0.6 m/s in the strip the old footprint
added.) Manning n = 0.01 s m^-1/3. The channel is cut at
``channel_length`` (default 12 m) with an open end: the measured 30 s are not
influenced by the downstream weir 28 m away, and the flow that leaves is
tallied by the flow component. The origin is the gate centre, as for the gauges.

Credit: S. Soares-Frazao and Y. Zech, Experimental study of dam-break flow
against an isolated obstacle, J. Hydraul. Res. 45 (sup1), 27-36, 2007.
"""

from __future__ import annotations

import math

import numpy as np
from landlab import NodeStatus, RasterModelGrid

UCL_GAUGES = {
    "G1": (2.65, 1.15),
    "G2": (2.65, -0.60),
    "G3": (4.00, 1.15),
    "G4": (4.00, -0.80),
    "G5": (5.20, 0.30),
    "G6": (-1.87, 1.10),
}


def building_corners():
    """Corners b1..b4 of the rotated building (m)."""
    a = math.radians(64.0)
    long_side = 0.8 * np.array([math.cos(a), math.sin(a)])
    short_side = 0.4 * np.array([math.cos(a - math.pi / 2), math.sin(a - math.pi / 2)])
    b1 = np.array([3.44, -0.05])
    b2 = b1 + short_side
    return np.array([b1, b2, b2 + long_side, b1 + long_side])


def _in_convex_polygon(x, y, poly):
    inside = np.ones(x.shape, dtype=bool)
    n = len(poly)
    for k in range(n):
        (x1, y1), (x2, y2) = poly[k], poly[(k + 1) % n]
        inside &= (x2 - x1) * (y - y1) - (y2 - y1) * (x - x1) >= 0.0
    return inside


def ucl_obstacle_grid(dx: float = 0.1, channel_length: float = 12.0) -> RasterModelGrid:
    """Raster grid of the flume with the release fields of the experiment.

    Returns a grid with ``topographic__elevation``, CLOSED walls, dam and
    building, an open downstream end, and ``debris_flow__release_water_thickness``
    (0.40 m water surface in the reservoir, 0.02 m in the channel).
    """
    if not (0.0 < dx <= 0.2):
        raise ValueError("dx must be in (0, 0.2] m")
    x0, x1 = -7.55 - dx, channel_length
    y0, y1 = -1.8 - dx, 1.8 + dx
    ncols = int(round((x1 - x0) / dx)) + 1
    nrows = int(round((y1 - y0) / dx)) + 1
    grid = RasterModelGrid((nrows, ncols), xy_spacing=dx, xy_of_lower_left=(x0, y0))
    x, y = grid.x_of_node, grid.y_of_node
    ay = np.abs(y)
    z = np.where(ay > 1.8 - 0.34, 0.155 * (ay - (1.8 - 0.34)) / 0.34, 0.0)
    grid.add_field("topographic__elevation", z, at="node", units="m")
    half = 0.5 * dx
    wall = (ay > 1.8 - 1e-9) | (x < -7.55 + half - 1e-9)
    dam = (x > -0.8 - half + 1e-9) & (x < half - 1e-9) & (ay > 0.5 - 1e-9)
    building = _in_convex_polygon(x, y, building_corners())
    closed = wall | dam | building
    grid.status_at_node[closed] = NodeStatus.CLOSED
    grid.status_at_node[(x > x1 - half) & ~closed] = NodeStatus.FIXED_VALUE
    surface = np.where(x < 0.0, 0.40, 0.02)  # the gate is the downstream face of the dam
    release = np.where(closed, 0.0, np.maximum(surface - z, 0.0))
    grid.add_field("debris_flow__release_water_thickness", release, at="node", units="m")
    return grid


def load_gauges(path):
    """Measured depths: returns time (s) and a dict gauge -> depth (m)."""
    data = np.loadtxt(path, skiprows=2)
    names = ["G1", "G2", "G3", "G4", "G5", "G6"]
    return data[:, 0], {n: data[:, k + 1] for k, n in enumerate(names)}
