"""Particle state (struct of contiguous arrays) and seeding from release fields.

A :class:`ParticleSet` holds one phase's SPH particles as plain contiguous
float64 arrays, ready for the numba kernels; no pandas or xarray in the loop.
:func:`seed_particles` builds the solid and water sets from the node fields
``debris_flow__release_solid_thickness`` and
``debris_flow__release_water_thickness`` (vertical partial thicknesses, m).

Seeding rule
------------
The release volume of a node is its thickness times the node's tributary area
``dx * dy`` (perimeter nodes included, so that the rule matches the
particle-to-node transfer of :mod:`landlab_geoflow.grid_transfer`). That volume
is shared among the points of a regular particle lattice (spacing
``particle_spacing``): equally among the lattice points in the node's cell when
the lattice is finer than the grid (points centred in the cells), by
cloud-in-cell weights when it is as coarse or coarser (points aligned with node
0; see :func:`~landlab_geoflow.kernels.transfer.distribute_to_lattice`); lattice
points whose nearest node is closed, or outside the grid, receive nothing. Lattice
points with a positive volume become particles, in lattice order. Hence the
particle volumes sum to the release integral to round-off, the result is
deterministic, and with ``particle_spacing == dx`` each release node becomes
exactly one particle at its own position.

Examples
--------
>>> import numpy as np
>>> from landlab import RasterModelGrid
>>> grid = RasterModelGrid((4, 5), xy_spacing=2.0)
>>> _ = grid.add_zeros("topographic__elevation", at="node")
>>> hs = grid.add_zeros("debris_flow__release_solid_thickness", at="node")
>>> hs[[6, 7, 8]] = 0.6
>>> solid, water = seed_particles(grid)
>>> solid.size, water.size
(3, 0)
>>> solid.x.tolist(), round(float(solid.volume.sum()), 12)
([2.0, 4.0, 6.0], 7.2)
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field, fields

import numpy as np
from landlab import NodeStatus, RasterModelGrid

from .kernels.boundaries import INSIDE, locate
from .kernels.transfer import distribute_to_lattice

__all__ = ["ParticleSet", "seed_particles", "RELEASE_SOLID", "RELEASE_WATER"]

RELEASE_SOLID = "debris_flow__release_solid_thickness"
RELEASE_WATER = "debris_flow__release_water_thickness"

_FLOAT_FIELDS = ("x", "y", "vx", "vy", "volume", "height", "smoothing_length")


def _empty():
    return np.zeros(0, dtype=np.float64)


@dataclass
class ParticleSet:
    """The particles of one phase, as a struct of contiguous arrays.

    Attributes
    ----------
    phase : str
        ``"solid"`` or ``"water"``.
    x, y : ndarray
        Horizontal position (m).
    vx, vy : ndarray
        Horizontal velocity (m/s).
    volume : ndarray
        SPH "mass": the particle's partial volume of its phase (m3).
    height : ndarray
        Partial (vertical) height of the phase at the particle (m).
    smoothing_length : ndarray
        SPH smoothing length (m).
    """

    phase: str
    x: np.ndarray = field(default_factory=_empty)
    y: np.ndarray = field(default_factory=_empty)
    vx: np.ndarray = field(default_factory=_empty)
    vy: np.ndarray = field(default_factory=_empty)
    volume: np.ndarray = field(default_factory=_empty)
    height: np.ndarray = field(default_factory=_empty)
    smoothing_length: np.ndarray = field(default_factory=_empty)

    def __post_init__(self):
        if self.phase not in ("solid", "water"):
            raise ValueError(f"phase must be 'solid' or 'water', got {self.phase!r}")
        n = None
        for name in _FLOAT_FIELDS:
            arr = np.ascontiguousarray(getattr(self, name), dtype=np.float64)
            if arr.ndim != 1:
                raise ValueError(f"{name} must be one-dimensional")
            if n is None:
                n = arr.shape[0]
            elif arr.shape[0] != n:
                raise ValueError(f"{name} has {arr.shape[0]} entries, expected {n}")
            setattr(self, name, arr)

    @property
    def size(self) -> int:
        """Number of particles."""
        return int(self.x.shape[0])

    @property
    def total_volume(self) -> float:
        """Sum of the particle volumes (m3)."""
        return float(self.volume.sum())

    def copy(self) -> ParticleSet:
        """Deep copy."""
        return ParticleSet(self.phase, *(getattr(self, n).copy() for n in _FLOAT_FIELDS))

    def select(self, keep) -> ParticleSet:
        """New set with the particles where the boolean mask ``keep`` is True."""
        keep = np.asarray(keep, dtype=bool)
        if keep.shape != (self.size,):
            raise ValueError("keep must be a boolean mask over the particles")
        return ParticleSet(self.phase, *(getattr(self, n)[keep] for n in _FLOAT_FIELDS))

    def arrays(self) -> dict[str, np.ndarray]:
        """The float arrays by name (views, not copies)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "phase"}


def _lattice(grid: RasterModelGrid, dp: float):
    """Lattice origin and coordinates.

    Finer than the grid: points centred in the node cells (x0 - dx/2 + dp/2, ...), so
    that every cell holds the same number of points when dx/dp is an integer, the
    outer half cells and periodic seams included. As coarse as the grid or
    coarser: aligned with node 0.
    """
    x0, y0 = float(grid.x_of_node[0]), float(grid.y_of_node[0])
    nrows, ncols = grid.shape
    if dp < grid.dx * (1.0 - 1e-9):
        lx0 = x0 - 0.5 * grid.dx + 0.5 * dp
        ly0 = y0 - 0.5 * grid.dy + 0.5 * dp
        lx = int(np.floor(ncols * grid.dx / dp + 1e-9))
        ly = int(np.floor(nrows * grid.dy / dp + 1e-9))
    else:
        lx0, ly0 = x0, y0
        lx = int(np.floor((ncols - 1) * grid.dx / dp + 1e-9)) + 1
        ly = int(np.floor((nrows - 1) * grid.dy / dp + 1e-9)) + 1
    xs = lx0 + dp * np.arange(lx)
    ys = ly0 + dp * np.arange(ly)
    return lx0, ly0, xs, ys


