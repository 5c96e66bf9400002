"""SPHTwoPhaseFlow: the two-phase depth-integrated SPH solver on a Landlab DEM.

The component owns two sets of SPH particles, the solid skeleton and the pore
water, moving over the grid's ``topographic__elevation`` (model-spec §2-§4,
§6-§9). It is a thin orchestration layer over the numba kernels in
:mod:`landlab_geoflow.kernels`: neighbour search, SPH sums, closure, forces,
basal resistance, interaction (drag) and boundaries.
"""

from __future__ import annotations

import math
import time
from contextlib import contextmanager

import numpy as np
from landlab import Component, NodeStatus, RasterModelGrid
from scipy.ndimage import distance_transform_edt

from .bed_surface import BedSurface, looped_axes
from .citation import CITATION
from .grid_transfer import TransferError
from .kernels.basal import coulomb_deceleration, manning_implicit, voellmy_acceleration
from .kernels.boundaries import OUTSIDE, enforce_walls, wall_kernel_fraction, wrap
from .kernels.closure import closure, densities
from .kernels.forces import momentum_sum, pressure_coefficients, terrain_acceleration
from .kernels.interaction import drag_coefficient, interaction_update
from .kernels.neighbours import build_pairs, transpose_pairs
from .kernels.sph_sums import (
    apply_weights,
    cross_height,
    height_newton,
    point_interpolate,
    shepard,
    shepard_weights,
)
from .kernels.transfer import scatter_columns_to_nodes
from .particles import RELEASE_SOLID, RELEASE_WATER, ParticleSet, seed_particles

__all__ = ["SPHTwoPhaseFlow"]


def _out(units, doc, dtype=float, optional=False, intent="out"):
    return dict(dtype=dtype, intent=intent, optional=optional, units=units, mapping="node", doc=doc)


class _ReadOnlyParticles:
    """Read-only view of a particle set (arrays cannot be written)."""

    def __init__(self, pset: ParticleSet, ids: np.ndarray):
        self._p = pset
        self._ids = ids

    def _ro(self, arr):
        view = arr.view()
        view.flags.writeable = False
        return view

    x = property(lambda self: self._ro(self._p.x), doc="x position (m)")
    y = property(lambda self: self._ro(self._p.y), doc="y position (m)")
    vx = property(lambda self: self._ro(self._p.vx), doc="x velocity (m/s)")
    vy = property(lambda self: self._ro(self._p.vy), doc="y velocity (m/s)")
    volume = property(lambda self: self._ro(self._p.volume), doc="partial volume (m3)")
    height = property(lambda self: self._ro(self._p.height), doc="partial height (m)")
    smoothing_length = property(
        lambda self: self._ro(self._p.smoothing_length), doc="SPH smoothing length (m)"
    )
    ids = property(lambda self: self._ro(self._ids), doc="persistent particle ids")

    @property
    def size(self) -> int:
        """Number of particles."""
        return self._p.size

    def __len__(self):
        return self._p.size


