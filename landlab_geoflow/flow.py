"""SPHTwoPhaseFlow: the two-phase depth-integrated SPH solver on a Landlab DEM.

The component owns two sets of SPH particles, the solid skeleton and the pore
water, moving over the grid's ``topographic__elevation`` (equations: the theory
page ``docs/flow.md``). It is a thin facade over the solver's rooms in
:mod:`landlab_geoflow.solver` (parameters, domain, two-phase state, neighbour
lists, stage evaluation, interphase interaction, time integrator, grid output),
which in turn call the numba kernels of :mod:`landlab_geoflow.kernels`.
"""

from __future__ import annotations

import warnings

import numpy as np
from landlab import Component, RasterModelGrid

from .citation import CITATION
from .failures import FlowFailure
from .kernels.free_water import pore_drag_heights
from .node_parameters import NodeMap, node_parameter
from .particles import RELEASE_SOLID, RELEASE_WATER, seed_particles
from .solver.domain import Domain
from .solver.grid_output import OUTPUT_FIELDS, GridOutput, sample_points
from .solver.integrator import make_integrator
from .solver.interphase import Interphase, drag_permeability
from .solver.neighbour_lists import NeighbourLists
from .solver.parameters import SPATIAL, ClosureMode, FlowParameters, check_map
from .solver.stage import Stage, StageEvaluator, closure_report
from .solver.state import ReadOnlyParticles, TwoPhaseState
from .solver.time_step import particle_time_steps, time_step_limiter
from .solver.timings import Timings

__all__ = ["SPHTwoPhaseFlow"]


def _settable(name, doc):
    """A parameter property, validated and applied from the next step on when set; a
    parameter given per node reads as its node array (the field itself when named)."""

    def getter(self):
        v = getattr(self._params, name)
        return v.values if isinstance(v, NodeMap) else v

    def setter(self, value):
        self._set_parameter(name, value)

    return property(getter, setter, doc=doc)


def _read_only(name, doc):
    """A read-only parameter property."""
    return property(lambda self: getattr(self._params, name), doc=doc)


