"""TOML run configurations: loading, validation and the resolved form.

A run configuration is a TOML file with the sections ``[dem]``, ``[release]``,
``[material]``, ``[numerics]``, ``[model]``, ``[screen]``, ``[run]``,
``[runout]`` and ``[output]`` (reference: ``docs/cli.md``). :func:`load_config`
parses it with :mod:`tomllib`, rejects unknown keys (suggesting the closest
known one), converts every value with a unit to its canonical unit, checks
ranges and resolves paths (relative to the config file's folder), and returns a
:class:`RunConfig` whose :meth:`RunConfig.to_dict` is plain JSON.

Values with units are either a bare number in the key's canonical unit or a
string ``"VALUE UNIT"`` (``"15 mm/s"``, ``"11 deg"``, ``"1e7 Pa"``,
``"10 min"``), converted by the explicit table :data:`UNITS`. A unit of the
wrong dimension is an error. The keys, units, ranges and defaults are
:data:`~landlab_geoflow.parameters.SCHEMA` (module :mod:`~landlab_geoflow.parameters`);
:func:`validate` adds the checks across keys.

Every problem raises :class:`ConfigError`, a one-line message that starts with
the file and the dotted key.

Examples
--------
>>> parse_quantity("15 mm/s", "velocity")
0.015
>>> parse_quantity("10 min", "time")
600.0
>>> parse_quantity(11, "angle")
11.0
>>> parse_quantity("5 m", "velocity")
Traceback (most recent call last):
...
ValueError: unit 'm' is not a velocity (allowed: m/s, cm/s, mm/s, km/h)
>>> import os, tempfile
>>> d = tempfile.mkdtemp()
>>> p = os.path.join(d, "run.toml")
>>> with open(p, "w") as f:
...     _ = f.write('[dem]\\npath = "dem.tif"\\n[release]\\nmask = "m.tif"\\n'
...                 'thickness = "50 cm"\\nsolid_volume_fraction = 0.6\\n'
...                 '[run]\\nend_time = "2 min"\\n[material]\\nbasal_frction_angle = 11\\n')
>>> try:
...     load_config(p, check_files=False)
... except ConfigError as e:
...     print(str(e).split(": ", 1)[1])
material.basal_frction_angle: unknown key; did you mean 'basal_friction_angle'?
"""

from __future__ import annotations

import copy
import difflib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .parameters import (
    KIND_DIMENSION,
    QUANTITY,
    SCHEMA,
    UNITS,
    Key,
    parse_quantity,
)

__all__ = [
    "ConfigError",
    "RunConfig",
    "SCHEMA",
    "UNITS",
    "load_config",
    "one_line",
    "parse_quantity",
    "validate",
    "repository_root",
]


class ConfigError(ValueError):
    """A bad run configuration or input file: one line, ``FILE: KEY: why``."""


def one_line(error) -> str:
    """The message of ``error`` on one line (whitespace runs collapsed to one space).

    Examples
    --------
    >>> one_line(ValueError("cannot read\\n   dem.tif"))
    'cannot read dem.tif'
    """
    return " ".join(str(error).split())


def repository_root() -> Path:
    """The repository root of a source checkout: the parent of the package folder."""
    return Path(__file__).resolve().parent.parent


@dataclass
class RunConfig:
    """A validated run configuration in canonical SI units with absolute paths.

    Attributes
    ----------
    path : pathlib.Path
        The config file.
    name : str
        Run name (``name`` key, else the file's stem).
    sections : dict
        ``section -> key -> value`` with every default filled in.
    builtin : bool
        True for a built-in case (paths relative to the repository root).
    """

    path: Path
    name: str
    sections: dict = field(default_factory=dict)
    builtin: bool = False
    given: frozenset = frozenset()  # the dotted keys the file (or an override) set

    def __getitem__(self, section):
        return self.sections[section]

    def get(self, dotted: str, default=None):
        """Value of ``"section.key"`` (``None`` where unset)."""
        sec, _, key = dotted.rpartition(".")
        return self.sections.get(sec, {}).get(key, default)

    def error(self, dotted: str, why: str) -> ConfigError:
        """A :class:`ConfigError` for ``dotted`` key of this config."""
        return ConfigError(f"{self.path}: {dotted}: {why}")

    def to_dict(self) -> dict:
        """The resolved config as plain JSON-serialisable data."""
        out = {"name": self.name, "source": str(self.path), "builtin": self.builtin}
        for sec, vals in self.sections.items():
            d = {k: (str(v) if isinstance(v, Path) else v) for k, v in vals.items()}
            if sec:
                out[sec] = d
            else:
                out.update({k: v for k, v in d.items() if k != "name"})
        return copy.deepcopy(out)


