"""The one parameter schema of a run configuration: keys, units, ranges, defaults, targets.

:data:`SCHEMA` lists every key of a TOML run configuration, section by
section, as a :class:`Key`: its kind (a dimension of :data:`UNITS`, or path,
str, bool, int, ...), default, allowed range or choices, a one-line
documentation and ``target``, the component argument it becomes (read by
:func:`landlab_geoflow.model_builder.model_parameters`). :mod:`~landlab_geoflow.config`
loads and checks a file against it; ``docs/cli.md`` documents it.

Values with units are either a bare number in the key's canonical unit or a
string ``"VALUE UNIT"``, converted by :func:`parse_quantity` with the explicit
table :data:`UNITS`. A unit of the wrong dimension is an error.

Examples
--------
>>> parse_quantity("15 mm/s", "velocity")
0.015
>>> parse_quantity("2 min", "time")
120.0
>>> spec = SCHEMA["material"]["min_porosity"]
>>> spec.default, spec.lo, spec.hi, spec.target
(0.4, 0.0, 1.0, 'closure.min_porosity')
>>> SCHEMA["numerics"]["consolidation_scheme"].choices
('implicit', 'trbdf2', 'backward_euler', 'ftcs')
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from .solver.parameters import CHOICES, RANGES, SPATIAL, FlowParameters

__all__ = [
    "CONSOLIDATION_SCHEMES",
    "DEFAULT_MIN_POROSITY",
    "Key",
    "SCHEMA",
    "UNITS",
    "parse_quantity",
    "raster_fields",
    "targets",
]

#: Allowed units per dimension: unit string -> factor to the canonical unit
#: (the first entry of each table is canonical).
UNITS: dict[str, dict[str, float]] = {
    "length": {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "km": 1e3},
    "velocity": {"m/s": 1.0, "cm/s": 1e-2, "mm/s": 1e-3, "km/h": 1.0 / 3.6},
    "hydraulic_conductivity": {"m/s": 1.0, "cm/s": 1e-2, "mm/s": 1e-3},
    "acceleration": {"m/s2": 1.0, "m/s^2": 1.0, "m s-2": 1.0},
    "diffusivity": {"m2/s": 1.0, "m^2/s": 1.0, "cm2/s": 1e-4, "cm^2/s": 1e-4},
    "angle": {"deg": 1.0, "degree": 1.0, "degrees": 1.0, "°": 1.0, "rad": 180.0 / math.pi},
    "pressure": {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "GPa": 1e9},
    "time": {"s": 1.0, "ms": 1e-3, "min": 60.0, "h": 3600.0},
    "density": {"kg/m3": 1.0, "kg/m^3": 1.0, "g/cm3": 1e3, "g/cm^3": 1e3, "t/m3": 1e3},
    "volume": {"m3": 1.0, "m^3": 1.0, "L": 1e-3, "km3": 1e9},
    "manning": {"s/m^(1/3)": 1.0, "s/m^1/3": 1.0, "s m^-1/3": 1.0, "s/m(1/3)": 1.0},
    "fraction": {"1": 1.0, "-": 1.0, "%": 1e-2},
    "per_length": {"1/m": 1.0, "m^-1": 1.0, "m-1": 1.0, "/m": 1.0, "1/km": 1e-3},
    "number": {"1": 1.0, "-": 1.0},
}

_ARTICLE = {"angle": "an angle", "acceleration": "an acceleration"}
#: A number with an optional unit, e.g. ``"15 mm/s"``.
QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(\S.*?)?\s*$")


def parse_quantity(value, dimension: str) -> float:
    """Convert a bare number or a ``"VALUE UNIT"`` string to the canonical unit.

    Parameters
    ----------
    value : int, float or str
    dimension : str
        A key of :data:`UNITS`.

    Raises
    ------
    ValueError
        For a non-number, an unknown unit or a unit of another dimension.
    """
    table = UNITS[dimension]
    if isinstance(value, bool):
        raise ValueError(f"expected a number, got {value!r}")
    if isinstance(value, int | float):
        return float(value)
    if not isinstance(value, str):
        raise ValueError(f"expected a number or a 'VALUE UNIT' string, got {value!r}")
    m = QUANTITY.match(value)
    if not m:
        raise ValueError(f"cannot read {value!r} as 'VALUE UNIT' (e.g. '{_example(dimension)}')")
    number, unit = float(m.group(1)), m.group(2)
    if unit is None:
        return number
    if unit in table:
        return number * table[unit]
    article = _ARTICLE.get(dimension, f"a {dimension.replace('_', ' ')}")
    others = [d for d, t in UNITS.items() if unit in t and d not in ("number",)]
    why = f"unit {unit!r} is not {article}" if others else f"unknown unit {unit!r} for {article}"
    raise ValueError(f"{why} (allowed: {', '.join(table)})")


def _example(dimension):
    return f"1 {next(iter(UNITS[dimension]))}"


# --------------------------------------------------------------------- schema
@dataclass(frozen=True)
class Key:
    """One configuration key: kind, default, range, documentation and where it goes.

    ``target`` is ``"PART.ARGUMENT"``: the keyword argument the value is given
    to when :func:`landlab_geoflow.model_builder.model_parameters` turns a
    config into the builder's parameters (``PART`` one of ``flow``,
    ``closure``, ``consolidation``, ``screen``); empty for keys that do not
    reach a component.
    """

    kind: str  # a UNITS dimension, or path, str, bool, int, times, strings
    default: object = None
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple = ()
    required: bool = False
    doc: str = ""
    target: str = ""
    #: where set, a raster path is accepted in place of a number: the raster is read
    #: (on the DEM's grid) into this node field, and the component gets its name
    raster_field: str = ""


_REQ = dict(required=True)


def _flow_key(kind, name, doc="", **given):
    """The key of SPHTwoPhaseFlow argument ``name``: its default, range and choices are
    the component's own (:mod:`landlab_geoflow.solver.parameters`), so the config and
    the component accept exactly the same values."""
    lo, hi, lo_in, hi_in, _ = RANGES.get(name, (None, None, True, True, ""))
    default = given.get("default", FlowParameters.__dataclass_fields__[name].default)
    return Key(kind, default, lo=lo, hi=hi, lo_open=not lo_in, hi_open=not hi_in,
               choices=CHOICES.get(name, ()), doc=doc, target=f"flow.{name}",
               raster_field=f"debris_flow__{name}" if name in SPATIAL else "")  # fmt: skip


#: Time-integration schemes of PoreConsolidation's column equation (its ``scheme``
#: argument): exactly the values the component accepts.
CONSOLIDATION_SCHEMES = ("implicit", "trbdf2", "backward_euler", "ftcs")

#: Default porosity floor n_min of the two-layer closure: Dewatering's own
#: default. Dewatering needs 0 < n_min < 1, so 0 cannot be the default while
#: model.dewatering defaults to true.
DEFAULT_MIN_POROSITY = 0.4

#: section -> key -> :class:`Key` (the reference table of ``docs/cli.md``).
SCHEMA: dict[str, dict[str, Key]] = {
    "": {
        "name": Key("str", None, doc="run name (default: the config file's stem)"),
        "description": Key("str", "", doc="free text, copied to run.json"),
    },
    "dem": {
        "path": Key("path", **_REQ, doc="DEM: GeoTIFF or ESRI ASCII (.asc, optional .prj)"),
        "crs": Key("str", None, doc="CRS to assign to the DEM (overrides the file's)"),
        "bounds": Key("bounds", None, doc="[xmin, ymin, xmax, ymax] window of the DEM (m)"),
        "window": Key(
            "str",
            "auto",
            choices=("auto", "release", "full"),
            doc="read a window around the release: auto (DEMs > 4e6 nodes), release, full",
        ),
        "window_margin": Key(
            "length", 1000.0, lo=0.0, lo_open=True, doc="the window's margin around the release"
        ),
    },
    "release": {
        "solid_thickness": Key("path", doc="raster of vertical solid partial thickness (m)"),
        "water_thickness": Key("path", doc="raster of vertical water partial thickness (m)"),
        "thickness": Key(
            "thickness", lo=0.0, doc="total thickness: raster path, or a length with mask/polygon"
        ),
        "solid_volume_fraction": Key("fraction", lo=0.0, hi=1.0, doc="C_s = 1 - n0"),
        "mask": Key("path", doc="raster, release where > 0 (on the DEM's grid)"),
        "polygon": Key("path", doc="GeoJSON Polygon/MultiPolygon in the DEM's CRS"),
        "solid_volume": Key("volume", lo=0.0, doc="solid volume spread uniformly over the area"),
        "water_volume": Key("volume", lo=0.0, doc="water volume spread uniformly over the area"),
        "volume_scale": Key(
            "number", 1.0, lo=0.0, lo_open=True, doc="factor on every release thickness (volume)"
        ),
    },
    "material": {
        "solid_density": _flow_key("density", "solid_density", doc="rho_s"),
        "water_density": _flow_key("density", "water_density", doc="rho_w"),
        "basal_friction_angle": _flow_key(
            "angle", "basal_friction_angle", doc="phi_B; or a raster (deg)"
        ),
        "turbulence_coefficient": _flow_key(
            "acceleration",
            "turbulence_coefficient",
            doc="Voellmy xi, or a raster (m/s2); omit for none",
        ),
        "manning_n": _flow_key(
            "manning", "manning_n", doc="Manning n of the water phase; or a raster (s m^-1/3)"
        ),
        "terminal_velocity": _flow_key(
            "velocity", "terminal_velocity", doc="V_T of the drag; or a raster (m/s)"
        ),
        "drag_exponent": _flow_key("number", "drag_exponent", doc="m of the drag law"),
        "max_porosity": _flow_key(
            "fraction", "max_porosity", doc="n_max: loosest packing; water beyond is free (1: none)"
        ),
        "min_porosity": Key(
            "fraction",
            DEFAULT_MIN_POROSITY,
            lo=0.0,
            hi=1.0,
            hi_open=True,
            doc="n_min; > 0 with dewatering",
            target="closure.min_porosity",
        ),
        "upper_layer_saturation": Key(
            "fraction",
            0.0,
            lo=0.0,
            hi=1.0,
            hi_open=True,
            doc="S_r",
            target="closure.upper_layer_saturation",
        ),
        "oedometric_modulus": Key(
            "pressure",
            1e7,
            lo=0.0,
            lo_open=True,
            doc="E_m",
            target="consolidation.oedometric_modulus",
        ),
        "consolidation_coefficient": Key(
            "diffusivity",
            None,
            lo=0.0,
            lo_open=True,
            doc="c_v; default from V_T",
            target="consolidation.consolidation_coefficient",
        ),
        "permeability": Key(
            "hydraulic_conductivity",
            None,
            lo=0.0,
            lo_open=True,
            doc="k; default from V_T",
            target="consolidation.permeability",
        ),
        "initial_pore_pressure_ratio": Key(
            "fraction",
            0.0,
            lo=0.0,
            hi=1.0,
            doc="r_u0",
            target="consolidation.initial_pore_pressure_ratio",
        ),
    },
    "numerics": {
        "particle_spacing": _flow_key(
            "length", "particle_spacing", doc="default: DEM spacing", default=None
        ),
        "smoothing_ratio": _flow_key("number", "smoothing_ratio", doc="kappa"),
        "cfl": _flow_key("number", "cfl", doc="Courant number"),
        "artificial_viscosity": _flow_key(
            "number", "artificial_viscosity", doc="Lax-Friedrichs coefficient"
        ),
        "max_time_step": _flow_key("time", "max_time_step", doc="upper bound of dt"),
        "time_scheme": _flow_key("str", "time_scheme"),
        "pressure_gravity": _flow_key("str", "pressure_gravity"),
        "wall_correction": _flow_key("bool", "wall_correction"),
        "smoothing_length_law": _flow_key(
            "str", "smoothing_length_law", doc="2-D: covering (default), isotropic, stretched"
        ),
        "partner_coupling": _flow_key(
            "str", "partner_coupling", doc="co-located partners in the drag: nearest or none"
        ),
        "gravity": _flow_key("acceleration", "gravity"),
        "arrival_depth": _flow_key("length", "arrival_depth", doc="arrival-time threshold"),
        "consolidation_levels": Key(
            "int", 21, lo=3, doc="FD levels of PoreConsolidation", target="consolidation.n_levels"
        ),
        "consolidation_scheme": Key(
            "str", "implicit", choices=CONSOLIDATION_SCHEMES, target="consolidation.scheme"
        ),
    },
    "model": {
        "dewatering": Key("bool", True, doc="run Dewatering (needs closure = two_layer)"),
        "consolidation": Key("bool", True, doc="run PoreConsolidation"),
        "closure": Key("str", "two_layer", choices=("two_layer", "previous")),
    },
    "screen": {
        "mask": Key("path", doc="drainage_screen__mask raster (uint8, on the DEM's grid)"),
        "permeability": Key(
            "hydraulic_conductivity",
            1e-2,
            lo=0.0,
            lo_open=True,
            doc="screen permeability; or a raster (m/s)",
            target="screen.screen_permeability",
            raster_field="drainage_screen__permeability",
        ),
    },
    "entrainment": {
        "growth_rate": Key(
            "per_length",
            None,
            lo=0.0,
            doc="Hungr's E_s; a number or a raster (1/m); omit for no entrainment",
            target="entrainment.growth_rate",
            raster_field="debris_flow__entrainment_growth_rate",
        ),
        "erodible_depth": Key(
            "length",
            None,
            lo=0.0,
            doc="erodible bed depth: a length or a raster (m); required with growth_rate",
            target="entrainment.erodible_depth",
            raster_field="soil__depth",
        ),
        "bed_porosity": Key(
            "fraction",
            0.3,
            lo=0.0,
            hi=1.0,
            hi_open=True,
            doc="n_b of the erodible bed; or a raster",
            target="entrainment.bed_porosity",
            raster_field="debris_flow__bed_porosity",
        ),
        "bed_saturation": Key(
            "fraction",
            1.0,
            lo=0.0,
            hi=1.0,
            doc="S_b, water-filled fraction of the bed's pores; or a raster",
            target="entrainment.bed_saturation",
            raster_field="debris_flow__bed_saturation",
        ),
        "deposit": Key("bool", False, doc="at the end, the flow's final depth becomes bed"),
    },
    "run": {
        "end_time": Key("time", **_REQ, lo=0.0, lo_open=True, doc="last simulated time"),
        "output_times": Key("times", None, doc="snapshot times; default 0, end_time"),
        "output_interval": Key("time", None, lo=0.0, lo_open=True, doc="snapshot every ..."),
        "stop": Key("str", "end_time", choices=("end_time", "deposition")),
        "kinetic_energy_fraction": Key(
            "fraction", 0.01, lo=0.0, hi=1.0, lo_open=True, hi_open=True, doc="stop: E_k < f E_peak"
        ),
        "quiet_duration": Key("time", 10.0, lo=0.0, lo_open=True),
        "checkpoint_interval": Key(
            "time", None, lo=0.0, lo_open=True, doc="checkpoint into the run folder every ..."
        ),
    },
    "runout": {
        "thalweg": Key("path", doc="CSV with columns x_m, y_m (and s_m) along the thalweg"),
        "depth_threshold": Key("length", 0.1, lo=0.0, lo_open=True),
    },
    "output": {
        "geotiffs": Key("bool", True),
        "netcdf": Key("bool", True),
        "map": Key("bool", True),
        "snapshot_fields": Key("strings", None, doc="node fields in snapshots.nc"),
    },
}

#: Config kinds that read as a UNITS dimension of another name.
KIND_DIMENSION = {"thickness": "length"}


def raster_fields() -> dict[str, str]:
    """``"section.key" -> node field`` of every key that takes a raster in place of a
    number (:attr:`Key.raster_field`).

    >>> raster_fields()["material.manning_n"]
    'debris_flow__manning_n'
    """
    return {f"{sec}.{k}": spec.raster_field for sec, keys in SCHEMA.items()
            for k, spec in keys.items() if spec.raster_field}  # fmt: skip


def targets() -> dict[str, dict[str, str]]:
    """``PART -> {ARGUMENT: "section.key"}`` of every key with a ``target``.

    Examples
    --------
    >>> t = targets()
    >>> sorted(t)
    ['closure', 'consolidation', 'entrainment', 'flow', 'screen']
    >>> t["consolidation"]["scheme"], t["screen"]["screen_permeability"]
    ('numerics.consolidation_scheme', 'screen.permeability')
    """
    out: dict[str, dict[str, str]] = {}
    for sec, keys in SCHEMA.items():
        for key, spec in keys.items():
            if spec.target:
                part, _, arg = spec.target.partition(".")
                out.setdefault(part, {})[arg] = f"{sec}.{key}" if sec else key
    return out
