"""Small set-ups shared by the SPHTwoPhaseFlow verification tests."""

import math

import numpy as np
from landlab import RasterModelGrid

from landlab_geoflow.cases import fronts
from landlab_geoflow.cases.fronts import ritter_exact, stoker_exact, stoker_state
from landlab_geoflow.flow import SPHTwoPhaseFlow

G = 9.81
__all__ = ["G", "ritter_exact", "stoker_exact", "stoker_state"]  # re-exported for the tests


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


def total_height(flow, x, y):
    h = flow.sample(x, y, "water")[0]
    if flow.solid_particles.size:
        h = h + flow.sample(x, y, "solid")[0]
    return h


def mangeney_strip(dx, theta=22.0, delta=21.0, **kw):
    """Granular dam break on an incline (bed-fitted, 1-D): reservoir [-120, 0] of 1 m."""
    ncols = int(round(270.0 / dx))
    grid = RasterModelGrid((3, ncols), xy_spacing=dx, xy_of_lower_left=(-140.0 + dx / 2, 0.0))
    grid.set_looped_boundaries(True, False)
    grid.add_zeros("topographic__elevation", at="node")
    hs = grid.add_zeros("debris_flow__release_solid_thickness", at="node")
    hs[(grid.x_of_node > -120.0) & (grid.x_of_node < 0.0)] = 1.0
    flow = SPHTwoPhaseFlow(grid, dimension=1, bed_slope_angle=theta,
                           basal_friction_angle=delta, **kw)  # fmt: skip
    return grid, flow


def mangeney_exact(x, t, theta=22.0, delta=21.0, h0=1.0):
    """Mangeney's incline dam break: ``(h, u, front)`` (the package's solution)."""
    h, u, _, front = fronts.mangeney_exact(x, t, theta, delta, h0, G)
    return h, u, front


def similarity_solution(t, lx=80.0, ly=80.0, height=4.0, zeta=35.0, delta=25.0):
    """Hutter et al. (1993) similarity solution (spec V3): returns g(t), f(t), x_c(t)."""
    from scipy.integrate import solve_ivp

    z, d = math.radians(zeta), math.radians(delta)
    a, c = math.sin(z), math.cos(z) * math.tan(d)
    ex, ey = height / lx, height / ly
    b = ex * math.cos(z)
    dd = ey * ey / ex * math.cos(z)
    e = (a - c) / a
    big_t = math.sqrt(lx / G)
    t0 = 0.1

    def rhs(ts, s):
        gg, gp, ff, fp = s
        return [gp, 2 * b / (gg * gg * ff), fp, 2 * dd / (gg * ff * ff) - c * fp / ((a - c) * ts)]

    y0 = [1 + b * t0**2, 2 * b * t0, 1 + dd * e * t0**2, 2 * dd * e * t0]
    ts = np.atleast_1d(np.asarray(t, dtype=float)) / big_t
    sol = solve_ivp(rhs, (t0, float(ts.max())), y0, t_eval=ts, rtol=1e-10, atol=1e-12)
    xc = 0.5 * G * (math.sin(z) - math.cos(z) * math.tan(d)) * np.asarray(t) ** 2
    return sol.y[0], sol.y[2], xc


def similarity_height(x, y, t, gg, ff, lx=80.0, ly=80.0, height=4.0, zeta=35.0, delta=25.0):
    z, d = math.radians(zeta), math.radians(delta)
    big_t = math.sqrt(lx / G)
    ts = t / big_t
    xi = (x / lx - 0.5 * (math.sin(z) - math.cos(z) * math.tan(d)) * ts**2) / gg
    eta = (y / ly) / ff
    return height / (ff * gg) * np.maximum(0.0, 1 - xi**2 - eta**2)


def similarity_plane(dx=2.0, **kw):
    grid = RasterModelGrid((int(240 / dx) + 1, int(360 / dx) + 1), xy_spacing=dx,
                           xy_of_lower_left=(-100.0, -120.0))  # fmt: skip
    grid.add_zeros("topographic__elevation", at="node")
    x, y = grid.x_of_node, grid.y_of_node
    h0 = 4.0 * np.maximum(0.0, 1 - (x / 80.0) ** 2 - (y / 80.0) ** 2)
    grid.add_field("debris_flow__release_solid_thickness", h0, at="node")
    flow = SPHTwoPhaseFlow(grid, bed_slope_angle=35.0, basal_friction_angle=25.0, **kw)
    return grid, flow


def mixture_strip(length, looped, basal_friction_angle, **kw):
    """1-D strip of ``length`` m (looped along x when ``looped``) down an 8 deg Manning slope
    (n_m = 0.05, V_T = 1e-3 m/s): 1.2 m solid + 0.8 m water (n = 0.4) over 20 < x < 60 m,
    particles at 0.5 m; further flow keywords ``kw``."""
    dx = 0.5
    grid = RasterModelGrid((3, int(length / dx)), xy_spacing=dx)
    grid.set_looped_boundaries(True, looped)
    grid.add_zeros("topographic__elevation", at="node")
    rel = (grid.x_of_node > 20.0) & (grid.x_of_node < 60.0)
    grid.add_field("debris_flow__release_solid_thickness", np.where(rel, 1.2, 0.0), at="node")
    grid.add_field("debris_flow__release_water_thickness", np.where(rel, 0.8, 0.0), at="node")
    return SPHTwoPhaseFlow(grid, dimension=1, particle_spacing=dx, bed_slope_angle=8.0,
                           basal_friction_angle=basal_friction_angle, manning_n=0.05,
                           terminal_velocity=1e-3, **kw)  # fmt: skip