def _suggest(key, candidates):
    close = difflib.get_close_matches(key, candidates, n=1, cutoff=0.6)
    return close[0] if close else None


def _where(sec, key):
    return f"{sec}.{key}" if sec else key


def _convert(cfg_path, sec, key, spec: Key, value, base: Path, check_files: bool):
    dotted = _where(sec, key)

    def err(why):
        return ConfigError(f"{cfg_path}: {dotted}: {why}")

    kind = spec.kind
    if kind == "bool":
        if not isinstance(value, bool):
            raise err(f"expected true or false, got {value!r}")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise err(f"expected a string, got {value!r}")
        if spec.choices and value not in spec.choices:
            hint = _suggest(value, spec.choices)
            more = f"; did you mean {hint!r}?" if hint else ""
            raise err(f"must be one of {', '.join(map(repr, spec.choices))}, got {value!r}{more}")
        return value
    if kind == "strings":
        if not (isinstance(value, list) and all(isinstance(v, str) for v in value)):
            raise err("expected a list of strings")
        return list(value)
    if kind == "path":
        if not isinstance(value, str) or not value.strip():
            raise err(f"expected a file path string, got {value!r}")
        p = Path(value).expanduser()
        p = p if p.is_absolute() else (base / p)
        p = Path(str(p.resolve()))
        if check_files and not p.is_file():
            where = " (bundled data: needs a source checkout)" if base == repository_root() else ""
            raise err(f"file not found: {p}{where}")
        return p
    if (
        (kind == "thickness" or bool(spec.raster_field))
        and isinstance(value, str)
        and not QUANTITY.match(value)
    ):
        return _convert(cfg_path, sec, key, Key("path"), value, base, check_files)
    if kind == "bounds":
        try:
            b = [parse_quantity(v, "length") for v in value] if isinstance(value, list) else []
        except ValueError as e:
            raise err(str(e)) from None
        if len(b) != 4 or not all(map(math.isfinite, b)) or b[0] >= b[2] or b[1] >= b[3]:
            raise err("expected [xmin, ymin, xmax, ymax] with xmin < xmax and ymin < ymax")
        return b
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise err(f"expected an integer, got {value!r}")
        x = float(value)
    elif kind == "times":
        if not isinstance(value, list) or not value:
            raise err("expected a non-empty list of times, e.g. [0, '30 s', '5 min']")
        out = []
        for i, v in enumerate(value):
            try:
                t = parse_quantity(v, "time")
            except ValueError as e:
                raise ConfigError(f"{cfg_path}: {dotted}[{i}]: {e}") from None
            if not (t >= 0.0 and math.isfinite(t)):
                raise ConfigError(f"{cfg_path}: {dotted}[{i}]: times must be >= 0, got {t}")
            out.append(t)
        return sorted(set(out))
    else:
        try:
            x = parse_quantity(value, KIND_DIMENSION.get(kind, kind))
        except ValueError as e:
            raise err(str(e)) from None
    if not math.isfinite(x):
        raise err(f"must be finite, got {value!r}")
    _check_range(err, spec, x, value)
    return int(x) if kind == "int" else x


def _check_range(err, spec, x, raw):
    lo, hi = spec.lo, spec.hi
    bad_lo = lo is not None and (x <= lo if spec.lo_open else x < lo)
    bad_hi = hi is not None and (x >= hi if spec.hi_open else x > hi)
    if bad_lo or bad_hi:
        left = "(" if spec.lo_open else "["
        right = ")" if spec.hi_open else "]"
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        shown = f"{x:g}" if isinstance(raw, str) is False else f"{raw!r} = {x:g}"
        raise err(f"out of range {left}{lo_s}, {hi_s}{right}: {shown}")


def _all_keys():
    return {k: sec for sec, keys in SCHEMA.items() for k in keys if sec}


