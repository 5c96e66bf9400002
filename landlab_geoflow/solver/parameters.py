"""The flow solver's physical and numerical parameters, validated in one place.

:class:`FlowParameters` holds what :class:`~landlab_geoflow.flow.SPHTwoPhaseFlow`
is built with; :data:`RANGES` states each numeric parameter's admissible range
and unit, and :func:`check` validates one value against it, so that the component's
constructor, its property setters and the run configuration refuse the same
values with the same message. :class:`ClosureMode` is the closure the Dewatering
component selects (public: PoreConsolidation reads it).

Examples
--------
>>> p = FlowParameters(particle_spacing=2.0)
>>> round(p.tan_phi, 4), p.time_scheme, p.smoothing_length0
(0.364, 'verlet', 2.4)
>>> check("cfl", 1.5)
Traceback (most recent call last):
...
ValueError: cfl must be in (0, 1], got 1.5
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..node_parameters import NodeMap, check_open_nodes

__all__ = [
    "RANGES",
    "SPATIAL",
    "ClosureMode",
    "FlowParameters",
    "check",
    "check_map",
    "positive",
]

# name: (lower, upper, lower included, upper included, unit); None = unbounded
RANGES = {
    "solid_density": (0.0, None, False, False, "kg/m3"),
    "water_density": (0.0, None, False, False, "kg/m3"),
    "basal_friction_angle": (0.0, 90.0, True, False, "deg"),
    "turbulence_coefficient": (0.0, None, False, False, "m/s2"),
    "manning_n": (0.0, None, True, False, "s m^-1/3"),
    "terminal_velocity": (0.0, None, False, False, "m/s"),
    "drag_exponent": (0.0, None, True, False, "-"),
    "particle_spacing": (0.0, None, False, False, "m"),
    "smoothing_ratio": (0.0, None, False, False, "-"),
    "cfl": (0.0, 1.0, False, True, "-"),
    "gravity": (0.0, None, False, False, "m/s2"),
    "artificial_viscosity": (0.0, None, True, False, "-"),
    "bed_slope_angle": (-90.0, 90.0, False, False, "deg"),
    "arrival_depth": (0.0, None, False, False, "m"),
    "max_time_step": (0.0, None, False, False, "s"),
    "max_porosity": (0.0, 1.0, False, True, "-"),
}
#: Parameters that may vary in space: a number, a node field's name or a node array.
SPATIAL = ("basal_friction_angle", "turbulence_coefficient", "manning_n", "terminal_velocity")
CHOICES = {
    "time_scheme": ("verlet", "rk4", "rk2"),
    "pressure_gravity": ("bed_normal", "vertical"),
    "dimension": (1, 2),
    "smoothing_length_law": ("isotropic", "stretched", "covering"),
    "partner_coupling": ("nearest", "none"),
}


def positive(name, value) -> float:
    """``value`` as a finite positive float, else ValueError naming ``name``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive number, got {value!r}") from None
    if not (v > 0.0 and np.isfinite(v)):
        raise ValueError(f"{name} must be positive, got {value!r}")
    return v


def _interval(lo, hi, lo_in, hi_in, unit) -> str:
    unit = "" if unit == "-" else f" {unit}"
    if hi is None:
        return f"{'>=' if lo_in else '>'} {lo:g}{unit}"
    return f"in {'[' if lo_in else '('}{lo:g}, {hi:g}{']' if hi_in else ')'}{unit}"


def check(name: str, value):
    """Validate one parameter against :data:`RANGES` / :data:`CHOICES`; returns it
    converted (float, or the choice)."""
    if name in CHOICES:
        if value not in CHOICES[name]:
            opts = ", ".join(repr(c) for c in CHOICES[name])
            raise ValueError(f"{name} must be one of {opts}, got {value!r}")
        return value
    lo, hi, lo_in, hi_in, unit = RANGES[name]
    if lo == 0.0 and hi is None and not lo_in:
        return positive(name, value)
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    ok = np.isfinite(v) and (v >= lo if lo_in else v > lo)
    if hi is not None:
        ok = ok and (v <= hi if hi_in else v < hi)
    if not ok:
        raise ValueError(f"{name} must be {_interval(lo, hi, lo_in, hi_in, unit)}, got {value}")
    return v