class SPHTwoPhaseFlow(Component):
    """Two-phase (solid skeleton + pore water) depth-integrated SPH flow on a DEM.

    Two sets of SPH particles move in the horizontal plane over
    ``topographic__elevation`` (DEM mode: vertical heights, bed-normal gravity
    ``g_eff`` with the curvature term, constraint acceleration from the bed
    gradient; docs/flow.md, Terrain). Heights come from SPH summation with variable
    smoothing length (Rodriguez-Paz & Bonet 2005); momentum follows the
    corrected momentum equations (docs/flow.md, Momentum); basal resistance is
    Coulomb friction on the effective stress (with an optional Voellmy turbulent
    term) for the solid and Manning's law for the water; the drag (paper eq 35)
    and Coulomb stopping are integrated exactly (docs/flow.md, Drag). Time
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
    basal_friction_angle : float, str or array_like
        Basal friction angle of the solid (degrees, in [0, 90)).
    turbulence_coefficient : float, str, array_like or None
        Voellmy xi (m/s2, > 0); None (default) switches the turbulent term off.
    manning_n : float, str or array_like
        Manning coefficient of the water phase (s m^-1/3, >= 0).
    terminal_velocity : float, str or array_like
        V_T in the drag law (m/s, > 0).

        These four take a number, the name of a node field or one value per node
        (Landlab's "float, field name or array"): each particle then reads the
        bilinear interpolation of the map over its cell at every evaluation (closed
        nodes are never read; a field named here is followed when a coupled model
        changes it). Every open node must hold a value in the parameter's range.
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
        bed-normal thin-layer theory on slopes, docs/flow.md, Terrain) or plain ``g`` (the
        shallow-water form, exactly well balanced for a lake at rest; V11, docs/index.md).
    wall_correction : bool
        Divide the SPH heights of particles next to CLOSED nodes by the fraction of
        their kernel over open cells (default True), so that walls do not lower the
        heights and pull the flow toward them.
    dimension : {2, 1}
        2 (default): 2-D SPH in the horizontal plane. 1: 1-D SPH along x on a
        grid whose top and bottom edges are LOOPED; particles at the same x in
        different rows act as one column (mass per unit width = volume / strip
        width), as in the paper's 1-D dam break and the analytic tests.
    smoothing_length_law : {"covering", "isotropic", "stretched"}
        2-D only. "covering" (default): ``l = max(kappa (m / h)^(1/2), d)`` with ``d`` the
        particle's coverage distance (the larger, over the x and y axes, of the
        distance to the nearer of its nearest neighbours on the two sides), so that a
        particle stretched along the flow keeps the neighbours ahead of and behind it;
        where ``d`` sets ``l`` the height is the plain kernel sum. Particles lighter
        than 1 % of their set's mass-weighted mean mass (e.g. entrainment's new water
        particles) keep the isotropic law and are left out of the other particles'
        coverage distances. "isotropic": ``l = kappa (m / h)^(1/2)``, whose thin
        fronts stall.
        "stretched": the isotropic law up to 1.5 seeding areas ``m / h``, then ``l``
        grows like the area (the 1-D law). docs/flow.md, Fronts.
    partner_coupling : {"nearest", "none"}
        "nearest" (default): a solid and a water particle that are each other's
        nearest particle of the other phase and closer than 0.1 smoothing lengths
        are partners: each takes the other's values in the exact drag solve
        (blended by distance) and the Runge-Kutta schemes share their position
        residual, so that locked phases move together. "none": every particle sees
        the other phase through the Shepard interpolants only (docs/flow.md, Drag).
    max_porosity : float
        The skeleton's loosest packing n_max, in (0, 1]. Water beyond the pore
        volume ``n_max h_s / (1 - n_max)`` is free water: no porous drag, a laminar
        film drag and Manning's resistance against the skeleton surface and the
        uncovered bed (docs/free_water.md). 1 (default): no free water, every
        mixture is one porous medium.

    Notes
    -----
    Per phase the momentum balance holds the SPH pressure terms of the two-layer
    closure, the bed's constraint and curvature terms, basal resistance (Coulomb on
    the effective stress for the solid, Manning for the water) and the drag
    ``C (v_w - v_s)``, ``C = (h_w/n) n (1-n)(rho_s - rho_w) g / (V_T n^m)``. The
    equations as implemented, every choice where the paper is ambiguous and the
    verification numbers are on the theory page ``docs/flow.md``.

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
    >>> round(elapsed, 12), round(flow.solid_volume, 9), round(v0, 9)  # volume kept
    (0.2, 14.5, 14.5)
    >>> round(float(grid.at_node["debris_flow__maximum_depth"].max()), 3)
    1.0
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
        **OUTPUT_FIELDS,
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
        smoothing_length_law="covering",
        partner_coupling="nearest",
        max_porosity=1.0,
    ):
        if not isinstance(grid, RasterModelGrid):
            raise ValueError("SPHTwoPhaseFlow needs a RasterModelGrid")
        if not np.isclose(grid.dx, grid.dy):
            raise ValueError("SPHTwoPhaseFlow needs square cells (dx == dy)")
        super().__init__(grid)
        self._params = FlowParameters(
            solid_density=solid_density,
            water_density=water_density,
            basal_friction_angle=self._spatial("basal_friction_angle", basal_friction_angle),
            turbulence_coefficient=self._spatial("turbulence_coefficient", turbulence_coefficient),
            manning_n=self._spatial("manning_n", manning_n),
            terminal_velocity=self._spatial("terminal_velocity", terminal_velocity),
            drag_exponent=drag_exponent,
            particle_spacing=grid.dx if particle_spacing is None else particle_spacing,
            smoothing_ratio=smoothing_ratio,
            cfl=cfl,
            gravity=gravity,
            artificial_viscosity=artificial_viscosity,
            bed_slope_angle=bed_slope_angle,
            arrival_depth=arrival_depth,
            max_time_step=max_time_step,
            time_scheme=time_scheme,
            dimension=dimension,
            pressure_gravity=pressure_gravity,
            wall_correction=wall_correction,
            smoothing_length_law=smoothing_length_law,
            partner_coupling=partner_coupling,
            max_porosity=max_porosity,
        )
        prm = self._params
        self._domain = Domain(grid, prm)
        solid, water = seed_particles(
            grid, particle_spacing=prm.particle_spacing, smoothing_ratio=prm.smoothing_ratio
        )
        self._state = TwoPhaseState(solid, water)
        self._timings = Timings()
        self._build_rooms()
        self._time = 0.0
        self._n_steps = 0
        self._particle_steps = 0
        self._stage = None
        self._stale = False  # forces to re-evaluate (pore pressure or velocity were set)
        self._velocity_set = False
        self._warned_periods = set()  # looped axes already warned about as too short
        self.initialize_output_fields()
        self.grid.at_node["debris_flow__arrival_time"].fill(np.nan)
        self._update_stage()
        self._output.push(self._stage, self._time, initial=True)

    def _build_rooms(self, output=None):
        prm, dom, st, tm = self._params, self._domain, self._state, self._timings
        dom.params = prm  # the settable parameters do not change the domain's geometry
        self._lists = NeighbourLists(prm, dom, st, tm)
        self._evaluator = StageEvaluator(prm, dom, st, self._lists, tm)
        self._interphase = Interphase(prm, dom, st)
        self._integrator = make_integrator(prm, dom, st, self._evaluator, self._interphase, tm)
        if output is None:
            self._output = GridOutput(self._grid, prm, dom, st)
        else:
            output.params = prm
            self._output = output

    # ---------------------------------------------------------- public state
    @property
    def parameters(self) -> FlowParameters:
        """The validated parameters the flow runs with (frozen; see the setters)."""
        return self._params

    def _spatial(self, name, value):
        """A spatial parameter as a float or a validated NodeMap on the grid."""
        if value is None and name == "turbulence_coefficient":
            return None
        v = node_parameter(self._grid, name, value)
        return check_map(self._grid, name, v) if isinstance(v, NodeMap) else v

    def _set_parameter(self, name, value):
        if name in SPATIAL:
            value = self._spatial(name, value)
        self._params = self._params.replace(**{name: value})
        self._build_rooms(self._output)
        self._stale = True

    basal_friction_angle = _settable(
        "basal_friction_angle",
        "Basal friction angle of the solid (degrees, in [0, 90)): a number or a node array;"
        " settable between steps (number, field name or array).",
    )
    manning_n = _settable(
        "manning_n",
        "Manning coefficient of the water (s m^-1/3, >= 0): a number or a node array;"
        " settable between steps (number, field name or array).",
    )
    turbulence_coefficient = _settable(
        "turbulence_coefficient",
        "Voellmy xi (m/s2), a node array, or None (off); settable between steps.",
    )
    cfl = _settable(
        "cfl", "Courant number of :meth:`calc_time_step` (in (0, 1]); settable between steps."
    )

    @property
    def solid_particles(self):
        """Read-only view of the solid particles (x, y, vx, vy, volume, height, ids).

        The order of the particles changes (spatial sorting every 50 steps, removal
        at open edges): follow particles by their persistent ``ids``.
        """
        return ReadOnlyParticles(self._state.s, self._state.sid)

    @property
    def water_particles(self):
        """Read-only view of the water particles (x, y, vx, vy, volume, height, ids).

        The order of the particles changes; follow them by ``ids``.
        """
        return ReadOnlyParticles(self._state.w, self._state.wid)

    solid_density = _read_only("solid_density", "Grain density rho_s (kg/m3).")
    water_density = _read_only("water_density", "Pore-water density rho_w (kg/m3).")
    gravity = _read_only("gravity", "Gravitational acceleration g (m/s2).")
    terminal_velocity = _settable(
        "terminal_velocity",
        "Terminal (settling) velocity V_T of the drag law (m/s): a number or a node array;"
        " settable between steps (number, field name or array).",
    )

    drag_exponent = _read_only("drag_exponent", "Exponent m of the drag law (eq 35).")

    def drag_permeability(self, porosity, terminal_velocity=None):
        """Darcy permeability (m/s) equivalent to the drag law at ``porosity``:
        ``k = n^(m+1) rho_w V_T / ((1 - n)(rho_s - rho_w))`` (n clipped to (0, 1)).
        ``terminal_velocity`` (m/s; one value per porosity, e.g. ``solid_state``'s)
        replaces the parameter's V_T, and is needed where V_T is a node map."""
        return drag_permeability(porosity, self._params, terminal_velocity)

    @property
    def closure(self) -> ClosureMode:
        """The closure in use (set by :meth:`set_closure`, i.e. by Dewatering):
        ``two_layer``, ``min_porosity``, ``upper_layer_saturation``."""
        return self._state.closure

    @property
    def current_stage(self) -> Stage:
        """The stage (heights, closure, accelerations per particle) of the present state."""
        if self._stale:
            self._refresh_stage()
        return self._stage

    @property
    def interphase(self) -> Interphase:
        """The interphase room (drag, friction and partners; advanced use)."""
        return self._interphase

    @property
    def integrator(self):
        """The time integrator of ``time_scheme`` (advanced use)."""
        return self._integrator

    @property
    def solid_volume(self) -> float:
        """Solid volume in the domain (m3)."""
        return float(self._state.s.volume.sum())

    @property
    def water_volume(self) -> float:
        """Water volume in the domain (m3)."""
        return float(self._state.w.volume.sum())

    @property
    def free_water_volume(self) -> float:
        """Water volume beyond the skeleton's pore volume at ``max_porosity`` (m3): each
        water particle's share ``h_f / h_w`` of free water at its position
        (docs/free_water.md); 0 with ``max_porosity = 1``."""
        d = self.current_stage.w if self._state.w.size else None
        if d is None or self._params.max_porosity >= 1.0:
            return 0.0
        _, _, hf = pore_drag_heights(d.hcross, d.hp, self._params.max_porosity)
        share = np.divide(hf, d.hp, out=np.zeros_like(hf), where=d.hp > 0.0)
        return float(np.sum(share * self._state.w.volume))

    @property
    def outflow_solid_volume(self) -> float:
        """Solid volume that left through open grid edges (m3)."""
        return self._state.outflow_solid

    @property
    def outflow_water_volume(self) -> float:
        """Water volume that left through open grid edges (m3)."""
        return self._state.outflow_water

    @property
    def elapsed_time(self) -> float:
        """Simulated time (s)."""
        return self._time

    @property
    def timings(self) -> dict:
        """Wall time (s) spent in neighbour search, SPH summation, forces and interaction."""
        return self._timings.as_dict()

    @property
    def particle_steps(self) -> int:
        """Particles (of either phase) advanced one full time step, summed over steps."""
        return self._particle_steps

    @property
    def solid_state(self) -> dict:
        """Closure and bed data at the solid particles (copies): ``n``, ``alpha``, ``h``
        (total height), ``hs``, ``hw``, ``g_n``, ``slope_factor``, the densities
        ``rho_1``, ``rho_2``, ``rho_bar``, ``rho_prime`` and ``terminal_velocity``."""
        sr = self._state.closure.upper_layer_saturation
        return closure_report(self._stage.s, self._params, sr)

    @property
    def water_layers(self) -> dict:
        """The water's pore and free layers at the solid particles (copies):
        ``pore_velocity`` and ``free_velocity`` (ns, 2; m/s) and ``free_height`` (m).

        The water particles carry the column's mean velocity; inside the exact solve
        the column splits quasi-steadily into the pore water, held by the porous drag,
        and the free water beyond ``max_porosity`` (docs/free_water.md). Without free
        water both velocities are the water's at the particle.
        """
        return self._interphase.water_layers(self.current_stage)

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
        p = self._state.s if phase == "solid" else self._state.w
        return sample_points(p, x, y, self._domain, self._lists)

    # ------------------------------------------------------------ coupling API
    def set_pore_pressure(self, basal_excess, mean_excess):
        """Set the per-solid-particle excess pore pressure (Pa), basal and depth-averaged.

        The basal value weakens friction (``max(0, rho' g_n h - dp_b)``); the
        mean enters the pressure terms. Both stay fixed until set again.
        """
        self._state.set_pore_pressure(basal_excess, mean_excess)
        self._stale = True

    @property
    def basal_excess_pore_pressure(self):
        """Basal excess pore pressure per solid particle (Pa, copy)."""
        return self._state.dp_b.copy()

    def set_particle_velocity(self, phase: str, vx, vy):
        """Set the velocity (m/s) of every particle of ``phase`` ("solid" or "water").

        ``vx`` and ``vy`` are scalars or arrays with one value per particle.
        """
        self._state.set_velocity(phase, vx, vy)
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
        removed = self._state.take_water(volume)
        if np.any(removed > 0.0):
            self._update_stage()
            self._push_to_grid()
        return removed

    def add_material(self, solid_volume=None, water_volume=None, new_water=None):
        """Add material at rest to the particles (entrainment, sources).

        Parameters
        ----------
        solid_volume : array_like, optional
            Solid volume (m3, >= 0) added to each current solid particle.
        water_volume : array_like, optional
            Water volume (m3, >= 0) added to each current water particle.
        new_water : tuple of array_like, optional
            ``(x, y, volume)`` of new water particles, at rest, on open ground.

        The added material is at rest: each particle keeps its momentum (its
        velocity falls by ``V / (V + dV)``). The flow's volumes grow by exactly the
        totals added; heights and forces are re-evaluated.
        """
        st, prm, g = self._state, self._params, self._grid
        for key, dv in (("s", solid_volume), ("w", water_volume)):  # all checked first
            p = st.phase(key)
            if dv is not None and np.shape(dv) != (p.size,):
                raise ValueError(f"volume needs one value per {p.phase} particle ({p.size})")
        if new_water is not None:
            x, y, v = (np.ascontiguousarray(a, dtype=np.float64) for a in new_water)
            if not (x.shape == y.shape == v.shape) or x.ndim != 1:
                raise ValueError("new_water: x, y and volume must be 1-D arrays of equal length")
            if not np.all(np.isfinite(v)) or np.any(v <= 0.0):
                raise ValueError("new_water: volumes must be finite and positive")
            col = np.rint((x - g.x_of_node[0]) / g.dx)
            row = np.rint((y - g.y_of_node[0]) / g.dy)
            nr, nc = g.shape
            inside = (col >= 0) & (col < nc) & (row >= 0) & (row < nr)
            if not inside.all() or np.any(
                self._domain.closed[row.astype(np.int64), col.astype(np.int64)]
            ):
                raise ValueError("new_water: every point must lie on the grid, over an open node")
        if solid_volume is not None:
            st.add_volume("s", solid_volume)
        if water_volume is not None:
            st.add_volume("w", water_volume)
        if new_water is not None and x.size:
            dp = prm.particle_spacing
            st.add_water(x, y, v, v / dp**2, np.full(x.size, prm.smoothing_ratio * dp))
        self._update_stage()
        self._push_to_grid()

    def take_all_particles(self):
        """Take every particle out of the flow (a deposit becoming bed, the end of an
        event); no outflow is tallied. Returns the ``(solid, water)`` volumes taken (m3)."""
        st = self._state
        taken = (self.solid_volume, self.water_volume)
        for key in ("s", "w"):
            p = st.phase(key)
            if p.size:
                st.remove(key, np.ones(p.size, dtype=bool), tally=False)
        self._update_stage()
        self._push_to_grid()
        return taken

    def update_bed(self, rows=None, cols=None):
        """Re-read ``topographic__elevation`` after it changed (erosion, deposition).

        ``rows`` and ``cols`` (slices of the grid's node rows and columns) bound the
        nodes that changed: the bed's derivatives are then recomputed only around
        them, exactly as a full re-read would give them; without them the whole bed
        is re-read.
        """
        bed = self._domain.bed
        if bed is None:
            raise ValueError("update_bed: bed-fitted mode (bed_slope_angle) has no DEM bed")
        if any(sl is not None and sl.step not in (None, 1) for sl in (rows, cols)):
            raise ValueError("update_bed: rows and cols must be slices of step 1")
        if rows is None or cols is None:
            bed.refresh()
        else:
            bed.refresh_window(rows, cols)
        self._stale = True
        self._velocity_set = True  # the bed data of the stage are out of date

    def set_closure(
        self, two_layer: bool, min_porosity: float = 0.0, upper_layer_saturation: float = 0.0
    ):
        """Select the closure: two-layer with porosity floor, or the previous model.

        With free water (``max_porosity < 1``) the floor must lie below the loosest
        packing: a skeleton cannot both desaturate and shed free water."""
        n_max = self._params.max_porosity
        if two_layer and n_max < 1.0 and float(min_porosity) >= n_max:
            raise ValueError(f"min_porosity ({min_porosity}) must be below max_porosity "
                             f"({n_max}) with the two-layer closure")  # fmt: skip
        self._state.closure = ClosureMode(
            bool(two_layer), float(min_porosity), float(upper_layer_saturation)
        )
        self._refresh_stage()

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
        return min(self._params.max_time_step, self.time_step_limiter()["dt"])

    def time_step_limiter(self) -> dict:
        """The particle that sets :meth:`calc_time_step` and the term that does: see
        :func:`landlab_geoflow.solver.time_step.time_step_limiter` (``dt`` before
        ``max_time_step``, ``phase``, ``index``, ``id``, ``term``, ``smoothing_length``,
        ``wave_speed``, ``compression_speed``, ``speed``)."""
        if self._stale:
            self._refresh_stage()
        return time_step_limiter(self._stage, self._state, self._params.cfl, self._grid.dx)

    def particle_time_steps(self) -> dict:
        """Every particle's stable step and the terms that make it.

        :meth:`calc_time_step` is the smallest ``dt`` of all, capped at
        ``max_time_step``; the terms are those of
        :func:`landlab_geoflow.solver.time_step.particle_time_steps`.

        Returns
        -------
        dict
            ``{"solid": {...}, "water": {...}}`` (a phase without particles is left
            out), each with one value per particle: ``dt`` (s, before
            ``max_time_step``), ``dt_sph`` (wave speed plus compression),
            ``dt_terrain`` (bed cells per step), ``wave_speed`` and ``speed`` (m/s).

        Examples
        --------
        >>> from landlab import RasterModelGrid
        >>> grid = RasterModelGrid((8, 12))
        >>> _ = grid.add_zeros("topographic__elevation", at="node")
        >>> hs = grid.add_zeros("debris_flow__release_solid_thickness", at="node")
        >>> hs[(grid.x_of_node > 2) & (grid.x_of_node < 7)] = 1.0
        >>> flow = SPHTwoPhaseFlow(grid)
        >>> d = flow.particle_time_steps()
        >>> sorted(d), d["solid"]["dt"].size
        (['solid'], 32)
        >>> round(float(d["solid"]["dt"].min()), 4), round(flow.calc_time_step(), 4)
        (0.1154, 0.1154)
        """
        if self._stale:
            self._refresh_stage()
        d = particle_time_steps(self._stage, self._state, self._params.cfl, self._grid.dx)
        return {("solid" if k == "s" else "water"): v for k, v in d.items()}

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_pickled_bc_code"] = self._domain.grid.bc_set_code
        return state

    def __setstate__(self, state):
        """Unpickling (a checkpoint): Landlab's grid counts its node-status changes
        anew when it is unpickled, so the walls and the bed read from it are marked
        current again, or still out of date where they were when pickled."""
        pickled = state.pop("_pickled_bc_code", None)
        self.__dict__.update(state)
        now = self._domain.grid.bc_set_code
        for obj, attr in ((self._domain, "bc_code"), (self._domain.bed, "_bc_code")):
            if obj is not None and hasattr(obj, attr):
                setattr(obj, attr, now if getattr(obj, attr) == pickled else now - 1)

    def run_one_step(self, dt):
        """Advance by ``dt`` seconds, sub-stepping at the stable step; returns ``dt``.

        Raises :class:`~landlab_geoflow.failures.FlowFailure` (time, phase, particle
        id, last finite position, quantity) as soon as a particle's position,
        velocity, volume, height, smoothing length, acceleration or bed data is not
        finite; the state is then not usable.
        """
        dt = float(dt)
        if not (dt >= 0.0 and np.isfinite(dt)):
            raise ValueError(f"dt must be a finite non-negative number, got {dt}")
        if self._domain.changed:  # node status changed: new walls
            self._domain.update()
            self._update_stage()
        if self._stale:
            self._refresh_stage()
        self._output.begin()  # active_nodes: the nodes this step's updates touch
        try:
            remaining = dt
            while remaining > 1e-14 * max(dt, 1.0):
                sub = min(self.calc_time_step(), remaining)
                if self._state.s.size + self._state.w.size > 0:
                    self._step(sub)
                self._time += sub
                remaining -= sub
                self._push_to_grid()
        finally:
            self._output.end()
        return dt

    _SORT_EVERY = 50  # steps between spatial re-orderings of the particle arrays

    def _step(self, dt):
        st = self._state
        n_particles = st.s.size + st.w.size
        try:
            stage = self._integrator.step(dt, self._stage)
        except FlowFailure as e:  # a new position, velocity or acceleration is not finite
            e.time = self._time + dt
            raise
        self._particle_steps += n_particles
        self._n_steps += 1
        if self._n_steps % self._SORT_EVERY == 0:  # memory locality of the pair loops
            st.sort(2.0 * self._lists.ell0, self._domain.xmin, self._domain.ymin)
            stage = None
        if stage is None:  # particles left or were re-ordered: evaluate the new arrays
            self._update_stage()
            self._check_stage(self._time + dt)
        else:  # the integrator checked it
            self._stage = stage
            self._store_heights(stage)

    def _check_stage(self, t):
        """The integrator's check of the stage now held, with the time ``t``."""
        try:
            self._integrator.check_stage(self._stage)
        except FlowFailure as e:
            e.time = t
            raise

    def _update_stage(self):
        """Evaluate the stage at the present positions (fresh lists and heights)."""
        self._stale = False
        self._velocity_set = False
        s, w = self._state.s, self._state.w
        self._stage = self._evaluator.evaluate(
            s.x, s.y, s.vx, s.vy, w.x, w.y, w.vx, w.vy,
            s.height, s.smoothing_length, w.height, w.smoothing_length,
        )  # fmt: skip
        self._store_heights(self._stage)

    def _refresh_stage(self):
        """Re-evaluate forces and closure at fixed positions, heights and lengths."""
        self._stale = False
        velocity_changed, self._velocity_set = self._velocity_set, False
        c = self._stage
        if c is None or (c.s is None and c.w is None):
            self._update_stage()
            return
        s, w = self._state.s, self._state.w
        e = np.zeros(0)
        oms = c.s.om if c.s is not None else e
        omw = c.w.om if c.w is not None else e
        self._stage = self._evaluator.evaluate(
            s.x, s.y, s.vx, s.vy, w.x, w.y, w.vx, w.vy,
            s.height, s.smoothing_length, w.height, w.smoothing_length,
            lists=c.lists, fixed=(oms, omw), walls=c.walls, reuse=c,
            velocity_changed=velocity_changed,
        )  # fmt: skip

    def _store_heights(self, stage):
        lmax = 0.0
        for key in ("s", "w"):
            d, p = stage.phase(key), self._state.phase(key)
            if d is not None:
                p.height = np.ascontiguousarray(d.hp)
                p.smoothing_length = np.ascontiguousarray(d.ell)
                lmax = max(lmax, float(d.ell.max()))
        for axis, period in self._domain.short_periods(lmax):
            if axis not in self._warned_periods:
                self._warned_periods.add(axis)
                warnings.warn(
                    f"the looped {axis} period ({period:g} m) is shorter than four smoothing "
                    f"lengths (largest {lmax:.3g} m): kernel supports reach past half the "
                    "period, the sums miss the nearer images and heights come out low; widen "
                    "the strip (or use dimension=1 for a 1-D problem)",
                    RuntimeWarning,
                    stacklevel=3,
                )

    # ---------------------------------------------------------------- output
    @property
    def active_window(self):
        """``(row_slice, col_slice)`` of the node block that the last update of the node
        fields covered: every node outside it holds no flow (instantaneous fields 0)."""
        return self._output.active_window

    @property
    def active_nodes(self):
        """Flat indices (distinct, read-only) of the nodes whose fields may have changed
        in the last :meth:`run_one_step`, in the updates after it (``remove_water``,
        ``add_material``, ...) and in those between the step before and it: the nodes of
        the cells that hold a particle, and those of the update before. Every other node
        kept its values; components that write node fields from the flow's read them
        after every step."""
        return self._output.active_nodes

    def node_totals(self, phase: str, q):
        """Node totals at :attr:`active_nodes` of a per-particle quantity ``q``: as
        :meth:`window_totals`, shape ``(m,)`` or ``(k, m)``. Every particle lies in a
        cell of the active nodes."""
        return self._output.node_totals(phase, q)

    def window_totals(self, phase: str, q):
        """Node totals (2-D, over :attr:`active_window`) of a per-particle quantity ``q``.

        Bilinear (cloud-in-cell) weights as in :func:`particle_totals_at_nodes`,
        restricted to the active window (which holds every particle). ``q`` of
        shape ``(n,)`` (or a scalar) gives one 2-D array; ``(n, k)`` gives ``k``
        of them, shape ``(k, rows, cols)``, in one pass over the particles.
        """
        return self._output.window_totals(phase, q)

    def window_view(self, name: str):
        """Writable 2-D view of node field ``name`` over :attr:`active_window`."""
        return self._output.window_view(name)

    def _push_to_grid(self):
        self._output.push(self._stage, self._time)