def load_config(
    path, *, builtin: bool = False, check_files: bool = True, overrides=None
) -> RunConfig:
    """Read, check and resolve a TOML run configuration.

    Parameters
    ----------
    path : str or path-like
        The TOML file.
    builtin : bool
        Resolve relative paths against the repository root (built-in cases)
        instead of the config file's folder.
    check_files : bool
        Require every referenced input file to exist (default).
    overrides : dict, optional
        ``"section.key" -> value`` applied on top of the file (``geoflow run --set``).

    Returns
    -------
    RunConfig

    Raises
    ------
    ConfigError
        Missing or unreadable file, invalid TOML, unknown key, wrong type, unit
        or range, inconsistent release or model settings.
    """
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{path}: config file not found") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(f"{path}: cannot read config: {e}") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: not valid TOML: {e}") from None
    for dotted, value in (overrides or {}).items():
        sec, _, key = str(dotted).rpartition(".")
        target = raw.setdefault(sec, {}) if sec else raw
        if not isinstance(target, dict):
            raise ConfigError(f"{path}: {sec}: not a section")
        target[key] = value
    path = path.resolve()
    base = repository_root() if builtin else path.parent
    known_sections = [s for s in SCHEMA if s]
    sections: dict[str, dict] = {s: {} for s in SCHEMA}
    given = set()
    all_keys = _all_keys()
    for sec_name, body in raw.items():
        if isinstance(body, dict):
            if sec_name not in SCHEMA or not sec_name:
                hint = _suggest(sec_name, known_sections)
                more = f"; did you mean [{hint}]?" if hint else ""
                raise ConfigError(f"{path}: {sec_name}: unknown section{more}")
            items = body.items()
            sec = sec_name
        else:
            items, sec = [(sec_name, body)], ""
        for key, value in items:
            schema = SCHEMA[sec]
            if key not in schema:
                hint = _suggest(key, list(schema))
                if hint:
                    more = f"; did you mean {hint!r}?"
                elif key in all_keys:
                    more = f"; it belongs in [{all_keys[key]}]"
                else:
                    other = _suggest(key, list(all_keys))
                    more = f"; did you mean [{all_keys[other]}] {other!r}?" if other else ""
                raise ConfigError(f"{path}: {_where(sec, key)}: unknown key{more}")
            sections[sec][key] = _convert(path, sec, key, schema[key], value, base, check_files)
            given.add(_where(sec, key))
    for sec, keys in SCHEMA.items():
        for key, spec in keys.items():
            if key not in sections[sec]:
                if spec.required:
                    raise ConfigError(f"{path}: {_where(sec, key)}: required key missing")
                sections[sec][key] = spec.default
    if "screen" not in raw:
        sections["screen"]["mask"] = None
    name = sections[""].pop("name") or path.stem
    cfg = RunConfig(path=path, name=name, sections=sections, builtin=builtin,
                    given=frozenset(given))  # fmt: skip
    validate(cfg)
    return cfg


def release_mode(cfg: RunConfig) -> str:
    """``"rasters"``, ``"thickness_raster"``, ``"mask"`` or ``"polygon"``."""
    return validate_release(cfg)