def _closed_mask(grid):
    return np.ascontiguousarray((grid.status_at_node == NodeStatus.CLOSED).reshape(grid.shape))


MIN_THICKNESS = 1e-9  # m: thinner release (raster noise) is not seeded, with a warning


def seed_particles(
    grid: RasterModelGrid,
    particle_spacing: float | None = None,
    smoothing_ratio: float = 1.2,
    solid_field: str = RELEASE_SOLID,
    water_field: str = RELEASE_WATER,
) -> tuple[ParticleSet, ParticleSet]:
    """Seed the solid and water particle sets from release thickness fields.

    Parameters
    ----------
    grid : RasterModelGrid
        Grid carrying the release fields at nodes (either may be absent: no
        particles for that phase).
    particle_spacing : float, optional
        Lattice spacing (m); default the grid spacing.
    smoothing_ratio : float
        Initial smoothing length over particle spacing.
    solid_field, water_field : str
        Names of the release fields (vertical partial thicknesses, m).

    Returns
    -------
    solid, water : ParticleSet

    Raises
    ------
    ValueError
        For non-square cells, a non-positive spacing, negative or non-finite
        thickness, or release on CLOSED nodes.

    Warns
    -----
    RuntimeWarning
        Where a thickness lies in (0, :data:`MIN_THICKNESS`): those nodes (noise of
        resampled rasters; such particles' squared heights underflow) are not
        seeded, and the warning gives their count and volume.
    """
    if not isinstance(grid, RasterModelGrid):
        raise ValueError("particles can only be seeded on a RasterModelGrid")
    if not np.isclose(grid.dx, grid.dy):
        raise ValueError("particle seeding needs square grid cells (dx == dy)")
    dp = float(grid.dx if particle_spacing is None else particle_spacing)
    if not np.isfinite(dp) or dp <= 0.0:
        raise ValueError(f"particle_spacing must be positive, got {particle_spacing}")
    if not np.isfinite(smoothing_ratio) or smoothing_ratio <= 0.0:
        raise ValueError(f"smoothing_ratio must be positive, got {smoothing_ratio}")
    closed = _closed_mask(grid)
    x0, y0 = float(grid.x_of_node[0]), float(grid.y_of_node[0])
    lx0, ly0, xs, ys = _lattice(grid, dp)
    lat_x, lat_y = np.meshgrid(xs, ys)
    lat_x = np.ascontiguousarray(lat_x.reshape(-1))
    lat_y = np.ascontiguousarray(lat_y.reshape(-1))
    # a lattice point is usable when its nearest node is open (the walls' rule)
    code = locate(lat_x, lat_y, x0, y0, grid.dx, grid.dy, closed, False, False)
    lattice_ok = np.ascontiguousarray((code == INSIDE).reshape(ys.size, xs.size))
    sets = []
    for phase, name in (("solid", solid_field), ("water", water_field)):
        if name not in grid.at_node:
            sets.append(ParticleSet(phase))
            continue
        thick = np.asarray(grid.at_node[name], dtype=np.float64)
        if not np.all(np.isfinite(thick)):
            raise ValueError(f"{name} has non-finite values")
        if np.any(thick < 0.0):
            raise ValueError(f"{name} must be non-negative (min {thick.min()})")
        film = (thick > 0.0) & (thick < MIN_THICKNESS)
        if film.any():  # noise of resampled rasters: no particle can carry it
            warnings.warn(
                f"{name}: {int(film.sum())} node(s) with thickness in (0, {MIN_THICKNESS:g} m)"
                f" ({float(thick[film].sum() * grid.dx * grid.dy):.3g} m3 in all) are not"
                " seeded",
                RuntimeWarning,
                stacklevel=3,
            )
            thick = np.where(film, 0.0, thick)
        on_closed = (thick > 0.0) & closed.reshape(-1)
        if on_closed.any():
            raise ValueError(
                f"{name} is positive on {int(on_closed.sum())} CLOSED node(s), e.g. node"
                f" {int(np.flatnonzero(on_closed)[0])}; release must lie on open nodes"
            )
        node_vol = np.ascontiguousarray((thick * grid.dx * grid.dy).reshape(grid.shape))
        lat_vol = np.zeros((ys.size, xs.size))
        bad = distribute_to_lattice(
            node_vol, x0, y0, grid.dx, grid.dy, lx0, ly0, dp, lattice_ok, lat_vol
        )
        if bad >= 0:
            raise ValueError(
                f"{name}: the release at node {bad} has no open particle-lattice point"
                f" within one spacing ({max(dp, grid.dx)} m); use a smaller particle_spacing"
            )
        flat = lat_vol.reshape(-1)
        keep = flat > 0.0
        px, py, vol = lat_x[keep].copy(), lat_y[keep].copy(), flat[keep].copy()
        n = px.size
        height = np.ascontiguousarray(vol / (dp * dp))
        sets.append(
            ParticleSet(
                phase,
                px,
                py,
                np.zeros(n),
                np.zeros(n),
                vol,
                height,
                np.full(n, smoothing_ratio * dp),
            )
        )
    return sets[0], sets[1]