def check_map(grid, name: str, m: NodeMap) -> NodeMap:
    """Validate a node map of parameter ``name`` at ``grid``'s open nodes against
    :data:`RANGES` (the message names the first offending node); returns ``m``."""
    lo, hi, lo_in, hi_in, unit = RANGES[name]

    def ok(v):
        good = v >= lo if lo_in else v > lo
        if hi is not None:
            good &= v <= hi if hi_in else v < hi
        return good

    check_open_nodes(grid, name, m, ok, _interval(lo, hi, lo_in, hi_in, unit))
    return m


@dataclass(frozen=True)
class ClosureMode:
    """The closure in use: two-layer with porosity floor ``min_porosity`` and upper-layer
    saturation, or the previous model (``two_layer`` False: alpha = 1, n unclamped)."""

    two_layer: bool = False
    min_porosity: float = 0.0
    upper_layer_saturation: float = 0.0

    def __post_init__(self):
        if not (0.0 <= self.min_porosity < 1.0):
            raise ValueError(f"min_porosity must be in [0, 1), got {self.min_porosity}")
        if not (0.0 <= self.upper_layer_saturation < 1.0):
            raise ValueError("upper_layer_saturation must be in [0, 1)")

    @property
    def porosity_floor(self) -> float:
        """The porosity at which the porosity-gradient term switches off (-1: never)."""
        return self.min_porosity if self.two_layer else -1.0


@dataclass(frozen=True)
class FlowParameters:
    """Validated parameters of :class:`~landlab_geoflow.flow.SPHTwoPhaseFlow` (see its
    docstring for each one's meaning). ``particle_spacing`` must be given (the
    component passes the grid spacing when its caller does not). The parameters of
    :data:`SPATIAL` may be a :class:`~landlab_geoflow.node_parameters.NodeMap`,
    which the component validates on its grid (:func:`check_map`)."""

    solid_density: float = 2400.0
    water_density: float = 1000.0
    basal_friction_angle: float = 20.0
    turbulence_coefficient: float | None = None
    manning_n: float = 0.0
    terminal_velocity: float = 5.0
    drag_exponent: float = 1.0
    particle_spacing: float = 1.0
    smoothing_ratio: float = 1.2
    cfl: float = 0.3
    gravity: float = 9.81
    artificial_viscosity: float = 1.0
    bed_slope_angle: float | None = None
    arrival_depth: float = 0.01
    max_time_step: float = 1.0
    time_scheme: str = "verlet"
    dimension: int = 2
    pressure_gravity: str = "bed_normal"
    wall_correction: bool = True
    smoothing_length_law: str = "covering"
    partner_coupling: str = "nearest"
    max_porosity: float = 1.0

    def __post_init__(self):
        conv = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name == "wall_correction":
                conv[f.name] = bool(v)
            elif isinstance(v, NodeMap) and f.name in SPATIAL:
                conv[f.name] = v
            elif v is None and f.name in ("turbulence_coefficient", "bed_slope_angle"):
                conv[f.name] = None
            else:
                conv[f.name] = check(f.name, v)
        if conv["solid_density"] <= conv["water_density"]:
            raise ValueError(
                f"solid_density ({self.solid_density}) must exceed water_density "
                f"({self.water_density})"
            )
        conv["dimension"] = int(conv["dimension"])
        for k, v in conv.items():
            object.__setattr__(self, k, v)

    def replace(self, **changes) -> FlowParameters:
        """A validated copy with ``changes``."""
        return dataclasses.replace(self, **changes)

    def is_map(self, name: str) -> bool:
        """Whether parameter ``name`` is given per node (a NodeMap)."""
        return isinstance(getattr(self, name), NodeMap)

    @property
    def tan_phi(self) -> float:
        """tan of the basal friction angle (a uniform angle only)."""
        if self.is_map("basal_friction_angle"):
            raise ValueError("basal_friction_angle is a node map: tan_phi varies in space")
        return math.tan(math.radians(self.basal_friction_angle))

    @property
    def slope(self) -> float | None:
        """Bed-fitted plane slope (radians), or None in DEM mode."""
        return None if self.bed_slope_angle is None else math.radians(self.bed_slope_angle)

    @property
    def vertical_gravity(self) -> bool:
        """Plain ``g`` (not bed-normal) in the pressures and basal stresses."""
        return self.pressure_gravity == "vertical"

    @property
    def smoothing_length0(self) -> float:
        """Initial smoothing length ``kappa * particle_spacing`` (m)."""
        return self.smoothing_ratio * self.particle_spacing