def validate_release(cfg: RunConfig) -> str:
    """Check that ``[release]`` names exactly one consistent way; return its mode."""
    r = cfg["release"]
    given = {k for k, v in r.items() if v is not None} - {"volume_scale"}
    thickness = r["thickness"]
    if not given:
        raise cfg.error("release", "missing: give a thickness raster, a mask or a polygon")
    if given & {"solid_thickness", "water_thickness"}:
        mode = "rasters"
        if not {"solid_thickness", "water_thickness"} <= given:
            k = "water_thickness" if "solid_thickness" in given else "solid_thickness"
            raise cfg.error(f"release.{k}", "required with the other partial-thickness raster")
        allowed = {"solid_thickness", "water_thickness"}
    elif r["mask"] is not None or r["polygon"] is not None:
        if r["mask"] is not None and r["polygon"] is not None:
            raise cfg.error("release.polygon", "give either release.mask or release.polygon")
        mode = "mask" if r["mask"] is not None else "polygon"
        if isinstance(thickness, Path):
            raise cfg.error("release.thickness", "with a mask or polygon it is a length (e.g. 2 m)")
        vols = given & {"solid_volume", "water_volume"}
        if vols:
            if vols != {"solid_volume", "water_volume"}:
                k = ({"solid_volume", "water_volume"} - vols).pop()
                raise cfg.error(f"release.{k}", "required with the other release volume")
            allowed = {mode, "solid_volume", "water_volume"}
            if r["solid_volume"] + r["water_volume"] <= 0.0:
                raise cfg.error("release.solid_volume", "the release volume is zero")
        else:
            for k in ("thickness", "solid_volume_fraction"):
                if r[k] is None:
                    raise cfg.error(f"release.{k}", f"required with release.{mode}")
            allowed = {mode, "thickness", "solid_volume_fraction"}
    elif thickness is not None:
        if not isinstance(thickness, Path):
            raise cfg.error(
                "release.thickness", "a uniform thickness needs release.mask or release.polygon"
            )
        if r["solid_volume_fraction"] is None:
            raise cfg.error("release.solid_volume_fraction", "required with a thickness raster")
        mode, allowed = "thickness_raster", {"thickness", "solid_volume_fraction"}
    else:
        raise cfg.error("release", "give a thickness raster, a mask or a polygon")
    extra = sorted(given - allowed)
    if extra:
        raise cfg.error(f"release.{extra[0]}", f"not used with this release ({mode}); remove it")
    return mode


ENTRAINMENT = "entrainment.growth_rate"  # the key that switches entrainment on


def validate(cfg: RunConfig) -> RunConfig:
    """Cross-key checks of a loaded config (called by :func:`load_config`).

    Raises
    ------
    ConfigError
    """
    m, mo, run = cfg["material"], cfg["model"], cfg["run"]
    validate_release(cfg)
    if m["solid_density"] <= m["water_density"]:
        raise cfg.error(
            "material.solid_density",
            f"must exceed material.water_density ({m['solid_density']:g} <= "
            f"{m['water_density']:g} kg/m3)",
        )
    if mo["dewatering"] and mo["closure"] != "two_layer":
        raise cfg.error("model.closure", "dewatering = true needs closure = 'two_layer'")
    if mo["dewatering"] and not m["min_porosity"] > 0.0:
        raise cfg.error(
            "material.min_porosity",
            f"must be > 0 with model.dewatering = true (Dewatering needs 0 < n_min < 1), "
            f"got {m['min_porosity']:g}",
        )
    n0 = None
    f = cfg["release"]["solid_volume_fraction"]
    if f is not None:
        n0 = 1.0 - f
    elif cfg["release"]["solid_volume"] is not None:
        vs, vw = cfg["release"]["solid_volume"], cfg["release"]["water_volume"]
        n0 = vw / (vs + vw)
    if mo["closure"] == "two_layer" and n0 is not None and m["min_porosity"] >= n0 > 0.0:
        raise cfg.error(
            "material.min_porosity",
            f"must be below the initial porosity {n0:.4g} of the release",
        )
    ent = cfg["entrainment"]
    if ent["growth_rate"] is not None and ent["erodible_depth"] is None:
        raise cfg.error("entrainment.erodible_depth", "required with entrainment.growth_rate")
    others = sorted(
        k for k in cfg.given if k.startswith("entrainment.") and k != "entrainment.growth_rate"
    )
    if ent["growth_rate"] is None and others:
        raise cfg.error("entrainment.growth_rate", f"required with {', '.join(others)} (they "
                        "do nothing without it)")  # fmt: skip
    end = run["end_time"]
    if run["output_times"] is not None and run["output_times"][-1] > end:
        raise cfg.error("run.output_times", f"times must not exceed run.end_time ({end:g} s)")
    if run["output_times"] is not None and run["output_interval"] is not None:
        raise cfg.error("run.output_interval", "give run.output_times or run.output_interval")
    return cfg


def output_times(cfg: RunConfig) -> list[float]:
    """The snapshot times of a config (s)."""
    run = cfg["run"]
    end = run["end_time"]
    if run["output_times"] is not None:
        return list(run["output_times"])
    if run["output_interval"] is not None:
        n = int(math.floor(end / run["output_interval"] + 1e-9))
        times = [i * run["output_interval"] for i in range(n + 1)]
        return sorted(set(times + [end]))
    return [0.0, end]