class SPHTwoPhaseFlow(Component):
    """Two-phase (solid skeleton + pore water) depth-integrated SPH flow on a DEM.

    Two sets of SPH particles move in the horizontal plane over
    ``topographic__elevation`` (DEM mode: vertical heights, bed-normal gravity
    ``g_eff`` with the curvature term, constraint acceleration from the bed
    gradient; model-spec §8.2). Heights come from SPH summation with variable
    smoothing length (Rodriguez-Paz & Bonet 2005); momentum follows the
    corrected equations (M1)/(M2) of the spec (§4.2, §7.3); basal resistance is
    Coulomb friction on the effective stress (with an optional Voellmy turbulent
    term) for the solid and Manning's law for the water; the drag (paper eq 35)
    and Coulomb stopping are integrated exactly (spec §4.3, §6). Time
    integration is velocity Verlet for the explicit forces (one force evaluation
    per step; classic RK4 and the midpoint rule are options).

    Without the Dewatering component the closure is the paper's "previous
    model": ``alpha = 1`` and ``n = h_w / (h_s + h_w)`` unclamped. Pore pressure
    is zero unless a PoreConsolidation component supplies it through
    :meth:`set_pore_pressure`.

    Parameters
    ----------
    grid : RasterModelGrid
        Grid with ``topographic__elevation``; optional release fields
        ``debris_flow__release_solid_thickness`` and
        ``debris_flow__release_water_thickness`` (vertical partial thicknesses).
        CLOSED nodes are walls; open grid edges let particles out (their volume
        goes to the outflow tallies); LOOPED left/right (top/bottom) edges make
        the domain periodic in x (y) with period ``ncols * dx`` (``nrows * dy``).
    solid_density, water_density : float
        Intrinsic densities (kg/m3), ``solid_density > water_density > 0``.
    basal_friction_angle : float
        Basal friction angle of the solid (degrees, in [0, 90)).
    turbulence_coefficient : float or None
        Voellmy xi (m/s2); None (default) switches the turbulent term off.
    manning_n : float
        Manning coefficient of the water phase (s m^-1/3).
    terminal_velocity : float
        V_T in the drag law (m/s).
    drag_exponent : float
        Exponent m of the drag law (1 or 2 in the paper).
    particle_spacing : float, optional
        Initial particle spacing (m); default the grid spacing.
    smoothing_ratio : float
        Initial smoothing length over particle spacing (kappa in l = kappa
        (m/h)^(1/2)). The default 1.2 is the value at which the square seeding
        lattice is a stable arrangement of the cubic spline (docs/flow.md).
    cfl : float
        Courant number of the time step.
    gravity : float
        Gravitational acceleration (m/s2).
    artificial_viscosity : float
        Coefficient of the Lax-Friedrichs artificial viscosity (0 = off).
    bed_slope_angle : float, optional
        If given, run in bed-fitted mode on an analytic plane of this slope
        (degrees, downhill toward +x): grid coordinates are along-slope,
        heights bed-normal, ``g_n = g cos(theta)`` and in-plane gravity
        ``g sin(theta)``; the elevation field is then not used.
    arrival_depth : float
        Depth threshold (m) for ``debris_flow__arrival_time``.
    max_time_step : float
        Upper bound of :meth:`calc_time_step` (s).
    time_scheme : {"verlet", "rk4", "rk2"}
        Velocity Verlet with the exact drag/friction solve (default: one force
        evaluation per step, second order), classic RK4 (as in the paper, four) or
        the midpoint rule (two).
    pressure_gravity : {"bed_normal", "vertical"}
        Gravity in the pressures and basal stresses in DEM mode: the bed-normal
        ``g_eff = (g + w.K.w) / (1 + |grad b|^2)`` (default; consistent with
        bed-normal thin-layer theory on slopes, spec §8.2) or plain ``g`` (the
        shallow-water form, exactly well balanced for a lake at rest; spec V12).
    wall_correction : bool
        Divide the SPH heights of particles next to CLOSED nodes by the fraction of
        their kernel over open cells (default True), so that walls do not lower the
        heights and pull the flow toward them.
    dimension : {2, 1}
        2 (default): 2-D SPH in the horizontal plane. 1: 1-D SPH along x on a
        grid whose top and bottom edges are LOOPED; particles at the same x in
        different rows act as one column (mass per unit width = volume / strip
        width), as in the paper's 1-D dam break and the analytic tests.

    Notes
    -----
    Per phase, with ``Pi_w = 1/2 rho_w g_n alpha^2 h^2 + alpha h dp_mean`` and
    ``T = 1/2 g_n h^2 [rho_2 (1 - alpha^2) + rho_1 alpha^2]``::

        dv_s/dt = -(1/h_s) grad[(T - n Pi_w)/rho_s] - (Pi_w/(rho_s h_s)) grad n - tau_s + a_bed
                  + (C/(rho_s h_s)) (v_w - v_s)
        dv_w/dt = -(1/h_w) grad[n Pi_w/rho_w]   + (Pi_w/(rho_w h_w)) grad n - tau_w + a_bed
                  - (C/(rho_w h_w)) (v_w - v_s)

    with ``C = (h_w/n) n (1-n)(rho_s - rho_w) g / (V_T n^m)``, Coulomb friction
    ``tan(phi) max(0, rho' g_n h - dp_b)`` on the solid and Manning on the water.
    The equations as implemented, every choice where the paper is ambiguous and
    the verification numbers are on the theory page ``docs/flow.md``.

    References
    ----------
    Moussavi Tayyebi, S., Pastor, M., Hernandez, A., Gao, L., Martin Stickle, M.,
    Yifru, A. L., Thakur, V. (2022). Two-Phase Two-Layer Depth-Integrated SPH-FD
    Model: Application to Lahars and Debris Flows. Land 11(10), 1629.

    Rodriguez-Paz, M., Bonet, J. (2005). A corrected smooth particle hydrodynamics
    formulation of the shallow-water equations. Computers & Structures 83, 1396-1410.

    Examples
    --------
    >>> import numpy as np
    >>> from landlab import RasterModelGrid
    >>> grid = RasterModelGrid((12, 20), xy_spacing=1.0)
    >>> _ = grid.add_zeros("topographic__elevation", at="node")
    >>> hs = grid.add_zeros("debris_flow__release_solid_thickness", at="node")
    >>> hw = grid.add_zeros("debris_flow__release_water_thickness", at="node")
    >>> block = (grid.x_of_node > 5) & (grid.x_of_node < 11) & (grid.y_of_node > 3) & (
    ...     grid.y_of_node < 9)
    >>> hs[block], hw[block] = 0.58, 0.42
    >>> flow = SPHTwoPhaseFlow(grid, basal_friction_angle=20.0)
    >>> v0 = flow.solid_volume
    >>> elapsed = flow.run_one_step(0.2)
    >>> round(elapsed, 12), abs(flow.solid_volume - v0) < 1e-12 * v0
    (0.2, True)
    >>> float(grid.at_node["debris_flow__maximum_depth"].max()) > 0.5
    True
    """

    _name = "SPHTwoPhaseFlow"
    _unit_agnostic = False
    _cite_as = CITATION
    _info = {
        "topographic__elevation": dict(
            dtype=float,
            intent="in",
            optional=False,
            units="m",
            mapping="node",
            doc="Land surface topographic elevation",
        ),
        RELEASE_SOLID: dict(
            dtype=float,
            intent="in",
            optional=True,
            units="m",
            mapping="node",
            doc="Vertical partial thickness of solid released at the start (solid volume per area)",
        ),
        RELEASE_WATER: dict(
            dtype=float,
            intent="in",
            optional=True,
            units="m",
            mapping="node",
            doc="Vertical partial thickness of water released at the start (water volume per area)",
        ),
        "debris_flow__depth": _out("m", "Total vertical flow depth (solid, water and air)"),
        "debris_flow__solid_depth": _out("m", "Vertical partial depth of the solid phase"),
        "debris_flow__water_depth": _out("m", "Vertical partial depth of the water phase"),
        "debris_flow__x_velocity": _out("m/s", "Flow velocity in x (solid where present)"),
        "debris_flow__y_velocity": _out("m/s", "Flow velocity in y (solid where present)"),
        "debris_flow__speed": _out("m/s", "Horizontal flow speed (solid where present)"),
        "debris_flow__porosity": _out("-", "Depth-averaged porosity of the flowing mixture"),
        "debris_flow__basal_pore_pressure": _out("Pa", "Total pore pressure at the flow base"),
        "debris_flow__maximum_depth": _out("m", "Running maximum of debris_flow__depth"),
        "debris_flow__maximum_speed": _out("m/s", "Running maximum of debris_flow__speed"),
        "debris_flow__maximum_impact_pressure": _out(
            "Pa", "Running maximum of bulk density times speed squared"
        ),
        "debris_flow__arrival_time": _out(
            "s", "First time the depth exceeded the arrival threshold (NaN: never)"
        ),
    }

    def __init__(
        self,
        grid,
        solid_density=2400.0,
        water_density=1000.0,
        basal_friction_angle=20.0,
        turbulence_coefficient=None,
        manning_n=0.0,
        terminal_velocity=5.0,
        drag_exponent=1,
        particle_spacing=None,
        smoothing_ratio=1.2,
        cfl=0.3,
        gravity=9.81,
        artificial_viscosity=1.0,
        bed_slope_angle=None,
        arrival_depth=0.01,
        max_time_step=1.0,
        time_scheme="verlet",
        dimension=2,
        pressure_gravity="bed_normal",
        wall_correction=True,
    ):
        if not isinstance(grid, RasterModelGrid):
            raise ValueError("SPHTwoPhaseFlow needs a RasterModelGrid")
        if not np.isclose(grid.dx, grid.dy):
            raise ValueError("SPHTwoPhaseFlow needs square cells (dx == dy)")
        super().__init__(grid)
        self._rho_s = _positive("solid_density", solid_density)
        self._rho_w = _positive("water_density", water_density)
        if self._rho_s <= self._rho_w:
            raise ValueError(
                f"solid_density ({solid_density}) must exceed water_density ({water_density})"
            )
        phi = float(basal_friction_angle)
        if not (0.0 <= phi < 90.0):
            raise ValueError(f"basal_friction_angle must be in [0, 90) degrees, got {phi}")
        self._tan_phi = math.tan(math.radians(phi))
        if turbulence_coefficient is not None:
            turbulence_coefficient = _positive("turbulence_coefficient", turbulence_coefficient)
        self._xi = turbulence_coefficient
        self._manning = float(manning_n)
        if not (self._manning >= 0.0 and np.isfinite(self._manning)):
            raise ValueError(f"manning_n must be >= 0, got {manning_n}")
        self._vt = _positive("terminal_velocity", terminal_velocity)
        self._m_exp = float(drag_exponent)
        if not (self._m_exp >= 0.0 and np.isfinite(self._m_exp)):
            raise ValueError(f"drag_exponent must be >= 0, got {drag_exponent}")
        self._dp = float(grid.dx if particle_spacing is None else particle_spacing)
        if not (self._dp > 0.0 and np.isfinite(self._dp)):
            raise ValueError(f"particle_spacing must be positive, got {particle_spacing}")
        self._kappa = _positive("smoothing_ratio", smoothing_ratio)
        self._cfl = float(cfl)
        if not (0.0 < self._cfl <= 1.0):
            raise ValueError(f"cfl must be in (0, 1], got {cfl}")
        self._g = _positive("gravity", gravity)
        self._av = float(artificial_viscosity)
        if not (self._av >= 0.0):
            raise ValueError("artificial_viscosity must be >= 0")
        self._arrival_depth = _positive("arrival_depth", arrival_depth)
        self._max_dt = _positive("max_time_step", max_time_step)
        if time_scheme not in ("verlet", "rk4", "rk2"):
            raise ValueError(f"time_scheme must be 'verlet', 'rk4' or 'rk2', got {time_scheme!r}")
        self._scheme = time_scheme
        if bed_slope_angle is None:
            self._slope = None
        else:
            th = float(bed_slope_angle)
            if not (-90.0 < th < 90.0):
                raise ValueError(f"bed_slope_angle must be in (-90, 90), got {th}")
            self._slope = math.radians(th)

        if pressure_gravity not in ("bed_normal", "vertical"):
            raise ValueError(
                f"pressure_gravity must be 'bed_normal' or 'vertical', got {pressure_gravity!r}"
            )
        self._vertical_g = pressure_gravity == "vertical"
        if dimension not in (1, 2):
            raise ValueError(f"dimension must be 1 or 2, got {dimension!r}")
        self._dim = int(dimension)

        self._wall_correction = bool(wall_correction)
        self._two_layer = False
        self._n_min = 0.0
        self._s_r = 0.0

        self._setup_domain()
        solid, water = seed_particles(grid, particle_spacing=self._dp, smoothing_ratio=self._kappa)
        self._s, self._w = solid, water
        if self._dim == 1:
            if not self._pery:
                raise ValueError("dimension=1 needs LOOPED top and bottom grid edges (a strip)")
            rows = max(1, int(round(self._period_y / self._dp)))
            self._kappa_eff = self._kappa * rows  # l = kappa * dp with rows merged
            self._kper = (self._period_x, 0.0, 1)
        else:
            self._kappa_eff = self._kappa
            self._kper = (self._period_x, self._period_y, 2)
        self._ell0 = self._kappa * self._dp
        self._ell_cap = 1e3 * self._ell0
        # Newton iterations per stage for the height / smoothing-length pair; each stage
        # starts from the previous one's values, so one iteration tracks the solution
        self._newton_iterations = 1
        self._ell_floor = 0.25 * self._ell0
        self._sid = np.arange(solid.size, dtype=np.int64)
        self._wid = np.arange(water.size, dtype=np.int64)
        # by particle id: smoothing lengths that grew fast get the wider list bound
        self._wide_s = np.zeros(solid.size, dtype=bool)
        self._wide_w = np.zeros(water.size, dtype=bool)
        self._partner = _colocated_partners(solid, water)
        self._dp_b = np.zeros(solid.size)
        self._dp_mean = np.zeros(solid.size)
        self._time = 0.0
        self._out_s = 0.0
        self._out_w = 0.0
        self._n_steps = 0
        self._particle_steps = 0
        self._cache = None
        self._stale = False  # forces to re-evaluate (pore pressure or velocity were set)
        self._velocity_set = False
        self._timings = dict(neighbours=0.0, summation=0.0, forces=0.0, interaction=0.0)
        self.initialize_output_fields()
        self.grid.at_node["debris_flow__arrival_time"].fill(np.nan)
        self._update_cache()
        self._push_to_grid(initial=True)

    # ------------------------------------------------------------------ set-up
    def _setup_domain(self):
        g = self._grid
        nrows, ncols = g.shape
        self._perx, self._pery = looped_axes(g)
        self._x0 = float(g.x_of_node[0])
        self._y0 = float(g.y_of_node[0])
        self._period_x = ncols * g.dx if self._perx else 0.0
        self._period_y = nrows * g.dy if self._pery else 0.0
        self._xmin = self._x0 - 0.5 * g.dx
        self._ymin = self._y0 - 0.5 * g.dy
        self._closed = np.ascontiguousarray(
            (g.status_at_node == NodeStatus.CLOSED).reshape(g.shape)
        )
        if self._closed.any():  # distance of every node to the nearest wall node (m)
            self._wall_dist = np.ascontiguousarray(
                distance_transform_edt(~self._closed, sampling=(g.dy, g.dx))
            )
        else:
            self._wall_dist = np.full(g.shape, np.inf)
        if self._slope is None:
            self._bed = BedSurface(g)
        else:
            self._bed = None
        self._bc_code = g.bc_set_code

    # ---------------------------------------------------------- public state
    @property
    def solid_particles(self):
        """Read-only view of the solid particles (x, y, vx, vy, volume, height, ids).

        The order of the particles changes (spatial sorting every 50 steps, removal
        at open edges): follow particles by their persistent ``ids``.
        """
        return _ReadOnlyParticles(self._s, self._sid)

    @property
    def water_particles(self):
        """Read-only view of the water particles (x, y, vx, vy, volume, height, ids).

        The order of the particles changes; follow them by ``ids``.
        """
        return _ReadOnlyParticles(self._w, self._wid)

    @property
    def solid_density(self) -> float:
        """Grain density rho_s (kg/m3)."""
        return self._rho_s

    @property
    def water_density(self) -> float:
        """Pore-water density rho_w (kg/m3)."""
        return self._rho_w

    @property
    def gravity(self) -> float:
        """Gravitational acceleration g (m/s2)."""
        return self._g

    @property
    def terminal_velocity(self) -> float:
        """Terminal (settling) velocity V_T of the drag law (m/s)."""
        return self._vt

    @property
    def drag_exponent(self) -> float:
        """Exponent m of the drag law (eq 35)."""
        return self._m_exp

    @property
    def solid_volume(self) -> float:
        """Solid volume in the domain (m3)."""
        return float(self._s.volume.sum())

    @property
    def water_volume(self) -> float:
        """Water volume in the domain (m3)."""
        return float(self._w.volume.sum())

    @property
    def outflow_solid_volume(self) -> float:
        """Solid volume that left through open grid edges (m3)."""
        return self._out_s

    @property
    def outflow_water_volume(self) -> float:
        """Water volume that left through open grid edges (m3)."""
        return self._out_w

    @property
    def elapsed_time(self) -> float:
        """Simulated time (s)."""
        return self._time

    @property
    def timings(self) -> dict:
        """Wall time (s) spent in neighbour search, SPH summation, forces and interaction."""
        return dict(self._timings)

    @contextmanager
    def _tick(self, name):
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self._timings[name] += time.perf_counter() - t0

    @property
    def particle_steps(self) -> int:
        """Particles (of either phase) advanced one full time step, summed over steps."""
        return self._particle_steps

    @property
    def solid_state(self) -> dict:
        """Closure and bed data at the solid particles (copies): ``n``, ``alpha``, ``h``
        (total height), ``hs``, ``hw``, ``g_n``, ``slope_factor`` and the densities
        ``rho_1``, ``rho_2``, ``rho_bar``, ``rho_prime``."""
        c = self._cache["s"]
        if c is None:
            e = np.zeros(0)
            keys = ("n", "alpha", "h", "hs", "hw", "g_n", "slope_factor", "rho_1", "rho_2",
                    "rho_bar", "rho_prime")  # fmt: skip
            return {k: e.copy() for k in keys}
        rho1, rho2, rhob, rhop = densities(c["n"], c["alpha"], self._rho_s, self._rho_w, self._s_r)
        return dict(
            n=c["n"].copy(),
            alpha=c["alpha"].copy(),
            h=c["h"].copy(),
            hs=c["hp"].copy(),
            hw=c["hcross"].copy(),
            g_n=c["g_n"].copy(),
            slope_factor=c["sf"].copy(),
            rho_1=rho1,
            rho_2=rho2,
            rho_bar=rhob,
            rho_prime=rhop,
        )

    def sample(self, x, y, phase: str = "water"):
        """SPH height and velocity of one phase at arbitrary points (gauges, profiles).

        Parameters
        ----------
        x, y : array_like
            Points (m).
        phase : {"water", "solid"}

        Returns
        -------
        height, vx, vy : ndarray
            Partial height (m) by SPH summation and Shepard-mean velocity (m/s);
            zero where no particle reaches the point.
        """
        if phase not in ("solid", "water"):
            raise ValueError(f"phase must be 'solid' or 'water', got {phase!r}")
        p = self._s if phase == "solid" else self._w
        x = np.ascontiguousarray(np.atleast_1d(x), dtype=np.float64)
        y = np.ascontiguousarray(np.atleast_1d(y), dtype=np.float64)
        if x.shape != y.shape or x.ndim != 1:
            raise ValueError("x and y must be 1-D and of the same shape")
        if p.size == 0 or x.size == 0:
            z = np.zeros(x.size)
            return z, z.copy(), z.copy()
        ky, kpy = self._ky(y), self._ky(p.y)
        st, ix = self._pairs(x, ky, np.zeros(x.size), p.x, kpy, p.smoothing_length, 2.0)
        vals = np.ascontiguousarray(np.column_stack((p.vx, p.vy)))
        h, mean = point_interpolate(
            st, ix, x, ky, p.x, kpy, self._km(p), p.height, p.smoothing_length, vals, *self._kper
        )
        return h, mean[:, 0].copy(), mean[:, 1].copy()

    def set_pore_pressure(self, basal_excess, mean_excess):
        """Set the per-solid-particle excess pore pressure (Pa), basal and depth-averaged.

        The basal value weakens friction (``max(0, rho' g_n h - dp_b)``); the
        mean enters the pressure terms. Both stay fixed until set again.
        """
        b = np.ascontiguousarray(basal_excess, dtype=np.float64)
        m = np.ascontiguousarray(mean_excess, dtype=np.float64)
        if b.shape != (self._s.size,) or m.shape != (self._s.size,):
            raise ValueError(f"pore pressures need one value per solid particle ({self._s.size})")
        if not (np.all(np.isfinite(b)) and np.all(np.isfinite(m))):
            raise ValueError("pore pressures must be finite")
        self._dp_b = b.copy()
        self._dp_mean = m.copy()
        self._stale = True

    def set_particle_velocity(self, phase: str, vx, vy):
        """Set the velocity (m/s) of every particle of ``phase`` ("solid" or "water").

        ``vx`` and ``vy`` are scalars or arrays with one value per particle.
        """
        if phase not in ("solid", "water"):
            raise ValueError(f"phase must be 'solid' or 'water', got {phase!r}")
        p = self._s if phase == "solid" else self._w
        vx = np.broadcast_to(np.asarray(vx, dtype=np.float64), (p.size,))
        vy = np.broadcast_to(np.asarray(vy, dtype=np.float64), (p.size,))
        if not (np.all(np.isfinite(vx)) and np.all(np.isfinite(vy))):
            raise ValueError("velocities must be finite")
        p.vx = np.ascontiguousarray(vx, dtype=np.float64).copy()
        p.vy = np.ascontiguousarray(vy, dtype=np.float64).copy()
        self._stale = True
        self._velocity_set = True  # the bed-normal gravity's curvature term changes

    def remove_water(self, volume):
        """Take ``volume`` (m3, one value per current water particle) out of the water.

        For sinks such as drainage screens. Each value must lie in [0, particle
        volume]; a particle left with less than 1e-12 of its volume is removed
        whole (the remainder is counted as removed). The flow's ``water_volume``
        drops by exactly the returned total; heights are recomputed.

        Returns
        -------
        removed : ndarray
            Volume removed from each particle (m3), in the order given.
        """
        w = self._w
        dv = np.ascontiguousarray(volume, dtype=np.float64)
        if dv.shape != (w.size,):
            raise ValueError(f"volume needs one value per water particle ({w.size})")
        if not np.all(np.isfinite(dv)) or np.any(dv < 0.0) or np.any(dv > w.volume):
            raise ValueError("volume must be finite and in [0, particle volume]")
        if w.size == 0 or not np.any(dv > 0.0):
            return np.zeros(w.size)
        left = w.volume - dv
        gone = left <= 1e-12 * w.volume
        removed = np.where(gone, w.volume, dv)
        w.volume = np.where(gone, 0.0, left)
        if gone.any():
            keep = ~gone
            self._w = w.select(keep)
            self._wid = self._wid[keep]
        self._update_cache()
        self._push_to_grid()
        return removed

    @property
    def basal_excess_pore_pressure(self):
        """Basal excess pore pressure per solid particle (Pa, copy)."""
        return self._dp_b.copy()

    def set_closure(
        self, two_layer: bool, min_porosity: float = 0.0, upper_layer_saturation: float = 0.0
    ):
        """Select the closure: two-layer with porosity floor, or the previous model."""
        if not (0.0 <= min_porosity < 1.0):
            raise ValueError(f"min_porosity must be in [0, 1), got {min_porosity}")
        if not (0.0 <= upper_layer_saturation < 1.0):
            raise ValueError("upper_layer_saturation must be in [0, 1)")
        self._two_layer = bool(two_layer)
        self._n_min = float(min_porosity)
        self._s_r = float(upper_layer_saturation)
        self._refresh_cache()

    # -------------------------------------------------------------- stepping
    def calc_time_step(self) -> float:
        """Stable time step (s): the smallest over both phases' particles of
        ``cfl * min(l / (sqrt(g_n h) + u), dx / |V|)``.

        ``u`` is the largest normal relative speed of a particle and its neighbours
        (compression), ``|V|`` the particle's speed along the bed and ``dx`` the grid
        spacing (no particle crosses more than ``cfl`` of a bed cell per step). The
        absolute speed does not enter the SPH term: a translating column needs no
        shorter step, only its neighbours' approach does.
        """
        if self._stale:
            self._refresh_cache()
        return min(self._max_dt, self.time_step_limiter()["dt"])

    def time_step_limiter(self) -> dict:
        """The particle that sets :meth:`calc_time_step` and the term that does.

        Returns
        -------
        dict
            ``dt`` (s, before ``max_time_step``), ``phase`` ("solid"/"water"),
            ``index`` (current array index), ``id`` (persistent id), ``term``
            ("sph": wave speed plus compression, or "terrain": bed cells per step),
            ``smoothing_length``, ``wave_speed``, ``compression_speed`` and
            ``speed`` (m/s) of that particle.
        """
        best = dict(dt=math.inf, phase=None, index=-1, id=-1, term=None, smoothing_length=0.0,
                    wave_speed=0.0, compression_speed=0.0, speed=0.0)  # fmt: skip
        for key, p, ids in (("s", self._s, self._sid), ("w", self._w, self._wid)):
            c = self._cache[key] if p.size else None
            if c is None:
                continue
            speed = np.sqrt(p.vx**2 + p.vy**2) * c["sf"]
            wave = np.sqrt(np.maximum(c["g_n"] * c["h"], 0.0))
            dt_sph = self._cfl * c["ell"] / (wave + c["umax"] + 1e-12)
            dt_bed = self._cfl * self._grid.dx / (speed + 1e-12)
            dt_i = np.minimum(dt_sph, dt_bed)
            i = int(np.argmin(dt_i))
            if dt_i[i] < best["dt"]:
                best = dict(
                    dt=float(dt_i[i]),
                    phase="solid" if key == "s" else "water",
                    index=i,
                    id=int(ids[i]),
                    term="sph" if dt_sph[i] <= dt_bed[i] else "terrain",
                    smoothing_length=float(c["ell"][i]),
                    wave_speed=float(wave[i]),
                    compression_speed=float(c["umax"][i]),
                    speed=float(speed[i]),
                )
        return best

    def run_one_step(self, dt):
        """Advance by ``dt`` seconds, sub-stepping at the stable step; returns ``dt``."""
        dt = float(dt)
        if not (dt >= 0.0 and np.isfinite(dt)):
            raise ValueError(f"dt must be a finite non-negative number, got {dt}")
        if self._grid.bc_set_code != self._bc_code:  # node status changed: new walls
            self._setup_domain()
            self._update_cache()
        if self._stale:
            self._refresh_cache()
        remaining = dt
        while remaining > 1e-14 * max(dt, 1.0):
            sub = min(self.calc_time_step(), remaining)
            if self._s.size + self._w.size > 0:
                self._step(sub)
            self._time += sub
            remaining -= sub
            self._push_to_grid()
        return dt

    # ------------------------------------------------------------- internals
    def _pairs(self, tx, ty, tell, sx, sy, sell, rscale, tdel=None, sdel=None):
        """Pair list (targets -> sources) with cells sized for the typical smoothing length.

        Pairs within ``rscale * max(l_i, l_j) + d_i + d_j`` (``d``: displacement
        allowances, default none).
        """
        tdel = np.zeros(tx.size) if tdel is None else tdel
        sdel = np.zeros(sx.size) if sdel is None else sdel
        ells = sell if sell.size else tell
        dels = sdel if sell.size else tdel

        def typical(a):  # the largest value unless a few particles are far above the rest
            return min(float(a.max()), 2.0 * float(a.mean())) if a.size else 0.0

        # cells of the largest reach unless a few particles (thin fronts) have much
        # longer smoothing lengths: those then scan more rings of cells
        rad = 0.5 * max(rscale * typical(ells) + 2.0 * typical(dels), 1e-12)  # half-reach cells
        # never more than a few cells per particle (bounding boxes can be large)
        if not (self._perx and self._kper[1] > 0.0):
            allx = (tx.min(), tx.max(), sx.min(), sx.max()) if sx.size and tx.size else (0, 0)
            ally = (ty.min(), ty.max(), sy.min(), sy.max()) if sy.size and ty.size else (0, 0)
            span = max(max(allx) - min(allx), 1e-12) * max(max(ally) - min(ally), 1e-12)
            ncell_max = 4.0 * (tx.size + sx.size) + 1024.0
            if span / (rad * rad) > ncell_max:
                rad = math.sqrt(span / ncell_max)
        if self._perx:
            ncx = max(1, int(self._period_x // rad))
            cellx = self._period_x / ncx
            xmin = self._xmin
        else:
            lo = min(tx.min() if tx.size else 0.0, sx.min() if sx.size else 0.0)
            hi = max(tx.max() if tx.size else 0.0, sx.max() if sx.size else 0.0)
            xmin = lo - 1e-9 * rad
            ncx = int((hi - xmin) // rad) + 1
            cellx = rad
        if self._kper[1] > 0.0:
            ncy = max(1, int(self._kper[1] // rad))
            celly = self._kper[1] / ncy
            ymin = self._ymin
        else:
            lo = min(ty.min() if ty.size else 0.0, sy.min() if sy.size else 0.0)
            hi = max(ty.max() if ty.size else 0.0, sy.max() if sy.size else 0.0)
            ymin = lo - 1e-9 * rad
            ncy = int((hi - ymin) // rad) + 1
            celly = rad
        with self._tick("neighbours"):
            return build_pairs(
                tx,
                ty,
                tell,
                sx,
                sy,
                sell,
                xmin,
                ymin,
                cellx,
                celly,
                ncx,
                ncy,
                self._kper[0],
                self._kper[1],
                rscale,
                tdel,
                sdel,
            )

    def _ky(self, y):
        """y coordinates as the kernels see them (all zero in 1-D mode)."""
        return np.zeros_like(y) if self._dim == 1 else y

    def _km(self, p):
        """SPH masses: volumes (m3) in 2-D, volumes per strip width (m2) in 1-D."""
        return p.volume / self._period_y if self._dim == 1 else p.volume

    def _wrapped(self, x, y):
        if self._perx:
            x = x.copy()
            wrap(x, self._xmin, self._period_x)
        if self._pery:
            y = y.copy()
            wrap(y, self._ymin, self._period_y)
        return x, y

    def _bed_at(self, x, y, vx, vy):
        n = x.size
        if self._bed is None:
            z = np.zeros(n)
            gn = np.full(n, self._g * math.cos(self._slope))
            return dict(bx=z, by=z, bxx=z, bxy=z, byy=z, g_n=gn, sf=np.ones(n))
        xw, yw = self._wrapped(x, y)
        s = self._bed.sample(xw, yw, vx, vy, gravity=self._g)
        bx, by = s.gradient_x, s.gradient_y
        return dict(
            bx=bx,
            by=by,
            bxx=s.hessian_xx,
            bxy=s.hessian_xy,
            byy=s.hessian_yy,
            g_n=np.full(n, self._g) if self._vertical_g else s.gravity_factor * self._g,
            sf=np.sqrt(1.0 + bx * bx + by * by),
        )

    def _length_bounds(self, ell_prev, skin):
        """Bounds of the next smoothing length (the pair lists are built for the upper one)."""
        lo = np.maximum(ell_prev / self._ELL_SKIN_MAX, self._ell_floor)
        hi = np.maximum(np.minimum(ell_prev * skin, self._ell_cap), lo)
        return lo, hi

    def _grown_past(self, ell, hi):
        """Particles whose smoothing length stopped at a list bound below the cap."""
        return (ell >= hi * (1.0 - 1e-12)) & (hi < self._ell_cap)

    def _heights(self, p, x, y, h_prev, lo, hi, pairs, gamma, aghost):
        with self._tick("summation"):
            h, ell, om = height_newton(
                pairs[0],
                pairs[1],
                x,
                y,
                self._km(p),
                h_prev,
                self._kappa_eff,
                lo,
                hi,
                self._kper[0],
                self._kper[1],
                self._newton_iterations,
                1e-6,
                self._kper[2],
                gamma,
                aghost,
            )
        return h, ell, om

    def _evaluate(
        self,
        xs,
        ys,
        vsx,
        vsy,
        xw,
        yw,
        vwx,
        vwy,
        hs0,
        ells0,
        hw0,
        ellw0,
        lists=None,
        fixed=None,
        walls=None,
        reuse=None,
    ):
        """All explicit accelerations and per-particle data at one stage.

        ``lists`` are the pair lists of the step's first stage (Verlet lists with a
        skin); they are reused while no particle has moved more than the skin allows,
        else rebuilt. ``fixed`` (the grad-h factors of both phases) keeps the given
        heights and smoothing lengths instead of iterating them (a refresh after a
        change of closure, pore pressure or velocity at fixed positions); ``reuse``
        (a previous evaluation at the same positions and lengths) supplies the cross
        heights and, unless ``reuse["velocity_changed"]``, the bed data.
        """
        s, w = self._s, self._w
        data = {}
        e = np.zeros(0)
        per = self._kper
        kys, kyw = self._ky(ys), self._ky(yw)
        vel, hts = (vsx, vsy, vwx, vwy), (hs0, hw0)
        if lists is not None and not self._lists_valid(lists, xs, kys, xw, kyw):
            lists = None
        if lists is None:
            lists = self._build_lists(xs, kys, ells0, xw, kyw, ellw0, vel, hts)
        ss, ww, sw, ws = lists["ss"], lists["ww"], lists["sw"], lists["ws"]
        los, his, low, hiw = lists["los"], lists["his"], lists["low"], lists["hiw"]
        gam_s, gam_w = np.ones(s.size), np.ones(w.size)
        wall_s = wall_w = None
        if walls is not None:  # a refresh at fixed state: the wall sums of that state
            gam_s, wall_s, gam_w, wall_w = walls
        elif self._wall_correction and self._closed.any():
            g, cl = self._grid, self._closed
            if s.size:
                gam_s, *wall_s = wall_kernel_fraction(
                    xs,
                    ys if self._dim == 1 else kys,
                    ells0,
                    self._x0,
                    self._y0,
                    g.dx,
                    g.dy,
                    cl,
                    self._wall_dist,
                    self._dim,
                )
            if w.size:
                gam_w, *wall_w = wall_kernel_fraction(
                    xw,
                    yw if self._dim == 1 else kyw,
                    ellw0,
                    self._x0,
                    self._y0,
                    g.dx,
                    g.dy,
                    cl,
                    self._wall_dist,
                    self._dim,
                )
        ag_s = wall_s[2] if wall_s is not None else np.zeros(s.size)
        ag_w = wall_w[2] if wall_w is not None else np.zeros(w.size)
        if fixed is not None:
            hs, ells, oms = (hs0, ells0, fixed[0]) if s.size else (e, e, e)
            hw, ellw, omw = (hw0, ellw0, fixed[1]) if w.size else (e, e, e)
        else:
            for attempt in range(2):
                hs, ells, oms = (
                    self._heights(s, xs, kys, hs0, los, his, ss, gam_s, ag_s)
                    if s.size
                    else (e, e, e)
                )
                hw, ellw, omw = (
                    self._heights(w, xw, kyw, hw0, low, hiw, ww, gam_w, ag_w)
                    if w.size
                    else (e, e, e)
                )
                mx = self._ELL_SKIN_MAX
                grow_s = self._grown_past(ells, his) & (lists["skins"][0] < mx)
                grow_w = self._grown_past(ellw, hiw) & (lists["skins"][1] < mx)
                if attempt or not (grow_s.any() or grow_w.any()):
                    break
                # a length reached the lists' bound: lists for the step's bound, here;
                # these particles keep the wider bound for a while
                self._wide_s[self._sid[grow_s]] = True
                self._wide_w[self._wid[grow_w]] = True
                skins = (np.where(grow_s, mx, lists["skins"][0]),
                         np.where(grow_w, mx, lists["skins"][1]))  # fmt: skip
                lists = self._build_lists(
                    xs, kys, lists["ell0"][0], xw, kyw, lists["ell0"][1], vel, hts, skins
                )
                ss, ww, sw, ws = lists["ss"], lists["ww"], lists["sw"], lists["ws"]
                los, his, low, hiw = lists["los"], lists["his"], lists["low"], lists["hiw"]
        if reuse is not None:  # same positions and lengths: the same cross heights
            hw_at_s = reuse["s"]["hcross"] if s.size else e
            hs_at_w = reuse["w"]["hcross"] if w.size else e
        elif s.size and w.size:
            with self._tick("summation"):
                hw_at_s = cross_height(
                    sw[0], sw[1], xs, kys, ells, xw, kyw, self._km(w), ellw, *per
                )
                hs_at_w = cross_height(
                    ws[0], ws[1], xw, kyw, ellw, xs, kys, self._km(s), ells, *per
                )
        else:
            hw_at_s = np.zeros(s.size)
            hs_at_w = np.zeros(w.size)
        if reuse is None:  # kernel truncation at walls: over the open part of the support
            hw_at_s, hs_at_w = hw_at_s / gam_s, hs_at_w / gam_w
        tl, nmin, sr = self._two_layer, self._n_min, self._s_r
        for key, p, x, y, ky, vx, vy, hp, ell, om, hc, pairs_cross, wall in (
            ("s", s, xs, ys, kys, vsx, vsy, hs, ells, oms, hw_at_s, sw, wall_s),
            ("w", w, xw, yw, kyw, vwx, vwy, hw, ellw, omw, hs_at_w, ws, wall_w),
        ):
            if p.size == 0:
                data[key] = None
                continue
            if key == "s":
                n, alpha, h, ha = closure(hp, hc, tl, nmin, sr)
                dpm = self._dp_mean
            else:
                n, alpha, h, ha = closure(hc, hp, tl, nmin, sr)
                if s.size and np.any(self._dp_mean != 0.0):
                    vals = np.ascontiguousarray(self._dp_mean[:, None])
                    dpm = shepard(
                        pairs_cross[0],
                        pairs_cross[1],
                        xw,
                        kyw,
                        ellw,
                        xs,
                        kys,
                        self._km(s),
                        hs,
                        ells,
                        vals,
                        *per,
                    )[0][:, 0]
                else:
                    dpm = np.zeros(p.size)
            if reuse is not None and not reuse["velocity_changed"]:
                bed = {k: reuse[key][k] for k in self._BED_KEYS}
            else:
                bed = self._bed_at(x, y, vx, vy)
            pc, fc = pressure_coefficients(
                key == "s", n, alpha, h, bed["g_n"], dpm, self._rho_s, self._rho_w, sr
            )
            c = np.sqrt(np.maximum(bed["g_n"] * h, 0.0))
            st, ix = ss if key == "s" else ww
            t_force = time.perf_counter()
            fx, fy, umax = momentum_sum(
                st,
                ix,
                x,
                ky,
                vx,
                vy,
                self._km(p),
                hp,
                ell,
                om,
                pc,
                fc,
                n,
                -1.0 if key == "s" else 1.0,
                c,
                self._av,
                *per,
            )
            if wall is not None:  # wall cells as mirror ghosts: their pressure force
                coef = np.where(hp > 0.0, 2.0 * pc / (om * np.where(hp > 0.0, hp, 1.0)), 0.0)
                fx = fx - coef * wall[0]
                fy = fy - coef * wall[1]
            if self._bed is None:
                ax = fx + self._g * math.sin(self._slope)
                ay = fy
            else:
                ax, ay = terrain_acceleration(
                    fx,
                    fy,
                    bed["bx"],
                    bed["by"],
                    bed["bxx"],
                    bed["bxy"],
                    bed["byy"],
                    vx,
                    vy,
                    self._g,
                )
            self._timings["forces"] += time.perf_counter() - t_force
            speed3 = np.sqrt(vx * vx + vy * vy + (bed["bx"] * vx + bed["by"] * vy) ** 2)
            if key == "s" and self._xi is not None:
                _, _, rhob, _ = densities(n, alpha, self._rho_s, self._rho_w, sr)
                tx, ty = voellmy_acceleration(
                    vx, vy, speed3, rhob, self._xi, self._g, bed["sf"], self._rho_s, hp
                )
                ax = ax + tx
                ay = ay + ty
            data[key] = dict(
                hp=hp,
                ell=ell,
                om=om,
                hcross=hc,
                n=n,
                alpha=alpha,
                h=h,
                ha=ha,
                ax=ax,
                ay=ay,
                speed3=speed3,
                umax=umax,
                pairs=(st, ix),
                **bed,
            )
        data["sw"], data["ws"] = sw, ws
        data["lists"] = lists
        data["walls"] = (gam_s, wall_s, gam_w, wall_w)
        return data

    # Verlet lists of a step: a smoothing length may grow to _ELL_SKIN times its
    # value l0 at the list build (if it reaches that, the lists are rebuilt for
    # _ELL_SKIN_MAX, the step's bound of the Newton iteration), and a particle may
    # move by its allowance d = _MOVE_SAFETY |v| dt_cfl + _MOVE_FLOOR l_initial (more:
    # the lists are rebuilt); pairs are kept within 2 max(l_i, l_j) + d_i + d_j of
    # the upper lengths, which covers every pair that can come within 2 max(l_i, l_j)
    # during the step
    _ELL_SKIN = 1.1
    _ELL_SKIN_MAX = 1.2
    _MOVE_SAFETY = 1.25
    _MOVE_FLOOR = 0.05

    def _step_bound(self, states):
        """An upper estimate of the next step from the phases' own heights (s): the
        criterion of :meth:`calc_time_step` without the compression term."""
        dt = self._max_dt
        for ell, vx, vy, h in states:
            if ell.size:
                wave = np.sqrt(self._g * np.maximum(h, 0.0))
                sp = np.hypot(vx, vy)
                dt_i = np.minimum(ell / (wave + 1e-12), self._grid.dx / (sp + 1e-12))
                dt = min(dt, float(self._cfl * np.min(dt_i)))
        return dt

    def _build_lists(self, xs, kys, ells0, xw, kyw, ellw0, vel, heights, skins=None):
        """Pair lists for a whole step, with the smoothing-length bounds they assume.

        ``vel`` = (vsx, vsy, vwx, vwy) and ``heights`` = (hs, hw) size the
        displacement allowances; ``skins`` (per particle, default ``_ELL_SKIN``)
        the growth of the smoothing lengths.
        """
        s, w = self._s, self._w
        if skins is None:
            mx, sk = self._ELL_SKIN_MAX, self._ELL_SKIN
            skins = (
                np.where(self._wide_s[self._sid], mx, sk) if s.size else np.zeros(0),
                np.where(self._wide_w[self._wid], mx, sk) if w.size else np.zeros(0),
            )
        los, his = self._length_bounds(ells0, skins[0])
        low, hiw = self._length_bounds(ellw0, skins[1])
        dt = self._step_bound(
            ((ells0, vel[0], vel[1], heights[0]), (ellw0, vel[2], vel[3], heights[1]))
        )
        if self._scheme == "verlet":  # lists of one evaluation: no displacement allowance
            ds, dw = np.zeros(s.size), np.zeros(w.size)
        else:
            floor = self._MOVE_FLOOR * self._ell0
            ds = self._MOVE_SAFETY * dt * np.hypot(vel[0], vel[1]) + floor
            dw = self._MOVE_SAFETY * dt * np.hypot(vel[2], vel[3]) + floor
        ss = self._pairs(xs, kys, his, xs, kys, his, 2.0, ds, ds) if s.size else None
        ww = self._pairs(xw, kyw, hiw, xw, kyw, hiw, 2.0, dw, dw) if w.size else None
        sw = ws = None
        if s.size and w.size:
            sw = self._pairs(xs, kys, his, xw, kyw, hiw, 2.0, ds, dw)
            with self._tick("neighbours"):
                ws = transpose_pairs(sw[0], sw[1], w.size)
        return dict(ss=ss, ww=ww, sw=sw, ws=ws, los=los, his=his, low=low, hiw=hiw, ds=ds,
                    dw=dw, xs=xs.copy(), ys=kys.copy(), xw=xw.copy(), yw=kyw.copy(),
                    ell0=(ells0, ellw0), skins=skins)  # fmt: skip

    def _lists_valid(self, lists, xs, kys, xw, kyw):
        """Every particle within its displacement allowance of where the lists were built."""
        for x, y, x0, y0, d0 in ((xs, kys, lists["xs"], lists["ys"], lists["ds"]),
                                 (xw, kyw, lists["xw"], lists["yw"], lists["dw"])):  # fmt: skip
            if x.size and x.shape == x0.shape:
                if np.any(np.hypot(x - x0, y - y0) > d0):
                    return False
            elif x.size != x0.size:
                return False
        return True

    def _update_cache(self):
        self._stale = False
        self._velocity_set = False
        s, w = self._s, self._w
        self._cache = self._evaluate(
            s.x,
            s.y,
            s.vx,
            s.vy,
            w.x,
            w.y,
            w.vx,
            w.vy,
            s.height,
            s.smoothing_length,
            w.height,
            w.smoothing_length,
        )
        self._store_heights(self._cache)

    _BED_KEYS = ("bx", "by", "bxx", "bxy", "byy", "g_n", "sf")

    def _refresh_cache(self):
        """Re-evaluate forces and closure at fixed positions, heights and lengths."""
        self._stale = False
        velocity_changed, self._velocity_set = self._velocity_set, False
        c = self._cache
        if c is None or (c["s"] is None and c["w"] is None):
            self._update_cache()
            return
        s, w = self._s, self._w
        e = np.zeros(0)
        oms = c["s"]["om"] if c["s"] is not None else e
        omw = c["w"]["om"] if c["w"] is not None else e
        self._cache = self._evaluate(
            s.x, s.y, s.vx, s.vy, w.x, w.y, w.vx, w.vy,
            s.height, s.smoothing_length, w.height, w.smoothing_length,
            lists=c["lists"], fixed=(oms, omw), walls=c["walls"],
            reuse=dict(c, velocity_changed=velocity_changed),
        )  # fmt: skip

    def _store_heights(self, data):
        for key, p in (("s", self._s), ("w", self._w)):
            if data[key] is not None:
                p.height = np.ascontiguousarray(data[key]["hp"])
                p.smoothing_length = np.ascontiguousarray(data[key]["ell"])

    def _acc(self, d, key, n):
        if d[key] is None:
            return np.zeros(n), np.zeros(n)
        return d[key]["ax"], d[key]["ay"]

    def _step(self, dt):
        if self._scheme == "verlet":
            self._step_verlet(dt)
        else:
            self._step_rk(dt)

    def _step_verlet(self, dt):
        """One velocity-Verlet step: one evaluation of the explicit forces per step.

        Positions from the step's initial accelerations ``a0`` with drag and
        friction integrated exactly (``x1 = x0 + dt vbar(a0)``); the explicit
        forces ``a1`` at ``x1`` (with the predicted velocities); the velocities
        from the exact drag/friction solve with the mean ``(a0 + a1) / 2``. Second
        order; ``a1`` is the next step's ``a0``.
        """
        s, w = self._s, self._w
        ns, nw = s.size, w.size
        x0 = [s.x.copy(), s.y.copy(), w.x.copy(), w.y.copy()]
        v0 = [s.vx.copy(), s.vy.copy(), w.vx.copy(), w.vy.copy()]
        d0 = self._cache
        f_s = self._friction(d0)
        a0 = [*self._acc(d0, "s", ns), *self._acc(d0, "w", nw)]
        with self._tick("interaction"):
            vs_p, vsb, _, vw_p, vwb, _, ctx = self._interaction(d0, v0, a0, f_s, dt)
        xn = [x0[0] + dt * vsb[:, 0], x0[1] + dt * vsb[:, 1],
              x0[2] + dt * vwb[:, 0], x0[3] + dt * vwb[:, 1]]  # fmt: skip
        vp = [np.ascontiguousarray(vs_p[:, 0]), np.ascontiguousarray(vs_p[:, 1]),
              np.ascontiguousarray(vw_p[:, 0]), np.ascontiguousarray(vw_p[:, 1])]  # fmt: skip
        codes, blocked = [], []
        for k in (0, 2):
            vx_before, vy_before = vp[k].copy(), vp[k + 1].copy()
            codes.append(self._walls(x0[k], x0[k + 1], xn[k], xn[k + 1], vp[k], vp[k + 1]))
            blocked.append(((vp[k] == 0.0) & (vx_before != 0.0),
                            (vp[k + 1] == 0.0) & (vy_before != 0.0)))  # fmt: skip
        d1 = self._evaluate(xn[0], xn[1], vp[0], vp[1], xn[2], xn[3], vp[2], vp[3],
                            d0["s"]["hp"] if ns else s.height,
                            d0["s"]["ell"] if ns else s.smoothing_length,
                            d0["w"]["hp"] if nw else w.height,
                            d0["w"]["ell"] if nw else w.smoothing_length)  # fmt: skip
        a1 = [*self._acc(d1, "s", ns), *self._acc(d1, "w", nw)]
        abar = [0.5 * (a0[i] + a1[i]) for i in range(4)]
        with self._tick("interaction"):
            vs1, _, _, vw1, _, _, _ = self._interaction(d0, v0, abar, f_s, dt, context=ctx, a1=a1)
        for v1, (bx, by) in ((vs1, blocked[0]), (vw1, blocked[1])):
            v1[bx, 0] = 0.0  # the walls' blocking of the predictor holds for the step
            v1[by, 1] = 0.0
        self._particle_steps += ns + nw
        self._n_steps += 1
        gone = self._finish_move("s", xn[0], xn[1], vs1, codes[0])
        gone |= self._finish_move("w", xn[2], xn[3], vw1, codes[1])
        if self._n_steps % self._SORT_EVERY == 0:
            self._sort_particles()
            self._wide_s[:] = False
            self._wide_w[:] = False
            gone = True
        if gone:  # particles left or were re-ordered: evaluate the new arrays
            self._update_cache()
        else:
            self._cache = d1
            self._store_heights(d1)

    def _walls(self, xo, yo, xn, yn, vx, vy):
        """Walls (in place) and periodic wrapping of new positions; location codes."""
        code = enforce_walls(
            xo, yo, xn, yn, vx, vy, self._x0, self._y0, self._grid.dx, self._grid.dy,
            self._closed, self._perx, self._pery,
        )  # fmt: skip
        wrap(xn, self._xmin, self._period_x)
        wrap(yn, self._ymin, self._period_y)
        return code

    def _finish_move(self, key, xn, yn, v1, code):
        """Store new positions and velocities; remove particles outside (True if any)."""
        p = self._s if key == "s" else self._w
        p.x, p.y = xn, yn
        p.vx = np.ascontiguousarray(v1[:, 0]) if p.size else np.zeros(0)
        p.vy = np.ascontiguousarray(v1[:, 1]) if p.size else np.zeros(0)
        return self._remove_outside(key, code == OUTSIDE)

    def _remove_outside(self, key, gone):
        """Take the particles flagged ``gone`` out (outflow tallies); True if any."""
        if not gone.any():
            return False
        p = self._s if key == "s" else self._w
        vol = float(p.volume[gone].sum())
        keep = ~gone
        if key == "s":
            self._out_s += vol
            self._s = p.select(keep)
            self._sid = self._sid[keep]
            self._dp_b = self._dp_b[keep]
            self._dp_mean = self._dp_mean[keep]
        else:
            self._out_w += vol
            self._w = p.select(keep)
            self._wid = self._wid[keep]
        return True

    def _step_rk(self, dt):
        s, w = self._s, self._w
        ns, nw = s.size, w.size
        x0 = [s.x.copy(), s.y.copy(), w.x.copy(), w.y.copy()]
        v0 = [s.vx.copy(), s.vy.copy(), w.vx.copy(), w.vy.copy()]
        d1 = self._cache
        f_s = self._friction(d1)
        # friction of moving solids, frozen along their direction, enters the RK
        # stage states (not the mean explicit acceleration handed to the interaction)
        sp = np.sqrt(v0[0] ** 2 + v0[1] ** 2)
        moving = sp > 1e-9
        fq = np.zeros(ns)
        if ns:
            ex = np.where(moving, v0[0] / np.where(moving, sp, 1.0), 0.0)
            ey = np.where(moving, v0[1] / np.where(moving, sp, 1.0), 0.0)
            q = np.sqrt(1.0 + (d1["s"]["bx"] * ex + d1["s"]["by"] * ey) ** 2)
            fq = np.where(moving, f_s / q, 0.0)
            # never let the frozen friction reverse the motion within a stage
            fq = np.minimum(fq, sp / dt)
            fric = [-fq * ex, -fq * ey, np.zeros(nw), np.zeros(nw)]
        else:
            fric = [np.zeros(0), np.zeros(0), np.zeros(nw), np.zeros(nw)]
        a1 = [*self._acc(d1, "s", ns), *self._acc(d1, "w", nw)]
        hl = [s.height, s.smoothing_length, w.height, w.smoothing_length]

        def stage(c, vst, ast, d_prev):
            xs = [x0[i] + c * dt * vst[i] for i in range(4)]
            vs = [v0[i] + c * dt * (ast[i] + fric[i]) for i in range(4)]
            hs0 = d_prev["s"]["hp"] if d_prev["s"] is not None else hl[0]
            es0 = d_prev["s"]["ell"] if d_prev["s"] is not None else hl[1]
            hw0 = d_prev["w"]["hp"] if d_prev["w"] is not None else hl[2]
            ew0 = d_prev["w"]["ell"] if d_prev["w"] is not None else hl[3]
            d = self._evaluate(
                xs[0],
                xs[1],
                vs[0],
                vs[1],
                xs[2],
                xs[3],
                vs[2],
                vs[3],
                hs0,
                es0,
                hw0,
                ew0,
                lists=d_prev["lists"],
            )
            return vs, [*self._acc(d, "s", ns), *self._acc(d, "w", nw)], d

        if self._scheme == "rk4":
            v2, a2, d2 = stage(0.5, v0, a1, d1)
            v3, a3, d3 = stage(0.5, v2, a2, d2)
            v4, a4, _ = stage(1.0, v3, a3, d3)
            x_rk = [x0[i] + dt / 6.0 * (v0[i] + 2 * v2[i] + 2 * v3[i] + v4[i]) for i in range(4)]
            abar = [(a1[i] + 2 * a2[i] + 2 * a3[i] + a4[i]) / 6.0 for i in range(4)]
        else:
            v2, a2, _ = stage(0.5, v0, a1, d1)
            x_rk = [x0[i] + dt * v2[i] for i in range(4)]
            abar = list(a2)
        with self._tick("interaction"):
            vs1, vsb, held, vw1, vwb, (pi, pj, phi), _ = self._interaction(d1, v0, abar, f_s, dt)
        # positions: the interaction's mean velocity plus the RK scheme's higher-order
        # residual (RK position minus its own first two Taylor terms); co-located
        # partners share the mass-weighted residual of the pair, so that locked
        # phases move together
        res = [x_rk[i] - x0[i] - dt * (v0[i] + 0.5 * dt * (abar[i] + fric[i])) for i in range(4)]
        res[0][held] = 0.0  # a held solid does not move; water next to it follows
        res[1][held] = 0.0
        if pi.size:
            ms_p = self._rho_s * d1["s"]["hp"][pi]
            mw_p = self._rho_w * d1["w"]["hp"][pj]
            ws_p = np.where(held[pi], 1.0, ms_p / (ms_p + mw_p))
            for a, b in ((0, 2), (1, 3)):
                mix = ws_p * res[a][pi] + (1.0 - ws_p) * res[b][pj]
                res[a][pi] += phi * (mix - res[a][pi])
                res[b][pj] += phi * (mix - res[b][pj])
        xs_new = x0[0] + dt * vsb[:, 0] + res[0]
        ys_new = x0[1] + dt * vsb[:, 1] + res[1]
        xw_new = x0[2] + dt * vwb[:, 0] + res[2]
        yw_new = x0[3] + dt * vwb[:, 1] + res[3]
        self._particle_steps += ns + nw
        self._n_steps += 1
        self._apply_boundaries("s", x0[0], x0[1], xs_new, ys_new, vs1)
        self._apply_boundaries("w", x0[2], x0[3], xw_new, yw_new, vw1)
        if self._n_steps % self._SORT_EVERY == 0:
            self._sort_particles()
            self._wide_s[:] = False
            self._wide_w[:] = False
        self._update_cache()

    _SORT_EVERY = 50  # steps between spatial re-orderings of the particle arrays

    def _sort_particles(self):
        """Re-order particles by cell (memory locality for the pair loops).

        Deterministic (depends on positions only); ids and per-particle pore
        pressures follow their particles.
        """
        cell = 2.0 * self._ell0
        for key in ("s", "w"):
            p = self._s if key == "s" else self._w
            if p.size < 2:
                continue
            cx = np.floor((p.x - self._xmin) / cell).astype(np.int64)
            cy = np.floor((p.y - self._ymin) / cell).astype(np.int64)
            order = np.lexsort((p.x, cx, cy))
            sorted_p = ParticleSet(p.phase, **{k: a[order] for k, a in p.arrays().items()})
            if key == "s":
                self._s = sorted_p
                self._sid = self._sid[order]
                self._dp_b = self._dp_b[order]
                self._dp_mean = self._dp_mean[order]
            else:
                self._w = sorted_p
                self._wid = self._wid[order]

    def _friction(self, d):
        """Coulomb friction deceleration of each solid particle (m/s2, along the bed)."""
        ns = self._s.size
        if ns == 0:
            return np.zeros(0)
        ds = d["s"]
        _, _, _, rhop = densities(ds["n"], ds["alpha"], self._rho_s, self._rho_w, self._s_r)
        return coulomb_deceleration(
            np.full(ns, self._tan_phi),
            rhop,
            ds["g_n"],
            ds["h"],
            self._dp_b,
            ds["sf"],
            self._rho_s,
            ds["hp"],
        )

    def _interaction(self, d, v0, abar, f_s, dt, weights=None, context=None, a1=None):
        """Exact drag and Coulomb stopping, per particle (see kernels.interaction).

        The other phase's velocity and acceleration at a particle are taken as
        the particle's own values plus the difference of the two phases'
        Shepard interpolants at its position, both with the particle's kernel:
        smoothing errors then cancel, so two phases that move together see no
        relative velocity and stay together.

        ``context`` (returned by a call at the same evaluation ``d``, velocities
        ``v0`` and friction ``f_s``, with accelerations ``a0``) and ``a1`` make this
        call the corrector with ``abar = (a0 + a1) / 2``: the other phase's velocities,
        heights, porosities and drag coefficients are those of the context, and
        only ``a1`` is interpolated (the interpolants are linear in the values).
        Returns ``(vs1, vsb, held, vw1, vwb, partners, context)``.
        """
        if context is None:
            ctx = self._interaction_context(d, v0, abar, f_s, weights)
        else:
            ctx = dict(context)
            own_s, own_w = ctx["own_s"].copy(), ctx["own_w"].copy()
            a1_s, a1_w = np.column_stack((a1[0], a1[1])), np.column_stack((a1[2], a1[3]))
            own_s[:, 2], own_s[:, 3] = abar[0], abar[1]
            own_w[:, 2], own_w[:, 3] = abar[2], abar[3]
            ctx["own_s"], ctx["own_w"] = own_s, own_w
            if own_s.shape[0] and own_w.shape[0]:
                w_at_s, s_at_w = ctx["w_at_s"].copy(), ctx["s_at_w"].copy()
                x_s, x_w = self._cross_values(a1_s, a1_w, ctx)
                w_at_s[:, 2:4] = 0.5 * (w_at_s[:, 2:4] + x_s)
                s_at_w[:, 2:4] = 0.5 * (s_at_w[:, 2:4] + x_w)
                ctx["w_at_s"], ctx["s_at_w"] = w_at_s, s_at_w
        vs1, vsb, held, vw1, vwb = self._interaction_solve(d, ctx, f_s, dt)
        return vs1, vsb, held, vw1, vwb, ctx["partners"], ctx

    def _interaction_context(self, d, v0, acc, f_s, weights=None):
        """Inputs of the exact solve: own and other-phase velocities and
        accelerations, heights and drag coefficients at both phases' particles."""
        ns, nw = self._s.size, self._w.size
        rs, rw, g = self._rho_s, self._rho_w, self._g
        own_s = np.ascontiguousarray(np.column_stack((v0[0], v0[1], acc[0], acc[1])))
        own_w = np.ascontiguousarray(np.column_stack((v0[2], v0[3], acc[2], acc[3])))
        ctx = dict(own_s=own_s, own_w=own_w, weights=weights)
        e = np.zeros(0, dtype=np.int64)
        if ns and nw:
            ds, dw = d["s"], d["w"]
            if weights is None:  # the four Shepard interpolations' weights at this state
                ctx["weights"] = self._shepard_weights(d)
            # a co-located particle of the other phase carries that phase's value at
            # the point: blend it in, so that partners solve the same local problem
            i, j, phi = ctx["partners"] = self._partner_weights(ds["ell"], dw["ell"])
            w_at_s, s_at_w, f_at_w = self._cross_values(own_s, own_w, ctx, f_s)
            hw_at, hs_at = ds["hcross"].copy(), dw["hcross"].copy()
            n_s, n_w = ds["n"].copy(), dw["n"].copy()
            if i.size:
                hw_at[i] = phi * dw["hp"][j] + (1.0 - phi) * hw_at[i]
                hs_at[j] = phi * ds["hp"][i] + (1.0 - phi) * hs_at[j]
                # and for the drag, both take the mean of the two closures' porosities
                n_s[i] = (1.0 - 0.5 * phi) * ds["n"][i] + 0.5 * phi * dw["n"][j]
                n_w[j] = (1.0 - 0.5 * phi) * dw["n"][j] + 0.5 * phi * ds["n"][i]
        else:
            w_at_s, s_at_w, f_at_w = np.zeros((ns, 4)), np.zeros((nw, 4)), np.zeros(nw)
            hw_at, hs_at = np.zeros(ns), np.zeros(nw)
            ctx["partners"] = (e, e, np.zeros(0))
            n_s = d["s"]["n"] if ns else np.zeros(0)
            n_w = d["w"]["n"] if nw else np.zeros(0)
        ctx.update(w_at_s=w_at_s, s_at_w=s_at_w, f_at_w=f_at_w, hw_at=hw_at, hs_at=hs_at)
        if ns:
            ctx["c_s"] = drag_coefficient(n_s, hw_at, rs, rw, g, self._vt, self._m_exp)
        if nw:
            ctx["c_w"] = drag_coefficient(n_w, d["w"]["hp"], rs, rw, g, self._vt, self._m_exp)
        return ctx

    def _cross_values(self, vals_s, vals_w, ctx, f_s=None):
        """The other phase's values at each particle, ``(at solids, at water)``, and
        with ``f_s`` also the solids' friction interpolated at the water particles.

        Own value plus the difference of the two phases' Shepard interpolants with
        the particle's kernel, blended with a co-located partner's value; linear in
        the values. ``vals_s`` (ns, q) and ``vals_w`` (nw, q), C-contiguous.
        """
        (ss, ww, sw, ws), (w_ss, w_ww, w_sw, w_ws) = ctx["weights"]
        q = vals_s.shape[1]
        src = vals_s if f_s is None else np.ascontiguousarray(np.column_stack((vals_s, f_s)))
        sm_ss = apply_weights(ss[0], ss[1], w_ss, vals_s)
        sm_ws = apply_weights(sw[0], sw[1], w_sw, vals_w)
        sm_ww = apply_weights(ww[0], ww[1], w_ww, vals_w)
        sm_sw = apply_weights(ws[0], ws[1], w_ws, src)
        w_at_s = vals_s + (sm_ws - sm_ss)
        s_at_w = vals_w + (sm_sw[:, :q] - sm_ww)
        i, j, phi = ctx["partners"]
        if i.size:
            p1, q1 = phi[:, None], 1.0 - phi[:, None]
            w_at_s[i] = p1 * vals_w[j] + q1 * w_at_s[i]
            s_at_w[j] = p1 * vals_s[i] + q1 * s_at_w[j]
        if f_s is None:
            return w_at_s, s_at_w
        f_at_w = np.ascontiguousarray(sm_sw[:, q])
        if i.size:
            f_at_w[j] = phi * f_s[i] + (1.0 - phi) * f_at_w[j]
        return w_at_s, s_at_w, f_at_w

    def _interaction_solve(self, d, ctx, f_s, dt):
        """The exact two-body solve of both phases from an interaction context."""
        ns, nw = self._s.size, self._w.size
        rs, rw, g = self._rho_s, self._rho_w, self._g
        eps = 1e-9
        vs1, vsb, held = np.zeros((ns, 2)), np.zeros((ns, 2)), np.zeros(ns, dtype=bool)
        vw1, vwb = np.zeros((nw, 2)), np.zeros((nw, 2))
        own_s, own_w, w_at_s, s_at_w = ctx["own_s"], ctx["own_w"], ctx["w_at_s"], ctx["s_at_w"]

        def cols(a, k):
            return np.ascontiguousarray(a[:, k : k + 2])

        if ns:
            ds = d["s"]
            vs1, vsb, held = interaction_update(
                True, rs * ds["hp"], rw * ctx["hw_at"], ctx["c_s"], cols(own_s, 0),
                cols(w_at_s, 0), cols(own_s, 2), cols(w_at_s, 2), f_s, ds["bx"], ds["by"],
                dt, eps,
            )  # fmt: skip
        if nw:
            dw = d["w"]
            vw1, vwb, _ = interaction_update(
                False, rs * ctx["hs_at"], rw * dw["hp"], ctx["c_w"], cols(s_at_w, 0),
                cols(own_w, 0), cols(s_at_w, 2), cols(own_w, 2), ctx["f_at_w"], dw["bx"],
                dw["by"], dt, eps,
            )  # fmt: skip
            if self._manning > 0.0:
                bxw, byw = dw["bx"], dw["by"]
                vx, vy = vw1[:, 0].copy(), vw1[:, 1].copy()
                vbx, vby = vwb[:, 0].copy(), vwb[:, 1].copy()
                sp = np.sqrt(vx * vx + vy * vy + (bxw * vx + byw * vy) ** 2)
                manning_implicit(vx, vy, vbx, vby, sp, dw["h"] / dw["sf"], self._manning, g, dt)
                vw1 = np.column_stack((vx, vy))
                vwb = np.column_stack((vbx, vby))
        return vs1, vsb, held, vw1, vwb

    def _shepard_weights(self, d):
        """Pair lists and Shepard weights of the interaction at evaluation ``d``:
        solid->solid, water->water, water at solids, solids at water."""
        s, w = self._s, self._w
        ds, dw = d["s"], d["w"]
        kys, kyw = self._ky(s.y), self._ky(w.y)
        per = self._kper
        lists = (ds["pairs"], dw["pairs"], d["sw"], d["ws"])
        args = (
            (s.x, kys, ds["ell"], s.x, kys, self._km(s), ds["hp"]),
            (w.x, kyw, dw["ell"], w.x, kyw, self._km(w), dw["hp"]),
            (s.x, kys, ds["ell"], w.x, kyw, self._km(w), dw["hp"]),
            (w.x, kyw, dw["ell"], s.x, kys, self._km(s), ds["hp"]),
        )
        wts = tuple(shepard_weights(*pl, *a, *per) for pl, a in zip(lists, args, strict=True))
        return lists, wts

    _PARTNER_RADIUS = 0.1  # co-location radius, in smoothing lengths

    def _partner_weights(self, ell_s, ell_w):
        """Co-located solid/water partners and their blending weights.

        Particles of the two phases seeded at the same lattice point are partners.
        Returns the current indices ``(i_solid, j_water)`` of the partners still
        within ``_PARTNER_RADIUS`` mean smoothing lengths of each other and the
        weight ``phi = (1 - (d / r)^2)^2`` (1 when co-located, 0 at the radius).
        """
        e = np.zeros(0, dtype=np.int64)
        s, w = self._s, self._w
        if s.size == 0 or w.size == 0 or self._partner.size == 0:
            return e, e, np.zeros(0)
        pid = self._partner[self._sid]
        pos_w = np.full(max(int(self._wid.max()), int(self._partner.max())) + 1, -1, np.int64)
        pos_w[self._wid] = np.arange(w.size)
        i = np.flatnonzero(pid >= 0)
        j = pos_w[pid[i]]
        i, j = i[j >= 0], j[j >= 0]
        ddx = s.x[i] - w.x[j]
        if self._perx:
            ddx -= self._period_x * np.round(ddx / self._period_x)
        ddy = self._ky(s.y[i]) - self._ky(w.y[j])
        if self._kper[1] > 0.0:
            ddy -= self._kper[1] * np.round(ddy / self._kper[1])
        r = self._PARTNER_RADIUS * 0.5 * (ell_s[i] + ell_w[j])
        q = (ddx * ddx + ddy * ddy) / (r * r)
        near = q < 1.0
        return i[near], j[near], (1.0 - q[near]) ** 2

    def _apply_boundaries(self, key, xo, yo, xn, yn, v1):
        p = self._s if key == "s" else self._w
        vx = np.ascontiguousarray(v1[:, 0]) if p.size else np.zeros(0)
        vy = np.ascontiguousarray(v1[:, 1]) if p.size else np.zeros(0)
        xn = np.ascontiguousarray(xn)
        yn = np.ascontiguousarray(yn)
        code = self._walls(xo, yo, xn, yn, vx, vy)
        p.x, p.y, p.vx, p.vy = xn, yn, vx, vy
        self._remove_outside(key, code == OUTSIDE)

    # ---------------------------------------------------------------- output
    _WINDOW_MARGIN = 3  # nodes around the particles' bounding box in the active window

    def _bbox(self):
        """Node-index box (r0, r1, c0, c1) around all particles, with a margin."""
        g = self._grid
        nr, nc = g.shape
        xs = [p.x for p in (self._s, self._w) if p.size]
        if not xs:
            return None
        ys = [p.y for p in (self._s, self._w) if p.size]
        xmin = min(float(a.min()) for a in xs)
        xmax = max(float(a.max()) for a in xs)
        ymin = min(float(a.min()) for a in ys)
        ymax = max(float(a.max()) for a in ys)
        m = self._WINDOW_MARGIN
        c0 = max(int(math.floor((xmin - self._x0) / g.dx)) - m, 0)
        c1 = min(int(math.floor((xmax - self._x0) / g.dx)) + m + 2, nc)
        r0 = max(int(math.floor((ymin - self._y0) / g.dy)) - m, 0)
        r1 = min(int(math.floor((ymax - self._y0) / g.dy)) + m + 2, nr)
        if self._perx:
            c0, c1 = 0, nc
        if self._pery:
            r0, r1 = 0, nr
        return r0, r1, c0, c1

    @property
    def active_window(self):
        """``(row_slice, col_slice)`` of the node block that the last update of the node
        fields covered: every node outside it holds no flow (instantaneous fields 0)."""
        r0, r1, c0, c1 = self._win
        return slice(r0, r1), slice(c0, c1)

    def window_totals(self, phase: str, q):
        """Node totals (2-D, over :attr:`active_window`) of a per-particle quantity ``q``.

        Bilinear (cloud-in-cell) weights as in :func:`particle_totals_at_nodes`,
        restricted to the active window (which holds every particle). ``q`` of
        shape ``(n,)`` (or a scalar) gives one 2-D array; ``(n, k)`` gives ``k``
        of them, shape ``(k, rows, cols)``, in one pass over the particles.
        """
        p = self._s if phase == "solid" else self._w
        rs, cs = self.active_window
        q = np.asarray(q, dtype=np.float64)
        k = q.shape[1] if q.ndim == 2 else 1
        out = np.zeros((k, rs.stop - rs.start, cs.stop - cs.start))
        if p.size and out.size:
            g = self._grid
            nr, nc = g.shape
            # particles in the outer half cells (inside the domain, beyond the node span)
            # and across a periodic seam go to the edge nodes: totals stay exact
            x = np.clip(p.x, self._x0, self._x0 + (nc - 1) * g.dx)
            y = np.clip(p.y, self._y0, self._y0 + (nr - 1) * g.dy)
            qc = np.ascontiguousarray(np.broadcast_to(q.reshape(-1, k) if q.ndim else q,
                                                      (p.size, k)))  # fmt: skip
            lost = scatter_columns_to_nodes(
                np.ascontiguousarray(x), np.ascontiguousarray(y), qc,
                self._x0 + cs.start * g.dx, self._y0 + rs.start * g.dy, g.dx, g.dy,
                np.ascontiguousarray(self._closed[rs, cs]), out,
            )  # fmt: skip
            if lost:
                raise TransferError(
                    f"{lost} particle(s) lie outside the grid or among closed nodes"
                )
        return out if q.ndim == 2 else out[0]

    def window_view(self, name: str):
        """Writable 2-D view of node field ``name`` over :attr:`active_window`."""
        rs, cs = self.active_window
        return self._grid.at_node[name].reshape(self._grid.shape)[rs, cs]

    def _push_to_grid(self, initial=False):
        g = self._grid
        nr, nc = g.shape
        box = self._bbox()
        prev = getattr(self, "_box", None)
        if box is None and prev is None:
            win = (0, nr, 0, nc) if initial else (0, 0, 0, 0)
        elif box is None:
            win = prev
        elif prev is None:
            win = box if not initial else (0, nr, 0, nc)
        else:  # union with the previous box: nodes the flow has left are reset
            win = (min(box[0], prev[0]), max(box[1], prev[1]),
                   min(box[2], prev[2]), max(box[3], prev[3]))  # fmt: skip
        self._box = box
        self._win = win
        area = g.dx * g.dy
        s, w = self._s, self._w
        # per phase, in one pass: volume, momentum (x, y) and basal pore pressure totals
        tot = {}
        for key, p in (("s", s), ("w", w)):
            p_part = 0.0
            if p.size:
                c = self._cache[key]
                p_part = self._rho_w * c["g_n"] * c["alpha"] * c["h"]
                if key == "s":
                    p_part = p_part + self._dp_b
            v = p.volume
            cols = np.column_stack((v, v * p.vx, v * p.vy, v * p_part)) if p.size else None
            cols = np.zeros((0, 4)) if cols is None else cols
            tot[key] = self.window_totals("solid" if key == "s" else "water", cols)
        vs, vw = tot["s"][0], tot["w"][0]
        hs, hw = vs / area, vw / area
        n, alpha, h, _ = closure(hs.ravel(), hw.ravel(), self._two_layer, self._n_min, self._s_r)
        n, alpha, h = n.reshape(hs.shape), alpha.reshape(hs.shape), h.reshape(hs.shape)
        view = self.window_view
        view("debris_flow__solid_depth")[:] = hs
        view("debris_flow__water_depth")[:] = hw
        view("debris_flow__depth")[:] = h
        view("debris_flow__porosity")[:] = np.where(h > 0.0, n, 0.0)
        # volume-weighted means of the solid where present, else of the water
        only_w = (vs <= 0) & (vw > 0)
        ux, uy, pb = np.zeros(hs.shape), np.zeros(hs.shape), np.zeros(hs.shape)
        for out, c in ((ux, 1), (uy, 2), (pb, 3)):
            np.divide(tot["s"][c], vs, out=out, where=vs > 0)
            out[only_w] = tot["w"][c][only_w] / vw[only_w]
        view("debris_flow__x_velocity")[:] = ux
        view("debris_flow__y_velocity")[:] = uy
        speed = np.sqrt(ux * ux + uy * uy)
        view("debris_flow__speed")[:] = speed
        view("debris_flow__basal_pore_pressure")[:] = pb
        _, _, rhob, _ = densities(n, alpha, self._rho_s, self._rho_w, self._s_r)
        rhob = np.where(hs > 0, rhob, self._rho_w)
        for name, val in (("debris_flow__maximum_depth", h),
                          ("debris_flow__maximum_speed", speed),
                          ("debris_flow__maximum_impact_pressure", rhob * speed**2)):  # fmt: skip
            v = view(name)
            np.maximum(v, val, out=v)
        arr = view("debris_flow__arrival_time")
        new = np.isnan(arr) & (h >= self._arrival_depth)
        arr[new] = 0.0 if initial else self._time


def _colocated_partners(solid, water):
    """For each solid particle (by seeding index), the water particle seeded at the
    same point, or -1."""
    out = np.full(solid.size, -1, dtype=np.int64)
    if solid.size == 0 or water.size == 0:
        return out
    # points as complex numbers: numpy sorts and searches them lexicographically
    kw = water.x + 1j * water.y
    order = np.argsort(kw, kind="stable")
    sorted_w = kw[order]
    ks = solid.x + 1j * solid.y
    pos = np.minimum(np.searchsorted(sorted_w, ks), water.size - 1)
    hit = sorted_w[pos] == ks
    out[hit] = order[pos[hit]]
    return out


def _positive(name, value):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive number, got {value!r}") from None
    if not (v > 0.0 and np.isfinite(v)):
        raise ValueError(f"{name} must be positive, got {value!r}")
    return v
