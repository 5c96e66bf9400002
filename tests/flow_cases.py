"""Small set-ups shared by the SPHTwoPhaseFlow verification tests."""

import math

import numpy as np
from landlab import RasterModelGrid

from landlab_geoflow.flow import SPHTwoPhaseFlow

G = 9.81


def periodic_layer(hs, hw, n=8, dx=1.0, **kw):
    """Uniform layer on a doubly periodic grid (0-D tests: no gradients)."""
    grid = RasterModelGrid((n, n), xy_spacing=dx)
    grid.set_looped_boundaries(True, True)
    grid.add_zeros("topographic__elevation", at="node")
    grid.add_full("debris_flow__release_solid_thickness", float(hs), at="node")
    grid.add_full("debris_flow__release_water_thickness", float(hw), at="node")
    return grid, SPHTwoPhaseFlow(grid, **kw)


def ritter_strip(dx, two_phase=False, **kw):
    """1-D dam break: reservoir x in [-15, 0] of 1 m, dry bed, periodic strip of 3 rows."""
    ncols = int(round(45.0 / dx))
    grid = RasterModelGrid((3, ncols), xy_spacing=dx, xy_of_lower_left=(-30.0 + dx / 2, 0.0))
    grid.set_looped_boundaries(True, False)
    grid.add_zeros("topographic__elevation", at="node")
    block = (grid.x_of_node > -15.0) & (grid.x_of_node < 0.0)
    hs = grid.add_zeros("debris_flow__release_solid_thickness", at="node")
    hw = grid.add_zeros("debris_flow__release_water_thickness", at="node")
    if two_phase:
        hs[block], hw[block] = 0.58, 0.42
    else:
        hw[block] = 1.0
    kw.setdefault("basal_friction_angle", 0.0)
    return grid, SPHTwoPhaseFlow(grid, dimension=1, **kw)


def ritter_exact(x, t, h0=1.0):
    c0 = math.sqrt(G * h0)
    xi = np.asarray(x) / t
    h = np.where(xi < -c0, h0, np.where(xi <= 2 * c0, (2 * c0 - xi) ** 2 / (9 * G), 0.0))
    u = np.where(xi < -c0, 0.0, np.where(xi <= 2 * c0, 2.0 / 3.0 * (c0 + xi), 0.0))
    return h, u


def total_height(flow, x, y):
    h = flow.sample(x, y, "water")[0]
    if flow.solid_particles.size:
        h = h + flow.sample(x, y, "solid")[0]
    return h
